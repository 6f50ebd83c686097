export { Unwrapper, defaultOptions, methods, version } from "./dreamuv_lean.js";
import type { Unwrapper } from "./dreamuv_lean.js";

/** Unwrap options as the engine takes them (any field may be left out); see the crate's `UnwrapOptions`. */
export interface UnwrapOptions {
  /** Left out: the unwrapper's default, `lscm+rectify+aspect+proportions` (`unwrapper.defaultOptions().method`). */
  method?: string;
  pack?: { padding?: number; resolution?: number; rotate?: boolean; stack?: boolean; shapes?: boolean };
  seams?: Record<string, unknown>;
  sample?: { steps?: number; seed?: number; temperature?: number };
  samples?: number;
  /** The learned methods: the smallest chart (triangles) the model flattens, 4 by default; smaller ones get LSCM. */
  model_min_triangles?: number;
  max_charts?: number;
  /** An unwrapper made with model weights (`new Unwrapper(await loadWeights())`) for the learned methods. */
  unwrapper?: Unwrapper;
  /** `unwrapArrays`: score the layout (the result's `metrics`, about a twentieth of a large mesh's time). Default true. */
  metrics?: boolean;
  [key: string]: unknown;
}

export interface ArraysResult {
  /** Two per new vertex, in [0,1], v up (glTF stores 1 - v). */
  uvs: Float32Array;
  /** Three new vertex indices per triangle, in the input's order. */
  indices: Uint32Array;
  /** New vertex -> input vertex. */
  vertexMap: Uint32Array;
  charts: Array<{ id: number; faces: number; method: string; fallback: string | null }>;
  /** The layout's scores; left out with `options.metrics: false`. */
  metrics?: Record<string, number>;
  warnings: string[];
  method: string;
}

export function init(input?: URL | Response | BufferSource | WebAssembly.Module): Promise<void>;
export function loadWeights(url?: URL | string): Promise<Uint8Array>;
export function unwrapperFor(options?: { unwrapper?: Unwrapper }): Promise<Unwrapper>;
export function unwrapArrays(
  mesh: { positions: Float32Array | ArrayLike<number>; indices: Uint32Array | Uint16Array | ArrayLike<number> },
  options?: UnwrapOptions,
  onProgress?: (p: { stage: string; done: number; total: number }) => void,
): Promise<ArraysResult>;
export function remap<T extends ArrayLike<number>>(values: T, size: number, vertexMap: Uint32Array): T;
