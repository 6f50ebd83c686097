// The demo page: pick or drop a glTF, the worker unwraps it, the page shows the layouts, the metrics of the
// file's own UVs and of every method, and a 3D view with a checker. Every state has a visible message.
import { MeshView } from "./view3d.js";

const $ = (id) => document.getElementById(id);

const SAMPLES = [
  ["tool_axe.glb", "axe (104 triangles)"],
  ["helmet__hele_corinthian_b.glb", "helmet (296)"],
  ["han_bixie.glb", "bixie (1050)"],
];
const METHOD_LABELS = { gt: "the file's own", lscm: "LSCM", "lscm+align": "LSCM + align", harmonic: "harmonic", abf: "ABF++", "lscm+rectify": "LSCM + rectify", "lscm+rectify+aspect": "LSCM + rectify, proportions kept", "lscm+rectify+aspect+proportions": "LSCM + rectify, learned proportions", "lscm+straighten": "LSCM + learned straightening", model: "learned model", "model+rectify": "learned model + rectify" };
const LEARNED = new Set(["model", "model+rectify"]);
const STRAIGHTEN = "lscm+straighten"; // the method the straightening options are for
/** The straightening options as the engine names them, with the page's labels (for its error messages). */
const STRAIGHTEN_LABELS = { threshold: "threshold", max_distortion: "max distortion", attempts: "attempts" };
const CANDIDATES = 4; // layouts in the strip
const STAGE_LABELS = {
  parse: "reading the file",
  charts: "finding the charts",
  flatten: "flattening the charts",
  pack: "packing the islands",
  export: "writing the GLB",
  metrics: "scoring the layout",
  compare: "scoring every method",
};

const state = {
  worker: null,
  ready: false,
  nextId: 1,
  current: 0, // id of the request whose replies are shown
  name: "", // what is loaded, for messages and download names
  t0: 0,
  result: null, // last "result" message
  painted: null, // what showResult leaves until its layout has painted (afterPaint), run by flushPainted
  mesh: null,
  ownUv: null,
  viewStale: false, // the 3D view still shows the previous file's mesh (cleared by showMesh)
  shown: {}, // per layout canvas, how many images it was given (a PNG decoded after a newer one is dropped)
  view: null,
  defaults: null,
  files: null, // the page's own copy of what the user gave ({ name: ArrayBuffer }): survives a worker restart
  restarts: 0,
  busy: false,
  statusText: "", // the status line's text (shown at once, or with a busy status after BUSY_DELAY ms)
  busyShown: false, // whether the status line shows the busy status
  busyTimer: null,
  progress: 0, // the progress bar's fraction
  reseam: false, // the user's "cut new seams" (a mesh without UVs gets new seams whatever it says)
  compression: null, // the extensions the loaded model was decoded from (a Draco- or meshopt-compressed file)
  loads: 0, // counts the files given, so a decode that ends after the next file was given is dropped
  warmup: undefined, // the warm-up: its timer while it waits, its worker while it runs, null once it ended
};

// ------------------------------------------------------------------------------------------ messages

/** A request's busy status replaces the status line at once, but its later stages, the progress bar and the
 * Cancel button show only once the request has run for [BUSY_DELAY] ms; a final status (done, failed, ready)
 * shows at once. A small file is done before then, and each change of the status line is a frame for the
 * browser to lay out and paint while the engine's reply waits behind it (in software, on two cores, such
 * frames took 10 ms each: a few of them doubled a small file's time to its first layout). */
const BUSY_DELAY = 150;

function setStatus(text, busy = false) {
  const first = busy && !state.busy; // a request starts: no stale "done" while it works
  state.busy = busy;
  state.statusText = text;
  if (!busy || state.busyShown) {
    clearTimeout(state.busyTimer);
    state.busyTimer = null;
    showStatus(busy);
    return;
  }
  if (first) showStatus(false);
  state.busyTimer ??= setTimeout(() => {
    state.busyTimer = null;
    if (state.busy) showStatus(true);
  }, BUSY_DELAY);
}

/** The status line as `setStatus` last set it; with the progress bar (at `state.progress`) and the Cancel
 * button when `full`. */
function showStatus(full) {
  state.busyShown = full;
  $("status").textContent = state.statusText;
  $("status").classList.toggle("busy", state.busy);
  $("progress").hidden = !full;
  $("progress").value = state.progress;
  $("cancel").hidden = !full;
}

/** The progress bar's fraction (shown with the busy status). */
function setProgress(fraction) {
  state.progress = fraction;
  if (state.busyShown) $("progress").value = fraction;
}

function showError(text) {
  $("error").textContent = text;
  $("error").hidden = !text;
}

function showWarnings(list) {
  const ul = $("warnings");
  ul.replaceChildren(...list.map((w) => Object.assign(document.createElement("li"), { textContent: w })));
  ul.hidden = list.length === 0;
}

/** Show `image` on the canvas `canvasId` (the new layout's, or the file's own): straight RGBA rows `{ width,
 * height, data: ArrayBuffer }`, drawn at once (the layout as the engine drew it, no encoding on either side),
 * or PNG bytes (a candidate's or a redrawn layout), decoded first while the canvas keeps what it showed (a
 * newer image wins); or nothing, with `emptyText` in the placeholder `emptyId`. The canvas carries
 * `data-pending` while a PNG decodes. */
