// Load the wasm package built by `./build.sh wasm` (www/pkg) into Node, synchronously from its bytes.
import { existsSync, readFileSync, readdirSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const pkgDir = path.join(root, "www", "pkg");
export const wasmPath = path.join(pkgDir, "dreamuv_bg.wasm");
export const leanWasmPath = path.join(pkgDir, "dreamuv_lean_bg.wasm");

/** The wasm-bindgen module `www/pkg/<name>.js`, initialised synchronously from `<name>_bg.wasm`. */
async function loadModule(name) {
  const glue = path.join(pkgDir, `${name}.js`);
  const wasm = path.join(pkgDir, `${name}_bg.wasm`);
  if (!existsSync(glue) || !existsSync(wasm)) {
    throw new Error(`${path.relative(root, pkgDir)} has no ${name}.js: run ./build.sh wasm`);
  }
  const mod = await import(pathToFileURL(glue).href);
  mod.initSync({ module: readFileSync(wasm) });
  return mod;
}

/** The initialised engine, `www/pkg/dreamuv.js`. */
export const loadDreamuv = () => loadModule("dreamuv");

/** The initialised lean engine, `www/pkg/dreamuv_lean.js` (plain arrays only: what the npm package loads). */
export const loadLean = () => loadModule("dreamuv_lean");

/** Paths of the `.glb` fixtures in tests/fixtures (empty when there are none). */
export function fixtureFiles() {
  const dir = path.join(root, "tests", "fixtures");
  if (!existsSync(dir)) return [];
  return readdirSync(dir)
    .filter((f) => f.toLowerCase().endsWith(".glb"))
    .sort()
    .map((f) => path.join(dir, f));
}

/** The fixtures plus the benchmark meshes in tests/fixtures/bench (the 10k-vertex mesh). */
export function benchFiles() {
  const dir = path.join(root, "tests", "fixtures", "bench");
  const extra = existsSync(dir)
    ? readdirSync(dir)
        .filter((f) => f.toLowerCase().endsWith(".glb"))
        .sort()
        .map((f) => path.join(dir, f))
    : [];
  return [...fixtureFiles(), ...extra];
}

/** The shipped model weights as copied into www/pkg by `./build.sh wasm` (null when missing). */
export function shippedWeights() {
  const p = path.join(pkgDir, "default.safetensors");
  return existsSync(p) ? readFileSync(p) : null;
}

/** Compare paths component by component, as Rust's `Path` orders them (what `dreamuv eval` sorts by). */
function comparePaths(p, q) {
  const a = p.split(/[\\/]+/);
  const b = q.split(/[\\/]+/);
  for (let i = 0; i < Math.min(a.length, b.length); i++) {
    if (a[i] !== b[i]) return Buffer.compare(Buffer.from(a[i]), Buffer.from(b[i]));
  }
  return a.length - b.length;
}

/** The manifest rows of `split` (all without one), as paths under `root`, sorted like `dreamuv eval`. */
export function manifestFiles(root, split) {
  const text = readFileSync(path.join(root, "manifest.jsonl"), "utf8");
  const files = [];
  for (const line of text.split("\n")) {
    if (!line.trim()) continue;
    const row = JSON.parse(line);
    if (split !== undefined && row.split !== split) continue;
    if (typeof row.path === "string") files.push(path.join(root, row.path));
  }
  return files.sort(comparePaths);
}

/** The Khronos validator, installed by `npm ci --prefix tests/js` (the "npm deps" step of ./build.sh test), or
 * null where it is not installed. */
export function gltfValidator() {
  try {
    return createRequire(path.join(root, "tests", "js", "package.json"))("gltf-validator");
  } catch {
    return null;
  }
}
