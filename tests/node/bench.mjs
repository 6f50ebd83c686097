// Wasm benchmark (one thread, simd128): per file, metrics() of the file's own UVs, then a whole unwrap with
// LSCM + align (the baseline, same run) and with the shipped model at 1 and 4 Euler steps (on every chart), from
// which the cost of one sampling step per 1k vertices follows; the time to draw the page's layout image of the
// default unwrap; then new seams beside xatlas (watlas through glTF-Transform, tests/node's npm deps) in the same
// process; then generated shapes from outside the dataset (shapes.mjs) beside xatlas; then the sizes of the
// wasm modules (the engine and the lean engine). Files: tests/fixtures/*.glb
// and tests/fixtures/bench/*.glb (or the .glb files given as arguments, or `--data DATASET --split S --every N`
// for every Nth file of a dataset split), with the pooled time per 10k triangles at the end. Run by
// `./build.sh bench`, or `node tests/node/bench.mjs [file.glb...]` (`--shapes`: the generated shapes alone).
import { existsSync, readFileSync, statSync } from "node:fs";
import path from "node:path";
import { performance } from "node:perf_hooks";
import { gzipSync } from "node:zlib";

import { benchFiles, leanWasmPath, loadDreamuv, manifestFiles, root, shippedWeights, wasmPath } from "./load.mjs";
import { SHAPES } from "./shapes.mjs";

const MIN_RUNS = 3;
const MAX_RUNS = 50;
const MIN_MS = 500; // keep timing each file until this much time has passed (or MAX_RUNS)

const dreamuv = await loadDreamuv();
const shapesOnly = process.argv.includes("--shapes"); // the generated shapes alone
const files = (() => {
  // `--data DATASET [--split S] [--every N]`: the manifest rows of a split, every Nth as `dreamuv eval
  // --every N` takes them; otherwise the .glb files given, or the fixtures
  const args = process.argv.slice(2).filter((a) => a !== "--shapes");
  if (shapesOnly) return [];
  const opt = (name) => {
    const i = args.indexOf(name);
    return i >= 0 ? args.splice(i, 2)[1] : undefined;
  };
  const data = opt("--data");
  const split = opt("--split");
  const every = Math.max(1, Number(opt("--every") ?? 1) || 1);
  if (data) return manifestFiles(data, split).filter((_, i) => i % every === 0);
  return args.length > 0 ? args.map((f) => path.resolve(f)) : benchFiles();
})();
console.log(`dreamuv ${dreamuv.version()} (wasm), Node ${process.version}`);

if (shapesOnly) {
  // the shapes below only
} else if (files.length === 0) {
  console.log("no .glb files: add some to tests/fixtures/ or pass them as arguments");
} else {
  const rows = [];
  for (const file of files) {
    const bytes = readFileSync(file);
    const name = path.relative(root, file);
    const kib = (bytes.length / 1024).toFixed(1);
    let m;
    try {
      m = dreamuv.metrics(bytes); // warm-up, and the check that it works at all
    } catch (e) {
      rows.push({ file: name, KiB: kib, "ms/file": "-", runs: 0, result: `error: ${e.message}` });
      continue;
    }
    let runs = 0;
    const t0 = performance.now();
    while (runs < MIN_RUNS || (runs < MAX_RUNS && performance.now() - t0 < MIN_MS)) {
      dreamuv.metrics(bytes);
      runs += 1;
    }
    const ms = (performance.now() - t0) / runs;
    const result = `islands ${m.islands}, pack ${m.pack.toFixed(3)}, e_conf ${m.e_conf.toFixed(3)}`;
    rows.push({ file: name, KiB: kib, "ms/file": ms.toFixed(2), runs, result });
  }
  console.table(rows);
  await unwrapBench();
  await drawBench();
  await xatlasBench();
}
await shapesBench();

/**
 * The layout image as the page draws it (768 pixels, islands and seams) of each file's unwrap with the default
 * method: the first draw after an unwrap (a drawn layout is kept with its result), best of runs.
 */
async function drawBench() {
  const u = new dreamuv.Unwrapper(shippedWeights() ?? undefined);
  const rows = [];
  for (const file of files) {
    const bytes = readFileSync(file);
    const name = path.relative(root, file);
    try {
      u.unwrap(bytes, {});
    } catch (e) {
      rows.push({ file: name, result: `error: ${e.message}` });
      continue;
    }
    const [ms] = await timeInTurn([
      { prepare: () => u.unwrap(bytes, {}), run: () => u.renderLayoutRgba(null, { size: 768 }) },
    ]);
    rows.push({ file: name, faces: u.meshData(bytes).faces, "draw ms (768 px)": ms.toFixed(1) });
  }
  console.log("The layout image as the page draws it (768 px), first draw after an unwrap, best of runs:");
  console.table(rows);
}

