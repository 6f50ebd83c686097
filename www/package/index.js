// dreamuv: artist-like UV unwrapping in WebAssembly. The lean engine (`Unwrapper`, from the wasm-bindgen glue
// of `dreamuv_lean_bg.wasm`: plain arrays in and out, no glTF reader or layout images), its initialisation for
// browsers, bundlers and Node alike, and `unwrapArrays`, the typed-array entry point the three.js and
// glTF-Transform entry points call. The full engine (glTF files, layout images) is `dreamuv/engine`.
import initWasm, { initSync, Unwrapper, defaultOptions, methods, version } from "./dreamuv_lean.js";

export { Unwrapper, defaultOptions, methods, version };

let ready = null;

/**
 * Load the lean engine's wasm once: from `input` (a URL, a Response, bytes or a compiled module) when given,
 * else from `dreamuv_lean_bg.wasm` beside this file (`new URL(..., import.meta.url)`, which bundlers and Node
 * resolve).
 */
export function init(input) {
  ready ??= (async () => {
    if (input !== undefined) {
      await initWasm({ module_or_path: input });
      return;
    }
    const url = new URL("./dreamuv_lean_bg.wasm", import.meta.url);
    if (url.protocol === "file:") {
      const { readFile } = await import("node:fs/promises");
      initSync({ module: await readFile(url) });
    } else {
      await initWasm({ module_or_path: url });
    }
  })();
  return ready;
}

/** The shipped model's weights (`default.safetensors` beside this file, or `url`), for `new Unwrapper(weights)`. */
export async function loadWeights(url = new URL("./default.safetensors", import.meta.url)) {
  const u = url instanceof URL ? url : new URL(url, import.meta.url);
  if (u.protocol === "file:") {
    const { readFile } = await import("node:fs/promises");
    return new Uint8Array(await readFile(u));
  }
  const res = await fetch(u);
  if (!res.ok) throw new Error(`dreamuv: ${u} answered ${res.status}`);
  return new Uint8Array(await res.arrayBuffer());
}

let shared = null;

/** The unwrapper the entry points share: `options.unwrapper` when given, else one without weights. */
export async function unwrapperFor(options = {}) {
  await init();
  if (options.unwrapper) return options.unwrapper;
  shared ??= new Unwrapper();
  return shared;
}

/**
 * Unwrap plain arrays, as xatlas does: `{ positions, indices }` (`Float32Array`, 3 per vertex; 3 indices per
 * counter-clockwise triangle). Returns `{ uvs, indices, vertexMap, charts, metrics, warnings, method }`:
 * `uvs` 2 per new vertex (v up), `vertexMap` new vertex -> input vertex (carry the other attributes with it).
 * `options` are the engine's unwrap options (`method`, `pack`, `seams`, ...), plus `unwrapper` to use one
 * made with weights and `metrics: false` to leave the scores out (they take about a twentieth of the time).
 */
export async function unwrapArrays(mesh, options = {}, onProgress) {
  const { unwrapper, ...engine } = options;
  const u = await unwrapperFor({ unwrapper });
  return u.unwrapArrays(mesh, engine, onProgress);
}

/** Every element of `values` (item size `size`) copied for each new vertex of `vertexMap`. */
export function remap(values, size, vertexMap) {
  const out = new values.constructor(vertexMap.length * size);
  for (let i = 0; i < vertexMap.length; i++) {
    const src = vertexMap[i] * size;
    for (let k = 0; k < size; k++) out[i * size + k] = values[src + k];
  }
  return out;
}