function setCanvasImage(canvasId, emptyId, image, emptyText) {
  const canvas = $(canvasId);
  const shown = (state.shown[canvasId] = (state.shown[canvasId] ?? 0) + 1);
  const current = () => state.shown[canvasId] === shown;
  delete canvas.dataset.pending;
  const reveal = (on) => {
    canvas.hidden = !on;
    $(emptyId).hidden = on;
  };
  if (!image) {
    reveal(false);
    if (emptyText) $(emptyId).textContent = emptyText;
    return;
  }
  const paint = (width, height, draw) => {
    if (canvas.width !== width) canvas.width = width;
    if (canvas.height !== height) canvas.height = height;
    draw(canvas.getContext("2d"));
    reveal(true);
  };
  if (!(image instanceof ArrayBuffer)) {
    const { width, height, data } = image;
    paint(width, height, (ctx) => ctx.putImageData(new ImageData(new Uint8ClampedArray(data), width, height), 0, 0));
    return;
  }
  canvas.dataset.pending = "";
  createImageBitmap(new Blob([image], { type: "image/png" }))
    .then((bitmap) => {
      if (current()) paint(bitmap.width, bitmap.height, (ctx) => ctx.drawImage(bitmap, 0, 0));
      bitmap.close();
    })
    .catch((e) => {
      if (current()) setCanvasImage(canvasId, emptyId, null, `The layout image could not be shown: ${e.message ?? e}`);
    })
    .finally(() => {
      if (current()) delete canvas.dataset.pending;
    });
}

/** The new layout's canvas: see [setCanvasImage]. */
const setLayout = (image, emptyText) => setCanvasImage("layout", "layout-empty", image, emptyText);

/** The file's own layout's canvas: see [setCanvasImage]. */
const setOwnLayout = (image, emptyText) => setCanvasImage("own-layout", "own-empty", image, emptyText);

// ---------------------------------------------------------------------------------------------- worker

function startWorker() {
  state.ready = false;
  adopt(new Worker(new URL("./worker.js", import.meta.url), { type: "module" }));
}

/** Make `w` (a worker.js) the page's engine: its replies go to `onMessage`. */
function adopt(w) {
  w.onmessage = (e) => onMessage(e.data);
  w.onerror = (e) => {
    e.preventDefault();
    if (!state.everReady) {
      setStatus("The engine failed to start.");
      showError(`The engine (a Web Worker) failed: ${e.message || "see the browser console"}. ` +
        "Build the wasm package with ./build.sh wasm, then reload.");
      return;
    }
    // it ran before: it died while working (out of memory, a crash); start a new one and keep the file
    restartWorker(`The engine stopped unexpectedly (${e.message || "no message"}); it was restarted.`);
  };
  state.worker = w;
}

/** Stop the worker (whatever it is doing) and start a fresh one; the page keeps the user's file. */
function restartWorker(message) {
  state.worker.terminate();
  state.current = 0; // replies of the old worker are ignored
  state.lastUnwrap = null; // the new engine holds no layout to pack again
  state.restarts += 1;
  $("options").disabled = true;
  setStatus(`${message} Starting the engine again…`, true);
  state.afterRestart = message;
  startWorker();
}

/** Cancel button: abandon the running request. */
function cancel() {
  if (!state.busy) return;
  restartWorker(`${state.name || "The request"}: cancelled.`);
}

/** Copies of the page's files for the worker (transferred, so the page keeps its own). */
function copies(files) {
  return Object.fromEntries(Object.entries(files).map(([k, v]) => [k, v.slice(0)]));
}

/** Once the engine is ready and the page has been left alone for [WARMUP_DELAY] ms, a second engine warms up:
 * a browser runs new WebAssembly code with a quick baseline compiler at first and optimises the functions that
 * get busy, in each worker on its own, so a first unwrap of a large mesh takes about twice the time of the
 * next. The second engine (worker.js, "warmup") makes the calls a file makes on a built-in sample and, when it
 * has finished, becomes the page's engine (the first, which holds nothing yet, is stopped). Anything the user
 * asks for first stops the warm-up and goes to the first engine at once. `<html data-warm>` says where it is:
 * "waiting", "running", "done" (the warmed engine took over), "stopped" (the user asked for something first)
 * or "failed" (the reason is in the console; the first engine works as it does without a warm-up). */
const WARMUP_DELAY = 500;

function scheduleWarmup() {
  if (state.warmup !== undefined) return; // once per page
  state.warmup = setTimeout(startWarmup, WARMUP_DELAY);
  document.documentElement.dataset.warm = "waiting";
}

function startWarmup() {
  const w = new Worker(new URL("./worker.js", import.meta.url), { type: "module" });
  const failed = (message) => {
    console.warn(`dreamuv: the engine's warm-up failed: ${message}`);
    stopWarmup("failed");
  };
  w.onmessage = (e) => {
    const msg = e.data;
    if (msg.type === "ready") {
      // an engine without the model weights would not stand in for one with them
      if (msg.note) failed(msg.note);
      else w.postMessage({ id: 0, op: "warmup", render: renderOptions() }); // drawn as the page draws
    } else if (msg.type === "fatal" || msg.type === "error") {
      failed(msg.message);
    } else if (msg.type === "done" && state.warmup === w) {
      state.warmup = null;
      const cold = state.worker;
      adopt(w);
      cold.terminate();
      document.documentElement.dataset.warm = "done";
    }
  };
  w.onerror = (e) => {
    e.preventDefault();
    failed(e.message);
  };
  state.warmup = w;
  document.documentElement.dataset.warm = "running";
}

/** Stop the warm-up, or keep it from starting (it competes with real work for the cores): as soon as the
 * user picks something, and before every request. */
function stopWarmup(how = "stopped") {
  if (!state.warmup) return;
  if (state.warmup instanceof Worker) state.warmup.terminate();
  else clearTimeout(state.warmup);
  state.warmup = null;
  document.documentElement.dataset.warm = how;
}