async function unwrapBench() {
  const weights = shippedWeights();
  if (!weights) {
    console.log("www/pkg/default.safetensors missing: no model benchmark");
    return;
  }
  const u = new dreamuv.Unwrapper(weights);
  const rows = [];
  for (const file of files) {
    const bytes = readFileSync(file);
    const name = path.relative(root, file);
    let verts = 0;
    try {
      const mesh = u.meshData(bytes);
      verts = mesh.positions.length / 3;
    } catch (e) {
      rows.push({ file: name, result: `error: ${e.message}` });
      continue;
    }
    // the model on every chart, so that the step's cost is per vertex of the whole mesh
    const run = (method, steps) => ({
      run: () => u.unwrap(bytes, { method, sample: { steps }, model_min_triangles: 1 }),
    });
    const [lscm, m1, m4] = await timeInTurn([
      run("lscm+align", 8),
      run("model+rectify", 1),
      run("model+rectify", 4),
    ]);
    const perStep = (m4 - m1) / 3 / (verts / 1000);
    rows.push({
      file: name,
      vertices: verts,
      "lscm+align ms": lscm.toFixed(1),
      "model+rectify 1 step ms": m1.toFixed(1),
      "model+rectify 4 steps ms": m4.toFixed(1),
      "ratio (4 steps) to lscm+align": (m4 / lscm).toFixed(1),
      "ms per step per 1k vertices": perStep.toFixed(2),
    });
  }
  console.log("Whole unwrap (parse, charts, flatten, finalize, pack, export), best of runs:");
  console.table(rows);
}

/**
 * Best-of-runs wall time (ms) of each of `fs` (`{ run, prepare? }`: `run(prepare())`, either may be async,
 * `prepare` outside the timing), timed in turn, one run of each per round, so that a machine whose speed
 * drifts during the bench slows them alike: at least MIN_RUNS rounds, then until MIN_MS per function have
 * passed or MAX_RUNS rounds.
 */
async function timeInTurn(fs) {
  const best = fs.map(() => Infinity);
  const t0 = performance.now();
  const more = (round) =>
    round < MIN_RUNS || (round < MAX_RUNS && performance.now() - t0 < MIN_MS * fs.length);
  for (let round = 0; more(round); round++) {
    for (const [i, { run, prepare }] of fs.entries()) {
      const x = prepare ? await prepare() : undefined;
      const t = performance.now();
      await run(x);
      best[i] = Math.min(best[i], performance.now() - t);
    }
  }
  return best;
}

/**
 * The peer users would pick instead, in this process: xatlas (watlas through glTF-Transform's unwrap, the
 * document reduced to welded positions as tests/node/xatlas.mjs does, one atlas per file, xatlas's own pack
 * options) beside this crate's unwrap on new seams (`reseam`, parse and export included) with lscm+rectify
 * and with the default method (and, for the learned default, with the model on every chart:
 * `model_min_triangles: 1`); ms per 10k triangles.
 */
async function xatlasBench() {
  const gt = await loadXatlas();
  if (!gt) return;
  const io = new gt.core.NodeIO();
  const weights = shippedWeights();
  const u = new dreamuv.Unwrapper(weights ?? undefined);
  const defaultMethod = u.defaultOptions().method;
  const learned = defaultMethod.startsWith("model");
  const rows = [];
  for (const file of files) {
    const bytes = readFileSync(file);
    const name = path.relative(root, file);
    let faces = 0;
    try {
      faces = u.meshData(bytes).faces;
    } catch (e) {
      rows.push({ file: name, result: `error: ${e.message}` });
      continue;
    }
    const ours = (method, more = {}) => ({
      run: () => u.unwrap(bytes, { method, reseam: true, ...more }),
    });
    const prepare = async () => {
      const doc = await io.readBinary(new Uint8Array(bytes));
      doc.setLogger(new gt.core.Logger(gt.core.Logger.Verbosity.ERROR));
      for (const mesh of doc.getRoot().listMeshes()) {
        for (const prim of mesh.listPrimitives()) {
          for (const s of prim.listSemantics()) if (s !== "POSITION") prim.setAttribute(s, null);
        }
      }
      await doc.transform(gt.functions.weld());
      return doc;
    };
    const xatlasRun = {
      prepare,
      run: (doc) =>
        doc.transform(gt.functions.unwrap({ watlas: gt.watlas, overwrite: true, groupBy: "scene" })),
    };
    // the learned default also with the model on every chart, the tiny ones too (below its training minimum)
    const every = learned ? [ours(defaultMethod, { model_min_triangles: 1 })] : [];
    const [rectify, chosen, xatlas, everyChart] = await timeInTurn([
      ours("lscm+rectify"),
      ours(defaultMethod),
      xatlasRun,
      ...every,
    ]);
    const per10k = (ms) => (ms / (faces / 1e4)).toFixed(0);
    rows.push({
      file: name,
      triangles: faces,
      "lscm+rectify ms": rectify.toFixed(1),
      [`${defaultMethod} ms`]: chosen.toFixed(1),
      ...(learned ? { "model on every chart ms": everyChart.toFixed(1) } : {}),
      "xatlas ms": xatlas.toFixed(1),
      [`${defaultMethod} / xatlas`]: (chosen / xatlas).toFixed(2),
      "ms per 10k triangles (default, xatlas)": `${per10k(chosen)}, ${per10k(xatlas)}`,
      ms: { rectify, chosen, everyChart, xatlas },
    });
  }
  console.log("New seams, same process, best of runs: this crate (parse to GLB) beside xatlas (its unwrap transform):");
  console.table(rows.map(({ ms, ...shown }) => shown));
  const timed = rows.filter((r) => r.ms);
  if (timed.length > 1) {
    const sum = (f) => timed.reduce((s, r) => s + f(r), 0);
    const tris = sum((r) => r.triangles);
    const pooled = (k) => (sum((r) => r.ms[k]) / (tris / 1e4)).toFixed(0);
    const ratios = timed.map((r) => r.ms.chosen / r.ms.xatlas).sort((a, b) => a - b);
    console.log(`pooled over ${timed.length} files (${tris} triangles), ms per 10k triangles: lscm+rectify ${pooled("rectify")}, ` +
      `${defaultMethod} ${pooled("chosen")}${learned ? ` (the model on every chart ${pooled("everyChart")})` : ""}, ` +
      `xatlas ${pooled("xatlas")}; ${defaultMethod} / xatlas ` +
      `${(sum((r) => r.ms.chosen) / sum((r) => r.ms.xatlas)).toFixed(2)} pooled, ` +
      `${ratios[Math.floor(ratios.length / 2)].toFixed(2)} per file (median)`);
  }
}

