// The page's engine: a module worker that owns the wasm instance, so the page never blocks.
//
// Requests  { id, op: "load" | "keep" | "unwrap" | "candidates" | "render" | "warmup", files?: { name: ArrayBuffer },
//             options?, render?, count?, own?, table? }  ("unwrap" with table: true scores every method
//             again first and sends the "table", as "load" does: for options that change the charts)  ("render": both layouts again, or only the new one with own: false)  ("candidates": `count` unwraps at seeds options.sample.seed + 1, ...;
//             "keep": only store the files, for a worker started again after a cancel or a crash; no reply;
//             "warmup": the calls a file makes, on a built-in sample, so that the browser optimises this
//             worker's code before the user's file comes; it keeps no file)
// Cancelling is terminating: the page stops this worker and starts another, which gets the files with "keep".
// Replies   { id, type: "progress", stage, done, total, method? }
//           { id, type: "mesh" | "own" | "table" | "result" | "details" | "png" | "candidates" | "done", ... }
//           (as they come; the "result" of "load", "unwrap" and "repack" has its layout as RGBA rows (image) and
//           no glb, metrics and png: the "details" after it bring the GLB and the metrics, so its layout shows
//           before the GLB is written and the layout scored, and the "png" (for the download) comes last, after
//           the comparison table; "own" has the file's own layout as RGBA rows, or an error)
//           { id, type: "error", message, trap }                              (trap: the instance is broken)
//           { type: "ready", version, defaults, renderDefaults, methods } | { type: "fatal", message }
// Big arrays travel as transferred ArrayBuffers. "load" keeps the files, so "unwrap" and "render" reuse them.
import init, { Unwrapper, defaultOptions, defaultRenderOptions, methods, version } from "./pkg/dreamuv.js";
import { fetchWeights } from "./weights.js";

let unwrapper = null;
let files = null; // { name: Uint8Array } of the last "load"
let modelWeights = null; // the bytes the unwrapper was made with

/** The built-in sample the warm-up unwraps. */
const WARMUP_SAMPLE = "han_bixie.glb";

const ready = Promise.all([init(), fetchWeights()])
  .then(([, weights]) => {
    modelWeights = weights;
    let note = null;
    try {
      unwrapper = new Unwrapper(weights ?? undefined);
    } catch (e) {
      unwrapper = new Unwrapper();
      note = `the model weights did not load (${e.message}); the classical methods still work`;
    }
    const list = unwrapper.methods();
    postMessage({
      type: "ready",
      version: version(),
      defaults: unwrapper.defaultOptions(),
      renderDefaults: defaultRenderOptions(),
      methods: list,
      note,
    });
  })
  .catch((e) => postMessage({ type: "fatal", message: `the wasm module did not load: ${e.message ?? e}` }));

function send(id, type, body = {}, transfer = []) {
  postMessage({ id, type, ...body }, transfer);
}

/** A layout as PNG, a transferable ArrayBuffer (a copy out of wasm memory, so transferring it is safe):
 * `source` the files for their own UVs, or `null` for the last unwrap. */
function png(source, render) {
  return unwrapper.renderLayout(source, render).buffer;
}

/** Unwrap the loaded files; the whole result (GLB and metrics included) with its layout PNG and the
 * buffers to transfer. */
function unwrapOnce(id, options, render) {
  const progress = (p) => send(id, "progress", { ...p });
  const out = unwrapper.unwrap(files, options, progress);
  const layout = png(null, render);
  const msg = { ...out, seed: options.sample?.seed ?? 0, glb: out.glb.buffer, uv: out.uv.buffer, png: layout };
  return [msg, [out.glb.buffer, out.uv.buffer, layout]];
}

/** A layout (`source` as for `png`) as straight RGBA rows, `{ width, height, data: ArrayBuffer }` (a copy out
 * of wasm memory, to transfer), which the page puts on its canvas as it is: no encoding here, no decoding
 * there. */
function rgba(source, render) {
  const { width, height, data } = unwrapper.renderLayoutRgba(source, render);
  return { width, height, data: data.buffer };
}

/** `run(options)` (an unwrap or a repack, with `layout_only`) sent as the "result" with its layout as RGBA rows
 * (`image`), then its GLB and metrics as the "details"; its PNG (for the download) is [sendPng]'s, after the
 * comparison table where one follows. */
function sendLayoutFirst(id, options, render, run) {
  const out = run({ ...options, layout_only: true });
  const image = rgba(null, render);
  const msg = { ...out, seed: options.sample?.seed ?? 0, uv: out.uv.buffer, image };
  send(id, "result", msg, [out.uv.buffer, image.data]);
  send(id, "progress", { stage: "export", done: 0, total: 1 });
  const { glb, metrics } = unwrapper.exportLast();
  send(id, "details", { glb: glb.buffer, metrics }, [glb.buffer]);
}