function request(op, body = {}, transfer = []) {
  stopWarmup();
  const id = state.nextId++;
  state.current = id;
  state.t0 = performance.now();
  state.progress = 0;
  state.worker.postMessage({ id, op, ...body }, transfer);
  return id;
}

function options() {
  const num = (id, fallback) => {
    const v = Number($(id).value);
    return Number.isFinite(v) && $(id).value !== "" ? v : fallback;
  };
  const d = state.defaults;
  const s = d.straighten ?? {};
  return {
    ...d,
    method: $("method").value || d.method,
    pack: { ...d.pack, padding: num("padding", d.pack.padding), resolution: Math.round(num("resolution", d.pack.resolution)), stack: $("stack").checked, shapes: $("shapes").checked },
    // empty = the engine's defaults; a count is a whole number (below 1 the engine refuses it, naming it)
    straighten: {
      ...s,
      threshold: num("straighten-threshold", s.threshold ?? 0),
      max_distortion: num("straighten-max-distortion", s.max_distortion ?? 1.5),
      attempts: Math.max(0, Math.round(num("straighten-attempts", s.attempts ?? 4))),
    },
    uv_target: $("uv-target").value,
    reseam: $("reseam").checked,
    seams: { ...d.seams, mode: $("seam-mode").value },
    sample: { seed: Math.round(num("seed", 0)), steps: Math.round(num("steps", 2)), temperature: $("temperature").value === "" ? null : num("temperature", 1) },
  };
}

/** "cut new seams": the user's choice for a mesh with UVs; checked and fixed for one without (the engine
 * always cuts those). The seam source only matters where new seams are cut. */
function syncSeamControls() {
  const noUv = !!state.mesh && !state.mesh.uv;
  const box = $("reseam");
  box.disabled = noUv;
  box.checked = noUv || state.reseam;
  $("reseam-label").title = noUv
    ? "This mesh has no UVs of its own: new seams are always cut"
    : "Ignore the file's seams and cut new ones (a mesh without UVs always gets new seams)";
  $("seam-mode").disabled = !box.checked;
}

/** The straightening options apply to one method: enabled only while it is chosen. */
function syncStraightenControls() {
  $("straighten").disabled = $("method").value !== STRAIGHTEN;
}

/** Whether `opts` cut new seams with the learned seam model (for the hint when that fails). */
const learnedSeams = (opts) => opts.reseam && opts.seams?.mode === "learned";

/** Options that explore: the start noise at the given temperature, or the training distribution's (1). */
function exploring(opts) {
  return { ...opts, sample: { ...opts.sample, temperature: opts.sample.temperature ?? 1 } };
}

/** Show a result (an unwrap, or a candidate the user picked) as the new layout: its image and caption at
 * once, the rest (its islands for pointing, the charts list, the table row, the 3D view's UVs) after the
 * browser has painted them (`afterPaint`). */
function showResult(msg) {
  state.result = msg;
  state.pinned = null;
  state.hovered = undefined;
  // a "result" shows its layout as RGBA rows and gets its GLB and PNG with the "details" after it
  setLayout(msg.image ?? msg.png);
  const seed = LEARNED.has(msg.method) ? ` (seed ${msg.seed})` : "";
  $("layout-caption").textContent = `New layout: ${METHOD_LABELS[msg.method] ?? msg.method}${seed}`;
  $("download-glb").disabled = !msg.glb;
  $("download-png").disabled = !msg.png;
  showWarnings([...(state.notes ?? []), ...msg.warnings]);
  afterPaint(() => {
    if (state.result !== msg) return; // a newer result shows instead
    msg.uvArray ??= new Float32Array(msg.uv);
    msg.islands ??= islandsOf(msg.uvArray);
    showCharts(msg);
    upsertRow(msg);
    if (state.meshPending) showMesh();
    else updateView();
    showIsland(null);
    for (const b of $("candidates").querySelectorAll("button")) b.classList.toggle("chosen", b.candidate === msg);
  });
}

/** The 3D view gets a new file's mesh once the file's first layout has been painted, or after [MESH_DELAY] ms
 * when the layout takes longer: uploading and drawing the mesh (in software, on a machine without a GPU)
 * would otherwise compete with the engine and the layout for the cores (on two cores it made a small file's
 * first layout take twice as long). Until then it keeps the previous file's mesh: clearing it is a draw too. */
const MESH_DELAY = 1000;

function showMesh() {
  clearTimeout(state.meshTimer);
  state.meshTimer = null;
  if (state.viewStale) {
    // the previous file's mesh, kept until now; cleared in the same frame as the new one is drawn
    state.viewStale = false;
    state.view?.clear();
  }
  if (!state.meshPending) return;
  state.meshPending = false;
  if (state.view && state.mesh) state.view.setMesh(state.mesh);
  updateView();
}

/** Run `work` once the browser has painted what the current task changed (the next frame), or earlier when
 * `flushPainted()` asks for it; one is pending at a time (a newer one runs the older first). A hidden page
 * gets no frames: then it runs after 100 ms. */
function afterPaint(work) {
  flushPainted();
  let pending = true;
  const run = () => {
    if (!pending) return;
    pending = false;
    state.painted = null;
    work();
  };
  state.painted = run;
  requestAnimationFrame(() => setTimeout(run, 0));
  setTimeout(run, 100);
}

/** The work `afterPaint` holds back, done now (before what needs it: the next result, the table, pointing at
 * the layout, the end of the work). */
function flushPainted() {
  state.painted?.();
}

