import type { Document } from "@gltf-transform/core";
import type { UnwrapOptions as EngineOptions } from "./index.js";

export interface UnwrapOptions extends EngineOptions {
  /** Target texcoord set: TEXCOORD_<texcoord>. Default 0. */
  texcoord?: number;
  /** Replace an existing set at that index. Default false. */
  overwrite?: boolean;
  /** One atlas per primitive, per mesh (default) or for the whole scene. */
  groupBy?: "primitive" | "mesh" | "scene";
}

export const UNWRAP_DEFAULTS: { texcoord: number; overwrite: boolean; groupBy: "mesh" };
export function unwrap(options?: UnwrapOptions): (document: Document) => Promise<void>;
