// Browser benchmark: the wasm modules' sizes, the time until the page's engine is ready, and the time from
// picking each built-in sample (and dropping each file of FILES, the 10k-vertex temple) to its first layout
// (the default method's, shown before the other methods are scored) and to the filled comparison table, in
// headless Chromium; picked as soon as the page is ready, and again once the page's engine warm-up
// (www/worker.js, request "warmup") has finished; beside them, the same file's default unwrap in this Node process (`Node,
// ms`) and the warmed page's first layout over it. Run by `./build.sh bench`, or `node tests/e2e/bench.mjs [runs] [--www DIR]...`:
// each --www DIR (a built copy of www/, e.g. from another commit after its `./build.sh wasm`) is measured
// beside the repository's www/, the pages taking turns run by run, so a noisy machine slows them alike.
import { spawn } from "node:child_process";
import { readFileSync, statSync } from "node:fs";
import net from "node:net";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { gzipSync } from "node:zlib";

import { chromium } from "playwright-core";

import { loadDreamuv, shippedWeights } from "../node/load.mjs";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const args = process.argv.slice(2);
const others = args.flatMap((a, i) => (args[i - 1] === "--www" ? [path.resolve(a)] : []));
const runs = Math.max(1, Number(args.find((a, i) => /^\d+$/.test(a) && args[i - 1] !== "--www") ?? 3));
// meshes opened from disk like a user's file, beside the built-in samples
const FILES = [path.join(root, "tests/fixtures/bench/rome_vesta.glb")];
const ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
  "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"];

// the engine (worker) and the 3D view (main thread)
for (const name of ["dreamuv_bg.wasm", "dreamuv_viewer_bg.wasm"]) {
  const file = path.join(root, "www", "pkg", name);
  const raw = statSync(file).size;
  const gz = gzipSync(readFileSync(file), { level: 9 }).length;
  console.log(`wasm size: ${(raw / 1024).toFixed(1)} KiB raw, ${(gz / 1024).toFixed(1)} KiB gzip (www/pkg/${name})`);
}

const freePort = () => new Promise((resolve) => {
  const s = net.createServer().listen(0, "127.0.0.1", () => {
    const { port } = s.address();
    s.close(() => resolve(port));
  });
});
const servers = [];
process.on("exit", () => {
  for (const server of servers) {
    try {
      process.kill(-server.pid, "SIGTERM");
    } catch {
      /* already gone */
    }
  }
});
/** Serve `dir` (null: the repository's www/) and wait until it answers; its base URL. */
async function serve(dir) {
  const port = await freePort();
  const server = spawn(path.join(root, "build.sh"), ["serve", String(port), ...(dir ? [dir] : [])], { cwd: root, detached: true, stdio: "ignore" });
  servers.push(server);
  const base = `http://127.0.0.1:${port}/`;
  for (let i = 0; ; i++) {
    try {
      if ((await fetch(base)).ok) break;
    } catch {
      if (i > 200) throw new Error(`no server at ${base}`);
    }
    await new Promise((r) => setTimeout(r, 100));
  }
  return base;
}
const pages = [{ name: "www", base: await serve(null) }];
for (const dir of others) pages.push({ name: path.relative(process.cwd(), dir) || dir, base: await serve(dir) });
const base = pages[0].base;

const browser = await chromium.launch({ executablePath, headless: true, args: ARGS });
console.log(`${browser.version()}, headless, ${runs} run(s) per sample, each in a fresh browser context (cold cache)`);

/** ms from picking `sample` (a built-in sample's name, or a path to open through the file input) to its first
 * layout (the new layout's caption is set) and to the status line reading "done in" (or "failed": the
 * comparison table filled in), measured in the page. */
async function timeUntilDone(page, sample) {
  const file = sample.includes("/") ? sample : null;
  if (file) {
    // the clock starts when the page sees the file (the input's change event), as for a user's pick
    await page.evaluate(() => {
      window.picked = new Promise((resolve) =>
        document.getElementById("file").addEventListener("change", () => resolve(performance.now()), { once: true, capture: true }));
    });
  }
  const done = page.evaluate((name) => new Promise((resolve) => {
    const status = document.getElementById("status");
    const caption = document.getElementById("layout-caption");
    let t0 = performance.now();
    if (name === null) window.picked.then((t) => (t0 = t));
    let layout = NaN;
    const first = new MutationObserver(() => {
      if (/New layout/.test(caption.textContent)) {
        layout = performance.now() - t0;
        first.disconnect();
      }
    });
    caption.textContent = "";
    first.observe(caption, { childList: true, characterData: true, subtree: true });
    const obs = new MutationObserver(() => {
      if (/done in|failed/.test(status.textContent)) {
        obs.disconnect();
        first.disconnect();
        resolve({ layout, ms: performance.now() - t0, status: status.textContent });
      }
    });
    obs.observe(status, { childList: true, characterData: true, subtree: true });
    if (name !== null) document.querySelector(`button[data-sample="${name}"]`).click();
  }), file ? null : sample);
  if (file) await page.setInputFiles("#file", file);
  return done;
}