function showCandidates(list) {
  const strip = $("candidates");
  strip.replaceChildren(
    ...list.map((c, i) => {
      const b = Object.assign(document.createElement("button"), { type: "button", title: `use candidate ${i + 1}` });
      const url = URL.createObjectURL(new Blob([c.png], { type: "image/png" }));
      const img = Object.assign(document.createElement("img"), { src: url, alt: `candidate ${i + 1}` });
      img.onload = () => URL.revokeObjectURL(url);
      const flipped = c.metrics.flipped > 0 ? `, flipped ${fmt(100 * c.metrics.flipped)} %` : "";
      const cap = Object.assign(document.createElement("span"), { textContent: `seed ${c.seed}: pack ${fmt(c.metrics.pack)}${flipped}` });
      b.append(img, cap);
      b.candidate = c;
      b.addEventListener("click", () => showResult(c));
      return b;
    }),
  );
  strip.hidden = list.length === 0;
}

function updateSampling() {
  const learned = LEARNED.has($("method").value);
  $("sample-again").disabled = !learned || !state.rows;
  $("show-candidates").disabled = !learned || !state.rows;
}

const LAYOUT_SIZE = 768; // pixels of the drawn layouts
const LAYOUT_MARGIN = 4; // render.rs: pixels around [0,1]²

function renderOptions() {
  return { size: LAYOUT_SIZE, heat: $("heat").value || null, highlight: state.pinned ?? null };
}

// ------------------------------------------------------------------------------------ island highlight

/** UV islands of per-corner UVs (6 floats per face): faces sharing a UV vertex, numbered by first face as
 * the layout renderer numbers them. Returns { island: Uint32Array per face, sizes: faces per island }. */
function islandsOf(uv) {
  const faces = uv.length / 6;
  const parent = new Int32Array(faces).map((_, i) => i);
  const find = (i) => { while (parent[i] !== i) { parent[i] = parent[parent[i]]; i = parent[i]; } return i; };
  const seen = new Map();
  for (let f = 0; f < faces; f++) {
    for (let k = 0; k < 3; k++) {
      const key = `${uv[6 * f + 2 * k]},${uv[6 * f + 2 * k + 1]}`;
      const g = seen.get(key);
      if (g === undefined) seen.set(key, f);
      else parent[find(f)] = find(g);
    }
  }
  const id = new Map();
  const island = new Uint32Array(faces);
  const sizes = [];
  for (let f = 0; f < faces; f++) {
    const r = find(f);
    if (!id.has(r)) { id.set(r, sizes.length); sizes.push(0); }
    island[f] = id.get(r);
    sizes[island[f]] += 1;
  }
  return { island, sizes };
}

/** The face whose UV triangle contains (u, v), or -1. */
function faceAt(uv, u, v) {
  for (let f = 0, n = uv.length / 6; f < n; f++) {
    const o = 6 * f;
    const [ax, ay, bx, by, cx, cy] = [uv[o], uv[o + 1], uv[o + 2], uv[o + 3], uv[o + 4], uv[o + 5]];
    if (u < Math.min(ax, bx, cx) || u > Math.max(ax, bx, cx) || v < Math.min(ay, by, cy) || v > Math.max(ay, by, cy)) continue;
    const d1 = (bx - ax) * (v - ay) - (by - ay) * (u - ax);
    const d2 = (cx - bx) * (v - by) - (cy - by) * (u - bx);
    const d3 = (ax - cx) * (v - cy) - (ay - cy) * (u - cx);
    if ((d1 >= 0 && d2 >= 0 && d3 >= 0) || (d1 <= 0 && d2 <= 0 && d3 <= 0)) return f;
  }
  return -1;
}

/** The island under a pointer event on the new layout's image, or null. */
function islandUnder(e) {
  flushPainted();
  const r = state.result;
  if (!r?.islands) return null;
  const img = $("layout");
  const rect = img.getBoundingClientRect();
  const px = ((e.clientX - rect.left) / rect.width) * LAYOUT_SIZE;
  const py = ((e.clientY - rect.top) / rect.height) * LAYOUT_SIZE;
  const span = LAYOUT_SIZE - 2 * LAYOUT_MARGIN;
  const f = faceAt(r.uvArray, (px - LAYOUT_MARGIN) / span, (LAYOUT_SIZE - LAYOUT_MARGIN - py) / span);
  return f < 0 ? null : r.islands.island[f];
}

/** Highlight island `i` (or none) in the 3D view and say which it is. */
function showIsland(i) {
  const r = state.result;
  if (state.hovered === i) return;
  state.hovered = i;
  const info = $("island-info");
  if (i === null || !r?.islands) {
    state.view?.setHighlight(null);
    info.textContent = "Point at an island to find it on the mesh; click to pin it.";
    return;
  }
  state.view?.setHighlight(r.islands.island.map((x) => (x === i ? 1 : 0)));
  const pinned = state.pinned === i ? " (pinned; click it again to release)" : "";
  info.textContent = `Island ${i + 1} of ${r.islands.sizes.length}: ${plural(r.islands.sizes[i], "triangle")}${pinned}.`;
}

function wireIslands() {
  const img = $("layout");
  let pending = null;
  img.addEventListener("pointermove", (e) => {
    if (pending) return;
    pending = requestAnimationFrame(() => {
      pending = null;
      const i = islandUnder(e);
      showIsland(i ?? state.pinned ?? null);
    });
  });
  img.addEventListener("pointerleave", () => showIsland(state.pinned ?? null));
  img.addEventListener("click", (e) => {
    if (!state.result || state.busy) return;
    const i = islandUnder(e);
    state.pinned = i === null || i === state.pinned ? null : i;
    state.hovered = undefined;
    showIsland(state.pinned ?? i);
    // the layout redrawn with the pinned island bright and the others dimmed
    request("render", { render: renderOptions(), own: false });
  });
}