/** The last unwrap's layout as PNG (`png`, for the download), drawn with `render`. */
function sendPng(id, render) {
  const layout = png(null, render);
  send(id, "png", { png: layout }, [layout]);
}

function unwrapChosen(id, options, render) {
  const progress = (p) => send(id, "progress", { ...p });
  sendLayoutFirst(id, options, render, (o) => unwrapper.unwrap(files, o, progress));
}

/** The file's own layout as RGBA rows (`image`), or why there is none (`error`). */
function ownLayout(id, render) {
  try {
    const image = rgba(files, render);
    send(id, "own", { image }, [image.data]);
  } catch (e) {
    send(id, "own", { error: e.message });
  }
}

const ops = {
  keep(id, msg) {
    files = Object.fromEntries(Object.entries(msg.files).map(([name, buf]) => [name, new Uint8Array(buf)]));
    return "quiet";
  },
  load(id, msg) {
    files = Object.fromEntries(Object.entries(msg.files).map(([name, buf]) => [name, new Uint8Array(buf)]));
    send(id, "progress", { stage: "parse", done: 0, total: 1 });
    const mesh = unwrapper.meshData(files, msg.options);
    const arrays = [mesh.positions.buffer, mesh.indices.buffer, mesh.normals.buffer];
    if (mesh.uv) arrays.push(mesh.uv.buffer);
    send(id, "mesh", { mesh }, arrays);
    // the chosen method first, so its layout shows as soon as it is ready; the file's own layout and the
    // comparison table after it
    unwrapChosen(id, msg.options, msg.render);
    ownLayout(id, msg.render);
    const rows = unwrapper.compare(files, msg.options, (p) => send(id, "progress", { ...p }));
    send(id, "table", { rows });
    sendPng(id, msg.render);
  },
  unwrap(id, msg) {
    if (!files) throw new Error("no file loaded");
    unwrapChosen(id, msg.options, msg.render);
    if (msg.table) {
      const rows = unwrapper.compare(files, msg.options, (p) => send(id, "progress", { ...p }));
      send(id, "table", { rows });
    }
    sendPng(id, msg.render);
  },
  // new packing options only (stack copies, pack by shape): the last unwrap's islands are packed again
  repack(id, msg) {
    const progress = (p) => send(id, "progress", { ...p });
    sendLayoutFirst(id, msg.options, msg.render, (o) => unwrapper.repack(o, progress));
    sendPng(id, msg.render);
  },
  candidates(id, msg) {
    if (!files) throw new Error("no file loaded");
    const count = Math.max(1, Math.min(8, msg.count ?? 4));
    const seed = msg.options.sample?.seed ?? 0;
    const list = [];
    const transfer = [];
    for (let i = 1; i <= count; i++) {
      const options = { ...msg.options, sample: { ...msg.options.sample, seed: seed + i } };
      const [one, buffers] = unwrapOnce(id, options, msg.render);
      list.push(one);
      transfer.push(...buffers);
    }
    send(id, "candidates", { list }, transfer);
  },
  // the default unwrap on the sample's own seams (layout first, as "load" does) and on new seams, both layout
  // images and the comparison table, with an unwrapper of its own that is freed after
  async warmup(id, msg) {
    const res = await fetch(new URL(`./samples/${WARMUP_SAMPLE}`, import.meta.url));
    if (!res.ok) throw new Error(`${WARMUP_SAMPLE}: HTTP ${res.status}`);
    const sample = { [WARMUP_SAMPLE]: new Uint8Array(await res.arrayBuffer()) };
    const u = new Unwrapper(modelWeights ?? undefined);
    try {
      const options = u.defaultOptions();
      u.meshData(sample, options);
      u.unwrap(sample, { ...options, layout_only: true });
      u.renderLayoutRgba(null, msg.render);
      u.exportLast();
      u.renderLayout(null, msg.render);
      u.renderLayoutRgba(sample, msg.render);
      u.compare(sample, options);
      u.unwrap(sample, { ...options, reseam: true });
    } finally {
      u.free();
    }
  },
  render(id, msg) {
    if (!files) throw new Error("no file loaded");
    if (msg.own !== false) ownLayout(id, { ...msg.render, highlight: null });
    const layout = png(null, msg.render);
    send(id, "result-png", { png: layout }, [layout]);
  },
};

onmessage = async (e) => {
  const msg = e.data;
  await ready;
  if (!unwrapper) return; // "fatal" was sent
  try {
    const op = ops[msg.op];
    if (!op) throw new Error(`unknown request ${msg.op}`);
    if ((await op(msg.id, msg)) !== "quiet") send(msg.id, "done");
  } catch (err) {
    // A RuntimeError is a trap (a bug, not bad input): this instance must not be used again.
    const trap = err instanceof WebAssembly.RuntimeError;
    send(msg.id, "error", { message: err?.message ?? String(err), trap });
  }
};