const samples = await (async () => {
  const ctx = await browser.newContext();
  const page = await ctx.newPage();
  await page.goto(base);
  const names = await page.$$eval("button[data-sample]", (bs) => bs.map((b) => b.dataset.sample));
  await ctx.close();
  return [...names, ...FILES];
})();

const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

// the same files' unwrap with the page's default method in this Node process, with the engine and weights of www/pkg, before the
// browser starts: what the page's first layout is compared with (a warm engine, a new Unwrapper per run so
// every run parses the file, median of 7 after two untimed runs)
const engine = await loadDreamuv();
const weights = shippedWeights();
const nodeMs = new Map();
for (const sample of samples) {
  const bytes = readFileSync(sample.includes("/") ? sample : path.join(root, "www", "samples", sample));
  const times = [];
  for (let r = 0; r < 9; r++) {
    const u = weights ? new engine.Unwrapper(weights) : new engine.Unwrapper();
    const method = u.defaultOptions().method; // the page's method
    const t0 = performance.now();
    u.unwrap(bytes, { method });
    if (r > 1) times.push(performance.now() - t0);
    u.free();
  }
  nodeMs.set(sample, median(times));
}
for (const p of pages) Object.assign(p, { rows: [], readyTimes: [], viewTimes: [], warmTimes: [], backend: "" });
for (const sample of samples) {
  const per = pages.map(() => ({ first: [], again: [], layouts: [], warmed: [], status: "" }));
  for (let r = 0; r < runs; r++) {
    // the pages in turn; each picked as soon as it is ready (the engine's code not yet optimised), and, in
    // another fresh context, once its warm-up has finished (as for a user who takes a moment to pick a file)
    for (const [k, p] of pages.entries()) {
      const m = per[k];
      for (const wait of [false, true]) {
        const ctx = await browser.newContext();
        const page = await ctx.newPage();
        const t0 = Date.now();
        await page.goto(p.base);
        await page.waitForFunction(() => /^Ready/.test(document.getElementById("status").textContent), null, { timeout: 60_000 });
        p.readyTimes.push(Date.now() - t0);
        await page.waitForFunction(() => /drawn with/.test(document.getElementById("view-backend").textContent), null, { timeout: 60_000 });
        p.viewTimes.push(Date.now() - t0);
        if (wait) {
          await page.waitForFunction(() => !["waiting", "running"].includes(document.documentElement.dataset.warm), null, { timeout: 60_000 });
          p.warmTimes.push(Date.now() - t0);
          m.warmed.push((await timeUntilDone(page, sample)).layout);
        } else {
          p.backend = await page.locator("#view-backend").textContent();
          const a = await timeUntilDone(page, sample);
          const b = await timeUntilDone(page, sample);
          m.first.push(a.ms);
          m.again.push(b.ms);
          m.layouts.push(a.layout);
          m.status = b.status;
        }
        await ctx.close();
      }
    }
  }
  for (const [k, p] of pages.entries()) {
    const m = per[k];
    p.rows.push({
      sample: sample.includes("/") ? path.relative(root, sample) : sample,
      "first layout, ms (median)": median(m.layouts).toFixed(0),
      "after the warm-up": median(m.warmed).toFixed(0),
      "with the table, ms (median)": median(m.first).toFixed(0),
      "again, ms (median)": median(m.again).toFixed(0),
      "Node, ms": nodeMs.get(sample).toFixed(0),
      "warmed / Node": (median(m.warmed) / nodeMs.get(sample)).toFixed(2),
      result: m.status.replace(/^.*?: done in \d+ ms, /, ""),
    });
  }
}
for (const p of pages) {
  if (pages.length > 1) console.log(`\n${p.name}:`);
  console.log(`page load to engine ready: ${median(p.readyTimes).toFixed(0)} ms (median of ${p.readyTimes.length})`);
  console.log(`page load to 3D view ready (${p.backend}): ${median(p.viewTimes).toFixed(0)} ms`);
  console.log(`page load to the end of the engine's warm-up: ${median(p.warmTimes).toFixed(0)} ms`);
  console.table(p.rows);
}
await browser.close();
process.exit(0);