function onMessage(msg) {
  if (msg.type === "ready") return onReady(msg);
  if (msg.type === "fatal") {
    setStatus("The engine did not start.");
    showError(`${msg.message}. Build it with ./build.sh wasm, then reload.`);
    return;
  }
  if (msg.id !== state.current) return; // a reply to a request the user has replaced
  switch (msg.type) {
    case "progress": {
      const label = STAGE_LABELS[msg.stage] ?? msg.stage;
      const what = msg.method ? `: ${METHOD_LABELS[msg.method] ?? msg.method}` : "";
      const count = msg.total > 1 ? ` (${msg.done}/${msg.total})` : "";
      setStatus(`${state.name}: ${label}${what}${count}…`, true);
      setProgress(msg.total ? msg.done / msg.total : 0);
      break;
    }
    case "mesh":
      state.mesh = msg.mesh;
      state.ownUv = msg.mesh.uv;
      syncSeamControls();
      state.meshPending = true;
      clearTimeout(state.meshTimer);
      state.meshTimer = setTimeout(showMesh, MESH_DELAY);
      break;
    case "own":
      if (msg.image) setOwnLayout(msg.image);
      else setOwnLayout(null, `No own UVs to draw: ${msg.error}`);
      break;
    case "table":
      flushPainted();
      // it comes after the chosen method's result: that row keeps the numbers of its own unwrap
      state.rows = msg.rows;
      if (state.result) upsertRow(state.result);
      else showTable();
      break;
    case "result":
      state.lastUnwrap = msg; // the layout the engine keeps (what "repack" packs again)
      showResult(msg);
      break;
    case "details": {
      // the GLB and the metrics of the last "result", made after its layout was shown
      const r = state.lastUnwrap;
      if (!r) break;
      r.glb = msg.glb;
      r.metrics = msg.metrics;
      if (state.result === r) {
        $("download-glb").disabled = false;
        upsertRow(r);
      }
      break;
    }
    case "png": {
      // the last "result"'s layout as PNG, for the download, encoded after the comparison table
      const r = state.lastUnwrap;
      if (!r) break;
      r.png = msg.png;
      if (state.result === r) $("download-png").disabled = false;
      break;
    }
    case "candidates":
      state.lastUnwrap = msg.list[msg.list.length - 1];
      showCandidates(msg.list);
      if (msg.list.length) showResult(msg.list[0]);
      break;
    case "result-png":
      if (state.result) state.result.png = msg.png;
      setLayout(msg.png);
      break;
    case "done": {
      flushPainted();
      const ms = performance.now() - state.t0;
      const r = state.result;
      const pack = r?.metrics ? `, pack ${fmt(r.metrics.pack)}` : "";
      const summary = r ? `, ${r.faces} triangles, ${plural(r.charts.length, "chart")}${pack}` : "";
      setStatus(`${state.name}: done in ${ms.toFixed(0)} ms${summary}.`);
      $("options").disabled = false;
      $("legend").hidden = !$("heat").value;
      updateSampling();
      break;
    }
    case "error":
      showMesh(); // what of the file could be read
      $("options").disabled = false;
      setStatus(`${state.name}: failed.`);
      if (msg.trap) {
        showError(`${state.name}: internal error in the engine (${msg.message}). This is a bug, not a problem ` +
          "with your file; the engine was restarted, so you can try again or try another file.");
        restartWorker(`${state.name}: the engine failed.`);
      } else {
        const opts = options();
        const refused = /^invalid option (\w+)/.exec(msg.message)?.[1];
        const hint = learnedSeams(opts) && /seam/i.test(msg.message)
          ? ' (the learned seams failed: "seams: heuristic" cuts them by the rules instead)'
          : opts.method === STRAIGHTEN && Object.hasOwn(STRAIGHTEN_LABELS, refused)
            ? ` (the learned straightening's "${STRAIGHTEN_LABELS[refused]}")` : "";
        showError(`${state.name}: ${msg.message}${hint}`);
      }
      if (!state.result) {
        // nothing came out of this file: say so where the pictures would be
        const why = "Nothing to show: the file could not be used (see the message above).";
        if (!state.mesh) setOwnLayout(null, why);
        setLayout(null, why);
      }
      break;
  }
}

function onReady(msg) {
  state.ready = true;
  state.everReady = true;
  state.defaults = msg.defaults;
  if (state.afterRestart) {
    const note = state.afterRestart;
    state.afterRestart = null;
    $("options").disabled = false;
    if (state.files) {
      // the new worker gets the file back (nothing is recomputed until the user asks)
      const files = copies(state.files);
      request("keep", { files }, Object.values(files));
      setStatus(`${note} The file is still loaded: change the options if needed and press "Unwrap again".`);
    } else {
      setStatus(`${note} Drop a file, pick one, or try a sample.`);
    }
    return;
  }
  $("version").textContent = `dreamuv ${msg.version}`;
  const sel = $("method");
  if (!sel.options.length) {
    for (const m of msg.methods.filter((m) => m !== "gt")) sel.append(new Option(METHOD_LABELS[m] ?? m, m));
    sel.value = msg.defaults.method;
    $("padding").value = msg.defaults.pack.padding;
    $("resolution").value = msg.defaults.pack.resolution;
    $("stack").checked = msg.defaults.pack.stack;
    $("shapes").checked = msg.defaults.pack.shapes ?? true;
    const s = msg.defaults.straighten ?? {};
    if (s.max_distortion !== undefined) $("straighten-max-distortion").placeholder = String(s.max_distortion);
    if (s.attempts !== undefined) $("straighten-attempts").placeholder = String(s.attempts);
    syncStraightenControls();
    state.reseam = !!msg.defaults.reseam;
    syncSeamControls();
  }
  $("options").disabled = false;
  if (msg.note) setStatus(msg.note);
  else if (!state.name) setStatus("Ready: drop a file, pick one, or try a sample.");
  scheduleWarmup();
}

