// Wasm benchmark: time metrics() on each tests/fixtures/*.glb (or the .glb files given as arguments) and
// report the size of the wasm module. Run by `./build.sh bench`, or `node tests/node/bench.mjs [file.glb...]`.
import { readFileSync, statSync } from "node:fs";
import path from "node:path";
import { performance } from "node:perf_hooks";
import { gzipSync } from "node:zlib";

import { fixtureFiles, loadDreamuv, root, wasmPath } from "./load.mjs";

const MIN_RUNS = 3;
const MAX_RUNS = 50;
const MIN_MS = 500; // keep timing each file until this much time has passed (or MAX_RUNS)

const dreamuv = await loadDreamuv();
const files = process.argv.length > 2 ? process.argv.slice(2).map((f) => path.resolve(f)) : fixtureFiles();
console.log(`dreamuv ${dreamuv.version()} (wasm), Node ${process.version}`);

if (files.length === 0) {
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
}

const raw = statSync(wasmPath).size;
const gz = gzipSync(readFileSync(wasmPath), { level: 9 }).length;
console.log(`wasm size: ${(raw / 1024).toFixed(1)} KiB raw, ${(gz / 1024).toFixed(1)} KiB gzip (${path.relative(root, wasmPath)})`);
