import type { Document, Primitive } from "@gltf-transform/core";
import type { UnwrapOptions as EngineOptions } from "./index.js";

export interface UnwrapOptions extends EngineOptions {
  /** Target texcoord set: TEXCOORD_<texcoord> (a primitive without the lower sets gets the new one at each). Default 0. */
  texcoord?: number;
  /** Replace an existing set at that index. Default false. */
  overwrite?: boolean;
  /** One atlas per primitive, per mesh (default) or for the whole scene (each mesh weighted by its nodes' largest world scale). */
  groupBy?: "primitive" | "mesh" | "scene";
  /** Accepted for `@gltf-transform/functions` compatibility, and not needed. */
  watlas?: unknown;
}

export interface UnwrapPrimitivesOptions extends EngineOptions {
  /** Target texcoord set: TEXCOORD_<texcoord>. Default 0. */
  texcoord?: number;
  /** Replace an existing set at that index. Default false. */
  overwrite?: boolean;
  /** Per primitive, a factor on its positions (its texels along each side). Default 1 each. */
  weights?: number[];
  /** Accepted for `@gltf-transform/functions` compatibility, and not needed. */
  watlas?: unknown;
}

export const UNWRAP_DEFAULTS: { texcoord: number; overwrite: boolean; groupBy: "mesh" };
export function unwrap(options?: UnwrapOptions): (document: Document) => Promise<void>;
export function unwrapPrimitives(primitives: Primitive[], options?: UnwrapPrimitivesOptions): Promise<void>;