// -------------------------------------------------------------------------------------------- results

const plural = (n, word) => `${n} ${word}${n === 1 ? "" : "s"}`;
const fmt = (v, digits = 3) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : v.toFixed(digits));

function rowCells(metrics, ms) {
  const m = metrics;
  return [fmt(m.e_conf), fmt(m.e_iso), fmt(m.overlap * 100, 2), fmt(m.s_rect, 4), String(m.islands), fmt(m.pack),
    fmt(m.flipped * 100, 2), ms === undefined ? "" : ms.toFixed(0)];
}

function showTable() {
  const body = $("metrics").querySelector("tbody");
  body.replaceChildren();
  for (const r of state.rows) {
    const tr = document.createElement("tr");
    tr.dataset.method = r.method;
    const th = document.createElement("th");
    th.textContent = METHOD_LABELS[r.method] ?? r.method;
    tr.append(th);
    if (r.metrics) {
      for (const text of rowCells(r.metrics, r.ms)) {
        const td = document.createElement("td");
        td.className = "num";
        td.textContent = text;
        tr.append(td);
      }
    } else {
      const td = document.createElement("td");
      td.colSpan = 8;
      td.className = "missing";
      td.textContent = r.error;
      tr.append(td);
    }
    body.append(tr);
  }
  $("metrics").hidden = false;
  highlightRow();
}

/** The chosen method's row from its own unwrap (same numbers as its compare row, with this run's options). */
function upsertRow(result) {
  if (!state.rows) return;
  const row = state.rows.find((r) => r.method === result.method);
  if (row && result.metrics) {
    row.metrics = result.metrics;
    row.error = null;
  }
  showTable();
}

function highlightRow() {
  const chosen = state.result?.method ?? $("method").value;
  for (const tr of $("metrics").querySelectorAll("tbody tr")) tr.classList.toggle("chosen", tr.dataset.method === chosen);
}

function showCharts(r) {
  const fallbacks = r.charts.filter((c) => c.fallback);
  let text = `${plural(r.charts.length, "chart")}, ${r.faces} triangles.`;
  if (fallbacks.length) text += ` ${fallbacks.length} chart(s) fell back (${fallbacks.map((c) => `${c.id}: ${c.fallback}`).slice(0, 5).join("; ")}${fallbacks.length > 5 ? "; …" : ""}).`;
  $("charts").textContent = text;
}

function updateView() {
  if (!state.view || !state.mesh || state.meshPending) return; // a pending mesh gets its UVs when it is shown
  const own = $("view-uv").value === "own";
  const uv = own ? state.ownUv : state.result ? new Float32Array(state.result.uv) : null;
  state.view.setUv(uv);
  showSeamCount();
  $("view-error").hidden = !(own && !state.ownUv);
  $("view-error").textContent = "The file has no UVs of its own: the mesh is shown untextured.";
}

/** How many seam edges the 3D view has for its UVs (also on the canvas, as data-seams). */
function showSeamCount() {
  const n = state.view && state.mesh ? state.view.seamCount : 0;
  $("view3d").dataset.seams = String(n);
  $("seam-count").textContent = state.view && state.mesh ? `(${plural(n, "edge")})` : "";
}

// ---------------------------------------------------------------------------------------------- inputs

/** Start on a new set of files: `{ name: ArrayBuffer }`. `compression`: the extensions a compressed model
 * was decoded from (the downloaded GLB is compressed with them again), or null. */
function load(name, files, notes = [], compression = null) {
  if (!state.ready) {
    showError("The engine is still loading; try again in a moment.");
    return;
  }
  state.loads += 1; // a compressed file still being decoded is dropped
  clearFor(name, notes);
  state.files = files;
  state.compression = compression;
  setStatus(`${name}: starting…`, true);
  const sent = copies(files);
  request("load", { files: sent, options: options(), render: renderOptions() }, Object.values(sent));
}

/** Everything shown about the previous file, cleared for the file `name`. */
function clearFor(name, notes) {
  state.name = name;
  state.files = null;
  state.compression = null;
  state.result = null;
  state.rows = null;
  state.mesh = null;
  state.meshPending = false;
  clearTimeout(state.meshTimer);
  state.notes = notes;
  syncSeamControls();
  showError("");
  showWarnings(notes);
  $("metrics").hidden = true;
  $("charts").textContent = "";
  $("legend").hidden = true;
  // the 3D view is cleared when the new mesh is shown (`showMesh`), not now: clearing draws a frame, which (in
  // software, without a GPU) took the cores from a small file's first layout
  state.viewStale = true;
  state.meshTimer = setTimeout(showMesh, MESH_DELAY);
  showSeamCount();
  $("download-glb").disabled = true;
  $("download-png").disabled = true;
  setLayout(null, "Working…");
  setOwnLayout(null, "Working…");
  $("options").disabled = true;
}

// --------------------------------------------------------------------------------- compressed models

/** glTF's geometry compression extensions, which the engine does not read: the page decodes the file first. */
const COMPRESSION = {
  KHR_draco_mesh_compression: "Draco",
  EXT_meshopt_compression: "meshopt",
  KHR_meshopt_compression: "meshopt",
};

/** The compression extensions a .glb or .gltf (an ArrayBuffer) declares in extensionsUsed: [] when none, or
 * when its JSON cannot be read (the engine then says what is wrong with the file). */