/** glTF-Transform and watlas (tests/node's npm deps), initialised; null (said so) when they are missing. */
async function loadXatlas() {
  try {
    const gt = {
      core: await import("@gltf-transform/core"),
      functions: await import("@gltf-transform/functions"),
      watlas: await import("watlas"),
    };
    await gt.watlas.Initialize();
    return gt;
  } catch {
    console.log("xatlas: npm deps of tests/node missing (npm ci --prefix tests/node): no comparison");
    return null;
  }
}

/**
 * Meshes from outside the dataset (tests/node/shapes.mjs: spheres as three.js builds them, a torus, a torus
 * knot, a bent pipe, a capped cylinder, a box): the default method through `unwrapArrays` beside xatlas on
 * the same welded arrays (glTF-Transform's `unwrap`), timed in turn; charts, pack (`metrics()` of xatlas's
 * GLB) and ms each.
 */
async function shapesBench() {
  const gt = await loadXatlas();
  const u = new dreamuv.Unwrapper(shippedWeights() ?? undefined);
  const method = u.defaultOptions().method;
  const rows = [];
  for (const [name, make] of Object.entries(SHAPES)) {
    const shape = make();
    const ours = u.unwrapArrays(shape);
    const row = { shape: name, triangles: shape.indices.length / 3, [`${method} charts`]: ours.charts.length, pack: ours.metrics.pack.toFixed(3) };
    const document = async () => {
      const doc = new gt.core.Document();
      doc.setLogger(new gt.core.Logger(gt.core.Logger.Verbosity.ERROR));
      const buffer = doc.createBuffer();
      const accessor = (type, array) => doc.createAccessor().setType(type).setArray(array.slice()).setBuffer(buffer);
      const prim = doc.createPrimitive()
        .setAttribute("POSITION", accessor("VEC3", shape.positions))
        .setIndices(accessor("SCALAR", shape.indices));
      doc.createScene().addChild(doc.createNode().setMesh(doc.createMesh().addPrimitive(prim)));
      await doc.transform(gt.functions.weld());
      return doc;
    };
    const xatlasUnwrap = (doc) => doc.transform(gt.functions.unwrap({ watlas: gt.watlas, overwrite: true, groupBy: "scene" }));
    const runs = [{ run: () => u.unwrapArrays(shape) }];
    if (gt) runs.push({ prepare: document, run: xatlasUnwrap });
    const [ms, xatlasMs] = await timeInTurn(runs);
    row[`${method} ms`] = ms.toFixed(1);
    if (gt) {
      const doc = await document();
      await xatlasUnwrap(doc);
      const m = dreamuv.metrics(await new gt.core.NodeIO().writeBinary(doc));
      Object.assign(row, { "xatlas islands": m.islands, "xatlas pack": m.pack.toFixed(3), "xatlas ms": xatlasMs.toFixed(1), "ms / xatlas": (ms / xatlasMs).toFixed(2) });
    }
    rows.push(row);
  }
  console.log("Generated shapes from outside the dataset (tests/node/shapes.mjs), same process, best of runs: unwrapArrays beside xatlas:");
  console.table(rows);
}

for (const p of [wasmPath, leanWasmPath]) {
  if (!existsSync(p)) continue;
  const raw = statSync(p).size;
  const gz = gzipSync(readFileSync(p), { level: 9 }).length;
  console.log(`wasm size: ${(raw / 1024).toFixed(1)} KiB raw, ${(gz / 1024).toFixed(1)} KiB gzip (${path.relative(root, p)})`);
}
