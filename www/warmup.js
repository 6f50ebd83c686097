// The engine's warm-up: a module worker the page starts once the engine is ready, while nothing else runs.
// A browser runs new WebAssembly code with a quick baseline compiler at first and optimises the functions
// that get busy; a first unwrap of a large mesh therefore takes about twice the time of the next one. This
// worker loads the same module (the browser shares its compiled code between the page's workers) and runs
// the work of a typical file on a built-in sample: the default unwrap on the file's seams and on new seams,
// both layout images and the comparison table, so the user's first file finds that code optimised. It holds
// no state the page needs: the page sends it its render options ({ render }) to start, stops it as soon as
// the user asks for anything, and once it has said how it went ({ ok } or { ok: false, message }).
import init, { Unwrapper } from "./pkg/dreamuv.js";
import { fetchWeights } from "./weights.js";

const SAMPLE = "han_bixie.glb";

const started = new Promise((resolve) => {
  onmessage = (e) => resolve(e.data);
});

try {
  const sample = new URL(`./samples/${SAMPLE}`, import.meta.url);
  const [, weights, res, { render }] = await Promise.all([init(), fetchWeights(), fetch(sample), started]);
  if (!res.ok) throw new Error(`${SAMPLE}: HTTP ${res.status}`);
  const files = { [SAMPLE]: new Uint8Array(await res.arrayBuffer()) };
  const u = new Unwrapper(weights ?? undefined);
  const options = u.defaultOptions();
  // the calls the page's engine makes for a file, in its order (www/worker.js: the layout first)
  u.unwrap(files, { ...options, layout_only: true });
  u.renderLayoutRgba(null, render);
  u.exportLast();
  u.renderLayout(null, render);
  u.renderLayout(files, render);
  u.compare(files, options);
  u.unwrap(files, { ...options, reseam: true });
  u.free();
  postMessage({ ok: true });
} catch (e) {
  // a warm-up that fails leaves the engine as fast as it is without one
  postMessage({ ok: false, message: e?.message ?? String(e) });
}