function compressionOf(buffer) {
  try {
    const bytes = new Uint8Array(buffer);
    let json = bytes;
    if (bytes.length >= 20 && new TextDecoder().decode(bytes.subarray(0, 4)) === "glTF") {
      const view = new DataView(buffer);
      if (view.getUint32(16, true) !== 0x4e4f534a) return []; // the first chunk is not JSON
      json = bytes.subarray(20, 20 + view.getUint32(12, true));
    } else if (bytes.find((b) => b > 0x20) !== 0x7b) {
      return []; // neither a GLB nor a JSON object
    }
    const used = JSON.parse(new TextDecoder().decode(json)).extensionsUsed;
    return Array.isArray(used) ? used.filter((e) => Object.hasOwn(COMPRESSION, e)) : [];
  } catch {
    return [];
  }
}

let codecsModule = null;
/** www/vendor/codecs.js (glTF-Transform with the Draco and meshopt codecs), imported on first use. */
function codecs() {
  codecsModule ??= import("./vendor/codecs.js").catch((e) => {
    codecsModule = null;
    throw new Error(`the page's decoders did not load (${e.message}); build them with ./build.sh wasm`);
  });
  return codecsModule;
}

/** Start on files whose model is `files[key]`: a compressed model is decoded on the page first, into a plain
 * GLB for the engine; any other goes to the engine as it is. */
async function start(name, files, key, notes = []) {
  const used = compressionOf(files[key]);
  if (used.length === 0) return load(name, files, notes);
  if (!state.ready) {
    showError("The engine is still loading; try again in a moment.");
    return;
  }
  const seq = ++state.loads;
  const kind = [...new Set(used.map((e) => COMPRESSION[e]))].join(" and ");
  const what = `${name} is ${kind}-compressed (${used.join(", ")})`;
  clearFor(name, notes);
  setStatus(`${name}: decoding (${kind})…`);
  let glb;
  try {
    const c = await codecs();
    const unread = used.filter((e) => !c.SUPPORTED.includes(e));
    if (unread.length) throw new Error(`this page's decoders read ${c.SUPPORTED.join(" and ")}, not ${unread.join(", ")}`);
    glb = await c.decode(files, key, used);
  } catch (e) {
    if (seq !== state.loads) return; // another file was given meanwhile
    $("options").disabled = false;
    setStatus(`${name}: failed.`);
    showError(`${what}, and it could not be decoded: ${e?.message ?? e}.`);
    const why = "Nothing to show: the file could not be decoded (see the message above).";
    setOwnLayout(null, why);
    setLayout(null, why);
    return;
  }
  if (seq !== state.loads) return;
  const note = `${what}: decoded on this page; the downloaded GLB is compressed the same way.`;
  load(name, { [key.replace(/\.(glb|gltf)$/i, "") + ".glb"]: glb }, [...notes, note], used);
}

/** The GLB of `result` to download: compressed again with the decoded file's extensions. */
async function downloadable(result) {
  const used = state.compression;
  if (!used) return result.glb;
  try {
    result.compressed ??= await (await codecs()).encode(result.glb, used);
    return result.compressed;
  } catch (e) {
    showError(`${state.name}: the new GLB could not be compressed again (${e?.message ?? e}); it is downloaded uncompressed.`);
    return result.glb;
  }
}

function describe(files) {
  const models = files.filter((f) => /\.(glb|gltf)$/i.test(f.name));
  return models.length === 1 ? models[0].name : models.length ? `${models.length} models` : files[0]?.name ?? "files";
}

async function loadFiles(list) {
  stopWarmup(); // the user's file comes first (reading and decoding it take the cores too)
  const files = [...list].filter((f) => f && f.size >= 0);
  if (files.length === 0) {
    showError("No files were given.");
    return;
  }
  const models = files.filter((f) => /\.(glb|gltf)$/i.test(f.name));
  if (models.length === 0) {
    showError(`None of these is a .glb or .gltf file: ${files.map((f) => f.name).join(", ")}.`);
    return;
  }
  const cap = state.defaults?.load?.max_bytes;
  const big = cap ? files.filter((f) => f.size > cap) : [];
  if (big.length) {
    showError(`${big.map((f) => `${f.name} (${(f.size / 2 ** 20).toFixed(0)} MiB)`).join(", ")}: larger than this page's ` +
      `limit of ${(cap / 2 ** 20).toFixed(0)} MiB per file (load.max_bytes). The command-line tool takes larger files ` +
      "(dreamuv unwrap --max-mib).");
    return;
  }
  const map = {};
  for (const f of files) {
    const key = (f.relPath || f.webkitRelativePath || f.name).replace(/^\/+/, "");
    map[key] = await f.arrayBuffer();
  }
  const main = models.length > 1 ? models[0] : null;
  if (main) {
    const note = `${models.length} models were given; showing ${main.name}. Drop one model at a time to see the others.`;
    const keep = {};
    const mainKey = (main.relPath || main.webkitRelativePath || main.name).replace(/^\/+/, "");
    for (const [k, v] of Object.entries(map)) if (k === mainKey || !/\.(glb|gltf)$/i.test(k)) keep[k] = v;
    await start(main.name, keep, mainKey, [note]);
    return;
  }
  const model = Object.keys(map).find((k) => /\.(glb|gltf)$/i.test(k));
  await start(describe(files), map, model);
}

/** Every file under the dropped items (folders walked), each with `relPath` set. */
async function droppedFiles(dt) {
  const entries = [...dt.items].map((i) => i.webkitGetAsEntry?.()).filter(Boolean);
  if (entries.length === 0) return [...dt.files];
  const out = [];
  const walk = async (entry) => {
    if (entry.isFile) {
      const file = await new Promise((res, rej) => entry.file(res, rej));
      file.relPath = entry.fullPath;
      out.push(file);
    } else if (entry.isDirectory) {
      const reader = entry.createReader();
      for (;;) {
        const batch = await new Promise((res, rej) => reader.readEntries(res, rej));
        if (batch.length === 0) break;
        for (const e of batch) await walk(e);
      }
    }
  };
  for (const e of entries) await walk(e);
  return out;
}

async function loadSample(name) {
  stopWarmup();
  setStatus(`${name}: fetching the sample…`, true);
  try {
    const res = await fetch(`./samples/${name}`);
    if (!res.ok) throw new Error(`HTTP ${res.status}`);
    load(name, { [name]: await res.arrayBuffer() });
  } catch (e) {
    setStatus("");
    showError(`The sample ${name} could not be fetched (${e.message}).`);
  }
}

function download(buffer, name, type) {
  const url = URL.createObjectURL(new Blob([buffer], { type }));
  const a = Object.assign(document.createElement("a"), { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

const baseName = () => state.name.replace(/\.(glb|gltf)$/i, "") || "mesh";

function wire() {
  const drop = $("drop");
  $("file").addEventListener("change", (e) => { loadFiles(e.target.files); e.target.value = ""; });
  $("folder").addEventListener("change", (e) => { loadFiles(e.target.files); e.target.value = ""; });
  $("pick-folder").addEventListener("click", () => $("folder").click());
  drop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") $("file").click(); });
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", async (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    stopWarmup();
    loadFiles(await droppedFiles(e.dataTransfer));
  });
  for (const [file, label] of SAMPLES) {
    const b = Object.assign(document.createElement("button"), { type: "button", textContent: label });
    b.dataset.sample = file;
    b.addEventListener("click", () => loadSample(file));
    $("samples").append(b);
  }
  // table: score every method again too (options that change the charts, which every row is built on)
  const rerun = ({ table = false } = {}) => {
    if (!state.name || !state.files) return;
    if (!state.rows) return load(state.name, state.files, state.notes, state.compression); // the first run did not finish
    showError("");
    $("options").disabled = true;
    setStatus(`${state.name}: unwrapping…`, true);
    request("unwrap", { options: options(), render: renderOptions(), table });
  };
  $("run").addEventListener("click", () => rerun());
  $("cancel").addEventListener("click", cancel);
  $("method").addEventListener("change", () => { highlightRow(); updateSampling(); syncStraightenControls(); rerun(); });
  // the straightening options change only their method's layout (its row is updated from its unwrap)
  for (const id of ["straighten-threshold", "straighten-max-distortion", "straighten-attempts"]) {
    $(id).addEventListener("change", () => rerun());
  }
  // the seams make the charts every method flattens: the whole table is scored again
  $("reseam").addEventListener("change", () => {
    state.reseam = $("reseam").checked;
    syncSeamControls();
    rerun({ table: true });
  });
  $("seam-mode").addEventListener("change", () => rerun({ table: true }));
  // packing options alone: pack the shown layout's islands again, without flattening them again
  const repack = () => {
    if (!state.rows || !state.result || state.result !== state.lastUnwrap) return rerun();
    showError("");
    $("options").disabled = true;
    setStatus(`${state.name}: packing again…`, true);
    request("repack", { options: options(), render: renderOptions() });
  };
  $("stack").addEventListener("change", repack);
  $("shapes").addEventListener("change", repack);
  // the model is generative: another seed at a non-zero temperature is another plausible layout
  $("sample-again").addEventListener("click", () => {
    if (!state.name || !state.rows) return;
    $("seed").value = Math.round(Number($("seed").value) || 0) + 1;
    showError("");
    $("options").disabled = true;
    setStatus(`${state.name}: sampling again…`, true);
    request("unwrap", { options: exploring(options()), render: renderOptions() });
  });
  $("show-candidates").addEventListener("click", () => {
    if (!state.name || !state.rows) return;
    showError("");
    $("options").disabled = true;
    setStatus(`${state.name}: sampling ${CANDIDATES} candidates…`, true);
    request("candidates", { options: exploring(options()), count: CANDIDATES, render: renderOptions() });
  });
  $("heat").addEventListener("change", () => {
    $("legend").hidden = !$("heat").value;
    if (!state.result) return;
    setStatus(`${state.name}: drawing…`, true);
    request("render", { render: renderOptions() });
  });
  $("view-uv").addEventListener("change", updateView);
  $("show-seams").addEventListener("change", () => state.view?.setShowSeams($("show-seams").checked));
  $("download-glb").addEventListener("click", async () => {
    const r = state.result;
    if (!r) return;
    const name = `${baseName()}.${r.method.replaceAll("+", "_")}.glb`;
    download(await downloadable(r), name, "model/gltf-binary");
  });
  $("download-png").addEventListener("click", () => {
    if (state.result) download(state.result.png, `${baseName()}.${state.result.method.replaceAll("+", "_")}.png`, "image/png");
  });
}

/** The 3D view loads beside the engine; a mesh that arrived first is shown once it is ready. */
async function startView() {
  const off = (e) => {
    $("view-off").hidden = false;
    $("view-off").textContent = `The 3D view is off: ${e.message}`;
  };
  try {
    const view = await MeshView.create($("view3d"));
    view.onerror = off;
    state.view = view;
    view.setShowSeams($("show-seams").checked);
    $("view-backend").textContent = `drawn with ${view.backend}`;
    if (state.mesh && !state.meshPending) {
      view.setMesh(state.mesh);
      updateView();
    }
  } catch (e) {
    off(e instanceof Error ? e : new Error(String(e)));
  }
}

function main() {
  wire();
  wireIslands();
  startView();
  if (typeof Worker === "undefined" || typeof WebAssembly === "undefined") {
    setStatus("This browser cannot run the engine.");
    showError("This page needs Web Workers and WebAssembly.");
    return;
  }
  startWorker();
}

main();
