// The demo page in a real browser: `./build.sh serve` on a free port, headless Chromium (Debian's
// /usr/bin/chromium, or $CHROMIUM) driven by playwright-core. Run by `./build.sh test` after the wasm build,
// or `node --test tests/e2e/` once www/pkg is built. Screenshots go to target/e2e/ ($CARGO_TARGET_DIR/e2e).
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import net from "node:net";
import path from "node:path";
import { after, before, test } from "node:test";
import { fileURLToPath } from "node:url";

import { Format, Logger, NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { draco, meshopt } from "@gltf-transform/functions";
import draco3d from "draco3dgltf";
import { MeshoptDecoder, MeshoptEncoder } from "meshoptimizer";
import { chromium } from "playwright-core";

import { cubeGltf } from "../node/gltf.mjs";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const outDir = path.join(process.env.CARGO_TARGET_DIR || path.join(root, "target"), "e2e");
const fixture = (name) => path.join(root, "tests", "fixtures", name);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const validator = createRequire(path.join(root, "tests", "js", "package.json"))("gltf-validator");

const LAUNCH_ARGS = [
  "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
  "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
];
const WORK_TIMEOUT = 60_000;

let server;
let browser;
let base;

async function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once("error", reject);
    s.listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

async function waitForServer(url, ms) {
  const end = Date.now() + ms;
  let last;
  while (Date.now() < end) {
    if (server.exitCode !== null) throw new Error(`./build.sh serve exited with ${server.exitCode}`);
    try {
      const res = await fetch(url);
      if (res.ok) return;
      last = `HTTP ${res.status}`;
    } catch (e) {
      last = e.message;
    }
    await new Promise((r) => setTimeout(r, 150));
  }
  throw new Error(`the server at ${url} did not answer: ${last}`);
}

function stopServer() {
  if (server && server.exitCode === null && server.signalCode === null) {
    try {
      process.kill(-server.pid, "SIGTERM"); // its own process group: build.sh and the python it runs
    } catch {
      server.kill("SIGTERM");
    }
  }
}

before(async () => {
  assert.ok(existsSync(path.join(root, "www", "pkg", "dreamuv_bg.wasm")), "www/pkg is not built: run ./build.sh wasm");
  assert.ok(existsSync(executablePath), `${executablePath} is missing: apt-get install chromium (or set CHROMIUM)`);
  mkdirSync(outDir, { recursive: true });
  const port = await freePort();
  base = `http://127.0.0.1:${port}/`;
  server = spawn(path.join(root, "build.sh"), ["serve", String(port)], { cwd: root, detached: true, stdio: ["ignore", "pipe", "pipe"] });
  let log = "";
  server.stdout.on("data", (d) => (log += d));
  server.stderr.on("data", (d) => (log += d));
  process.on("exit", stopServer);
  for (const sig of ["SIGINT", "SIGTERM"]) process.once(sig, () => { stopServer(); process.exit(130); });
  try {
    await waitForServer(base, 30_000);
  } catch (e) {
    throw new Error(`${e.message}\n${log}`);
  }
  browser = await chromium.launch({ executablePath, headless: true, args: LAUNCH_ARGS });
});

after(async () => {
  await browser?.close();
  stopServer();
});

/** A fresh page of `from` (default: the shared browser) at the demo, with page errors and console errors
 * collected, once the engine and the 3D view are up (only loaded when `ready` is false); `before(page)` runs
 * before it loads (routes, init scripts). */
async function openPage(t, from = browser, before = null, ready = true) {
  const context = await from.newContext({ viewport: { width: 1400, height: 1000 }, acceptDownloads: true });
  const page = await context.newPage();
  if (before) await before(page); // e.g. routes, set before the page loads
  const problems = [];
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  page.on("console", (m) => m.type() === "error" && problems.push(`console: ${m.text()}`));
  t.after(() => context.close());
  await page.goto(base);
  if (!ready) return { page, problems };
  await page.waitForFunction(() => /^Ready/.test(document.getElementById("status").textContent), null, { timeout: WORK_TIMEOUT });
  await page.waitForFunction(() => /drawn with/.test(document.getElementById("view-backend").textContent) ||
    !document.getElementById("view-off").hidden, null, { timeout: WORK_TIMEOUT });
  return { page, problems };
}

/** The status once work ends ("done in" or "failed"); with `name`, only a status about that file counts (the
 * previous file's status may still be showing when the next one is picked). */
async function waitDone(page, name = null) {
  await page.waitForFunction((n) => {
    const s = document.getElementById("status").textContent;
    return (n === null || s.startsWith(`${n}:`)) && (/done in/.test(s) || /failed/.test(s));
  }, name, { timeout: WORK_TIMEOUT });
  return page.locator("#status").textContent();
}

/** Non-background pixels of an <img> or <canvas> as a fraction, and the number of distinct colours. */
async function coverage(page, selector) {
  return page.evaluate(async (sel) => {
    const el = document.querySelector(sel);
    if (el instanceof HTMLImageElement) await el.decode();
    // the new layout's canvas, while a PNG it was given decodes (see setLayout in www/main.js)
    while ("pending" in el.dataset) await new Promise((r) => setTimeout(r, 10));
    // a GPU canvas keeps its pixels only until the frame is shown: a zero wheel step redraws it in this task
    if (el instanceof HTMLCanvasElement) el.dispatchEvent(new WheelEvent("wheel", { deltaY: 0, cancelable: true }));
    const w = el.naturalWidth || el.width, h = el.naturalHeight || el.height;
    const c = document.createElement("canvas");
    c.width = w;
    c.height = h;
    const ctx = c.getContext("2d");
    ctx.drawImage(el, 0, 0);
    const d = ctx.getImageData(0, 0, w, h).data;
    const bg = [d[0], d[1], d[2]];
    let other = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4 * 7) {
      if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 24) other++;
      colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    }
    return { fraction: other / (d.length / (4 * 7)), colours: colours.size, w, h };
  }, selector);
}

/** A sample of the 3D view's pixels as a string (redrawn first, in the same task, see `coverage`). */
async function viewPixels(page) {
  return page.evaluate(() => {
    const c = document.getElementById("view3d");
    c.dispatchEvent(new WheelEvent("wheel", { deltaY: 0, cancelable: true }));
    const x = Object.assign(document.createElement("canvas"), { width: c.width, height: c.height });
    x.getContext("2d").drawImage(c, 0, 0);
    return [...x.getContext("2d").getImageData(0, 0, c.width, c.height).data].filter((_, i) => i % 101 === 0).join(",");
  });
}

/** Pixels of the 3D view in the seams' colour (a magenta no face has: the checker is grey with a slight
 * tint, the highlight orange), redrawn first in the same task (see `coverage`). */
async function seamPixels(page) {
  return page.evaluate(() => {
    const c = document.getElementById("view3d");
    c.dispatchEvent(new WheelEvent("wheel", { deltaY: 0, cancelable: true }));
    const x = Object.assign(document.createElement("canvas"), { width: c.width, height: c.height });
    x.getContext("2d").drawImage(c, 0, 0);
    const d = x.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] - d[i + 1] > 120 && d[i + 2] - d[i + 1] > 60) n++;
    return n;
  });
}

/** A sample of the new layout's pixels as a string (once a PNG it was given has been decoded and drawn). */
async function layoutPixels(page) {
  await page.waitForFunction(() => !("pending" in document.getElementById("layout").dataset));
  return page.evaluate(() => {
    const c = document.getElementById("layout");
    return [...c.getContext("2d").getImageData(0, 0, c.width, c.height).data].filter((_, i) => i % 97 === 0).join(",");
  });
}

async function metricsTable(page) {
  return page.$$eval("#metrics tbody tr", (rows) =>
    rows.map((tr) => ({
      method: tr.dataset.method,
      chosen: tr.classList.contains("chosen"),
      cells: [...tr.querySelectorAll("td")].map((td) => td.textContent),
    })));
}

test("a dataset mesh: metrics table, layouts, 3D view, GLB and PNG downloads", async (t) => {
  const { page, problems } = await openPage(t);
  await page.setInputFiles("#file", fixture("helmet__hele_corinthian_b.glb"));
  const status = await waitDone(page);
  assert.match(status, /done in \d+ ms/, status);
  assert.equal(await page.locator("#error").isHidden(), true, await page.locator("#error").textContent());

  const rows = await metricsTable(page);
  // the classical methods, then the shipped model (./build.sh wasm puts its weights beside the wasm)
  assert.deepEqual(rows.map((r) => r.method), ["gt", "lscm", "lscm+align", "harmonic", "abf", "lscm+rectify", "lscm+rectify+aspect", "lscm+rectify+aspect+proportions", "lscm+straighten", "model", "model+rectify"]);
  for (const r of rows) {
    assert.equal(r.cells.length, 8, `${r.method}: ${r.cells}`);
    for (const cell of r.cells.slice(0, 7)) assert.ok(Number.isFinite(Number(cell)), `${r.method}: "${cell}" in ${r.cells}`);
  }
  // the default, with the weights loaded or not (chosen on val over the learned model+rectify)
  assert.equal(rows.find((r) => r.chosen)?.method, "lscm+rectify+aspect+proportions");
  assert.equal(await page.locator("#sample-again").isDisabled(), true, "a classical method has nothing to resample");

  const layout = await coverage(page, "#layout");
  assert.ok(layout.w >= 256 && layout.fraction > 0.05 && layout.colours > 10, `new layout looks blank: ${JSON.stringify(layout)}`);
  const own = await coverage(page, "#own-layout");
  assert.ok(own.fraction > 0.05, `own layout looks blank: ${JSON.stringify(own)}`);
  const view = await coverage(page, "#view3d");
  assert.ok(view.fraction > 0.02 && view.colours > 10, `3D view looks blank: ${JSON.stringify(view)}`);
  // this browser has no GPU adapter (--disable-gpu): the view falls back to WebGL2
  assert.equal(await page.locator("#view-backend").textContent(), "drawn with WebGL2");
  assert.equal(await page.locator("#view-off").isHidden(), true);
  await page.screenshot({ path: path.join(outDir, "helmet.png"), fullPage: true });

  const [glbDownload] = await Promise.all([page.waitForEvent("download"), page.click("#download-glb")]);
  assert.match(glbDownload.suggestedFilename(), /^helmet__hele_corinthian_b\.lscm_rectify_aspect_proportions\.glb$/);
  const glbPath = path.join(outDir, glbDownload.suggestedFilename());
  await glbDownload.saveAs(glbPath);
  const report = await validator.validateBytes(new Uint8Array(readFileSync(glbPath)), { maxIssues: 0 });
  const serious = report.issues.messages.filter((m) => m.severity <= 1);
  assert.equal(report.issues.numErrors + report.issues.numWarnings, 0, JSON.stringify(serious, null, 1));

  const [pngDownload] = await Promise.all([page.waitForEvent("download"), page.click("#download-png")]);
  const pngPath = path.join(outDir, pngDownload.suggestedFilename());
  await pngDownload.saveAs(pngPath);
  assert.equal(readFileSync(pngPath).subarray(1, 4).toString(), "PNG");
  // the layout shown (RGBA rows put on the canvas before the PNG was encoded) and the downloaded PNG are the
  // same pixels
  const png = readFileSync(pngPath).toString("base64");
  const samePixels = await page.evaluate(async (b64) => {
    const shown = document.getElementById("layout");
    const saved = new Image();
    saved.src = `data:image/png;base64,${b64}`;
    await saved.decode();
    const c = Object.assign(document.createElement("canvas"), { width: saved.naturalWidth, height: saved.naturalHeight });
    c.getContext("2d").drawImage(saved, 0, 0);
    const a = shown.getContext("2d").getImageData(0, 0, shown.width, shown.height).data;
    const b = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    return { tag: shown.tagName, pixels: a.length, equal: a.length === b.length && a.every((v, i) => v === b[i]) };
  }, png);
  assert.deepEqual(samePixels, { tag: "CANVAS", pixels: 768 * 768 * 4, equal: true });

  // the model is generative: "Sample again" draws another layout (next seed), and the candidate strip offers
  // several to pick from; picking one makes it the result
  await page.selectOption("#method", "model+rectify");
  await waitDone(page);
  assert.equal((await metricsTable(page)).find((r) => r.chosen)?.method, "model+rectify");
  const pixels = () => layoutPixels(page);
  const first = await pixels();
  await page.click("#sample-again");
  assert.match(await waitDone(page), /done in/);
  assert.equal(await page.locator("#seed").inputValue(), "1");
  assert.match(await page.locator("#layout-caption").textContent(), /seed 1/);
  const again = await pixels();
  assert.notEqual(again, first, "Sample again did not change the layout");
  await page.click("#show-candidates");
  assert.match(await waitDone(page), /done in/);
  const strip = page.locator("#candidates button");
  assert.equal(await strip.count(), 4);
  // the candidates come as PNGs, decoded onto the layout's canvas: the first is shown, then the one picked
  const shownFirst = await pixels();
  assert.notEqual(shownFirst, again, "the first candidate (seed 2) is not shown");
  await strip.nth(2).click();
  assert.match(await page.locator("#layout-caption").textContent(), /seed 4/);
  assert.notEqual(await pixels(), shownFirst, "the picked candidate (seed 4) is not shown");
  assert.equal(await strip.nth(2).evaluate((b) => b.classList.contains("chosen")), true);
  await page.screenshot({ path: path.join(outDir, "helmet-candidates.png"), fullPage: true });

  // another method re-runs in the worker and updates the highlighted row
  await page.selectOption("#method", "harmonic");
  await waitDone(page);
  assert.equal((await metricsTable(page)).find((r) => r.chosen)?.method, "harmonic");
  assert.match(await page.locator("#layout-caption").textContent(), /harmonic/);
  assert.equal(await page.locator("#sample-again").isDisabled(), true, "a classical method has nothing to resample");

  // "stack copies" changes packing only: the shown layout is packed again, not flattened again
  await page.evaluate(() => {
    window.statuses = [];
    const s = document.getElementById("status");
    new MutationObserver(() => window.statuses.push(s.textContent)).observe(s, { childList: true, characterData: true, subtree: true });
  });
  await page.click("#stack");
  assert.match(await waitDone(page), /done in/);
  const statuses = await page.evaluate(() => window.statuses);
  assert.ok(statuses.some((x) => /packing again/.test(x)), statuses.join(" | "));
  assert.ok(!statuses.some((x) => /flattening|finding the charts/.test(x)), statuses.join(" | "));
  assert.match(await page.locator("#layout-caption").textContent(), /harmonic/);
  await page.click("#stack");
  assert.match(await waitDone(page), /done in/);

  // heat map with its legend; the 3D view on the file's own UVs
  await page.selectOption("#heat", "conformal");
  await waitDone(page);
  assert.equal(await page.locator("#legend").isVisible(), true);
  await page.selectOption("#view-uv", "own");
  await page.screenshot({ path: path.join(outDir, "helmet-heat.png"), fullPage: true });
  assert.deepEqual(problems, []);
});

/** How the page's engine warm-up ended (`<html data-warm>` once it neither waits nor runs). */
async function warmEnd(page) {
  await page.waitForFunction(() => !["waiting", "running"].includes(document.documentElement.dataset.warm), null, { timeout: WORK_TIMEOUT });
  return page.evaluate(() => document.documentElement.dataset.warm);
}

test("the engine warms up while the page is idle, and not while it works", async (t) => {
  // left alone, the warm-up runs to its end without an error
  const { page, problems } = await openPage(t);
  assert.equal(await warmEnd(page), "done");
  // the warmed engine took over: the first one is gone, and the one left unwraps the user's file
  for (let i = 0; i < 50 && page.workers().length !== 1; i++) await new Promise((r) => setTimeout(r, 100));
  assert.equal(page.workers().length, 1, "the warm-up left two engines running");
  await page.click('button[data-sample="tool_axe.glb"]');
  assert.match(await waitDone(page, "tool_axe.glb"), /done in/);
  // a file picked while it runs stops it (held running here by holding back its sample) and is unwrapped
  const other = await openPage(t, browser, async (page) => {
    await page.route("**/samples/han_bixie.glb", () => {}); // never answered
  });
  await other.page.waitForFunction(() => document.documentElement.dataset.warm === "running", null, { timeout: WORK_TIMEOUT });
  await other.page.click('button[data-sample="tool_axe.glb"]');
  assert.match(await waitDone(other.page, "tool_axe.glb"), /done in/);
  assert.equal(await other.page.evaluate(() => document.documentElement.dataset.warm), "stopped");
  // one that cannot run says so, and the page works as without it
  const failing = await openPage(t, browser, (page) =>
    page.route("**/samples/han_bixie.glb", (route) => route.fulfill({ status: 404, body: "" })));
  assert.equal(await warmEnd(failing.page), "failed");
  await failing.page.click('button[data-sample="tool_axe.glb"]');
  assert.match(await waitDone(failing.page, "tool_axe.glb"), /done in/);
  // a file picked before it starts (here the moment the page says "Ready") keeps it from starting
  const fetched = [];
  const early = await openPage(t, browser, (page) => {
    page.on("request", (r) => fetched.push(new URL(r.url()).pathname));
    return page.addInitScript(() => {
      addEventListener("DOMContentLoaded", () => {
        const status = document.getElementById("status");
        new MutationObserver((_, obs) => {
          if (!/^Ready/.test(status.textContent)) return;
          obs.disconnect();
          window.warmWhenPicked = document.documentElement.dataset.warm;
          document.querySelector('button[data-sample="tool_axe.glb"]').click();
        }).observe(status, { childList: true, characterData: true, subtree: true });
      });
    });
  }, false);
  assert.match(await waitDone(early.page, "tool_axe.glb"), /done in/);
  assert.equal(await early.page.evaluate(() => window.warmWhenPicked), "waiting");
  assert.ok(!fetched.includes("/samples/han_bixie.glb"), "the warm-up started although a file was picked first");
  assert.equal(await early.page.evaluate(() => document.documentElement.dataset.warm), "stopped");
  assert.deepEqual([...problems, ...other.problems, ...failing.problems, ...early.problems], []);
});

test("a built-in sample loads from its button", async (t) => {
  const { page, problems } = await openPage(t);
  await page.click('button[data-sample="han_bixie.glb"]');
  const status = await waitDone(page);
  assert.match(status, /han_bixie\.glb: done in/, status);
  assert.match(await page.locator("#charts").textContent(), /charts?, 1050 triangles/);
  await page.screenshot({ path: path.join(outDir, "sample-bixie.png"), fullPage: true });
  assert.deepEqual(problems, []);
});

test("a .gltf with its .bin (no UVs) unwraps, and the page says it had no UVs", async (t) => {
  const { page, problems } = await openPage(t);
  const { json, bin } = cubeGltf("cube.bin");
  await page.setInputFiles("#file", [
    { name: "cube.gltf", mimeType: "model/gltf+json", buffer: Buffer.from(JSON.stringify(json)) },
    { name: "cube.bin", mimeType: "application/octet-stream", buffer: Buffer.from(bin) },
  ]);
  const status = await waitDone(page);
  assert.match(status, /cube\.gltf: done in/, status);
  assert.match(await page.locator("#warnings").textContent(), /no TEXCOORD_0/);
  assert.match(await page.locator("#own-empty").textContent(), /No own UVs/);
  const gt = (await metricsTable(page)).find((r) => r.method === "gt");
  assert.match(gt.cells.join(" "), /TEXCOORD_0/);
  // no UVs of its own: new seams are cut whatever the checkbox said, so it shows checked and fixed
  assert.equal(await page.locator("#reseam").isChecked(), true);
  assert.equal(await page.locator("#reseam").isDisabled(), true);
  assert.equal(await page.locator("#seam-mode").isDisabled(), false);
  // the .gltf alone: the page names the missing buffer
  await page.setInputFiles("#file", [{ name: "cube.gltf", mimeType: "model/gltf+json", buffer: Buffer.from(JSON.stringify(json)) }]);
  await waitDone(page);
  assert.match(await page.locator("#error").textContent(), /cube\.gltf: missing buffer 0 .*cube\.bin/);
  assert.deepEqual(problems, []);
});

test("a picked folder: the .gltf finds its buffer in a subfolder", async (t) => {
  const { page, problems } = await openPage(t);
  const dir = path.join(outDir, "folder-input");
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(path.join(dir, "scene", "buffers"), { recursive: true });
  const { json, bin } = cubeGltf("buffers/cube.bin");
  writeFileSync(path.join(dir, "scene", "cube.gltf"), JSON.stringify(json));
  writeFileSync(path.join(dir, "scene", "buffers", "cube.bin"), bin);
  writeFileSync(path.join(dir, "notes.txt"), "not a model");
  await page.setInputFiles("#folder", dir);
  const status = await waitDone(page);
  assert.match(status, /cube\.gltf: done in/, status);
  assert.match(await page.locator("#charts").textContent(), /12 triangles/);
  assert.deepEqual(problems, []);
});

test("bad files show what is wrong on the page", async (t) => {
  const { page, problems } = await openPage(t);
  const good = readFileSync(fixture("tool_axe.glb"));
  const cases = [
    ["garbage.glb", Buffer.from([0, 0xff, 0x13, 0x37, 0x42, 1, 2, 3]), /garbage\.glb: not a glTF file/],
    ["truncated.glb", good.subarray(0, 900), /truncated\.glb: malformed glTF/],
  ];
  for (const [name, buffer, re] of cases) {
    await page.setInputFiles("#file", [{ name, mimeType: "model/gltf-binary", buffer }]);
    const status = await waitDone(page, name);
    assert.match(status, /failed/, status);
    const error = page.locator("#error");
    assert.equal(await error.isVisible(), true);
    assert.match(await error.textContent(), re);
    if (name === "garbage.glb") await page.screenshot({ path: path.join(outDir, "error-garbage.png"), fullPage: true });
  }
  // a file that is not a model at all is refused before the engine sees it
  await page.setInputFiles("#file", [{ name: "notes.txt", mimeType: "text/plain", buffer: Buffer.from("hello") }]);
  assert.match(await page.locator("#error").textContent(), /None of these is a \.glb or \.gltf file: notes\.txt/);
  // and the page still works afterwards
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page, "tool_axe.glb"), /tool_axe\.glb: done in/);
  assert.equal(await page.locator("#error").isHidden(), true);
  assert.deepEqual(problems, []);
});


test("Cancel stops the work, restarts the engine and keeps the file", async (t) => {
  const { page, problems } = await openPage(t);
  // the 10k-vertex bench mesh: scoring every method takes long enough to cancel it
  await page.setInputFiles("#file", fixture("bench/rome_vesta.glb"));
  await page.locator("#cancel").waitFor({ state: "visible", timeout: WORK_TIMEOUT });
  await page.click("#cancel");
  await page.waitForFunction(() => /still loaded/.test(document.getElementById("status").textContent), null, { timeout: WORK_TIMEOUT });
  assert.match(await page.locator("#status").textContent(), /rome_vesta\.glb: cancelled/);
  assert.equal(await page.locator("#cancel").isHidden(), true);
  assert.equal(await page.locator("#options").isDisabled(), false);
  // the file is still there: a classical method runs on it in the new engine without picking it again
  await page.selectOption("#method", "lscm+align");
  const status = await waitDone(page);
  assert.match(status, /rome_vesta\.glb: done in/, status);
  assert.match(await page.locator("#charts").textContent(), /triangles/);
  assert.deepEqual(problems, []);
});

test("pointing at an island in the layout highlights it on the mesh; a click pins it", async (t) => {
  const { page, problems } = await openPage(t);
  await page.setInputFiles("#file", fixture("helmet__hele_corinthian_b.glb"));
  assert.match(await waitDone(page), /done in/);
  const view = () => viewPixels(page);
  const before = await view();
  const box = await page.locator("#layout").boundingBox();
  let found = null;
  for (let gy = 1; gy < 12 && !found; gy++) {
    for (let gx = 1; gx < 12 && !found; gx++) {
      await page.mouse.move(box.x + (box.width * gx) / 12, box.y + (box.height * gy) / 12);
      await page.waitForTimeout(30);
      const info = await page.locator("#island-info").textContent();
      if (/^Island \d+ of \d+: \d+ triangles?/.test(info)) found = [gx, gy, info];
    }
  }
  assert.ok(found, "no island found under the pointer anywhere on the layout");
  assert.notEqual(await view(), before, "the 3D view did not change for the highlighted island");
  await page.screenshot({ path: path.join(outDir, "helmet-island.png"), fullPage: true });
  await page.mouse.click(box.x + (box.width * found[0]) / 12, box.y + (box.height * found[1]) / 12);
  assert.match(await waitDone(page), /done in/);
  assert.match(await page.locator("#island-info").textContent(), /pinned/);
  // off the layout the pinned island stays highlighted
  await page.mouse.move(box.x - 20, box.y - 20);
  await page.waitForTimeout(50);
  assert.match(await page.locator("#island-info").textContent(), /pinned/);
  assert.deepEqual(problems, []);
});

test("the 3D view draws with WebGPU where the browser has an adapter, and orbits on a drag", async (t) => {
  // SwiftShader's Vulkan gives headless Chromium a software WebGPU adapter; without --disable-vulkan-surface
  // its canvas can be read back in the task that drew it
  const gpuBrowser = await chromium.launch({
    executablePath,
    headless: true,
    args: ["--headless=new", "--no-sandbox", "--no-first-run", "--disable-background-networking", "--disable-component-update",
      "--disable-sync", "--enable-unsafe-webgpu", "--enable-features=Vulkan,WebGPU", "--use-vulkan=swiftshader",
      "--use-webgpu-adapter=swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist"],
  });
  t.after(() => gpuBrowser.close());
  const { page, problems } = await openPage(t, gpuBrowser);
  assert.equal(await page.evaluate(async () => !!(await navigator.gpu?.requestAdapter())), true, "this Chromium has no WebGPU adapter");
  assert.equal(await page.locator("#view-backend").textContent(), "drawn with WebGPU", await page.locator("#view-off").textContent());
  await page.selectOption("#method", "lscm+rectify");
  await page.setInputFiles("#file", fixture("helmet__hele_corinthian_b.glb"));
  assert.match(await waitDone(page), /done in/);
  const view = await coverage(page, "#view3d");
  assert.ok(view.fraction > 0.02 && view.colours > 10, `3D view looks blank: ${JSON.stringify(view)}`);
  const pixels = () => viewPixels(page);
  const before = await pixels();
  const box = await page.locator("#view3d").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2 + 10, { steps: 4 });
  await page.mouse.up();
  assert.notEqual(await pixels(), before, "dragging did not turn the view");
  await page.screenshot({ path: path.join(outDir, "helmet-webgpu.png"), fullPage: true });
  // the seams' pipeline draws on WebGPU too (the helmet is one island: the axe has seams)
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page, "tool_axe.glb"), /done in/);
  assert.ok(Number(await page.locator("#view3d").getAttribute("data-seams")) > 0);
  assert.ok(await seamPixels(page) > 20, "no seams drawn with WebGPU");
  assert.deepEqual(problems, []);
});

test("without WebGPU and WebGL2 the page says the 3D view is off and still unwraps", async (t) => {
  const bare = await chromium.launch({ executablePath, headless: true, args: [...LAUNCH_ARGS, "--disable-webgl", "--disable-3d-apis"] });
  t.after(() => bare.close());
  const { page, problems } = await openPage(t, bare);
  assert.equal(await page.locator("#view-off").isVisible(), true);
  assert.match(await page.locator("#view-off").textContent(), /^The 3D view is off: this browser has neither WebGPU nor WebGL2 for the 3D view/);
  await page.selectOption("#method", "lscm+align");
  await page.setInputFiles("#file", fixture("helmet__hele_corinthian_b.glb"));
  assert.match(await waitDone(page), /done in/);
  const layout = await coverage(page, "#layout");
  assert.ok(layout.fraction > 0.05, `layout looks blank: ${JSON.stringify(layout)}`);
  assert.deepEqual(problems, []);
});

// From here on, what the page asks the worker (op, options and table of every message) lands in window.sent.
async function recordWorkerMessages(page) {
  await page.evaluate(() => {
    window.sent = [];
    const post = Worker.prototype.postMessage;
    Worker.prototype.postMessage = function (m, transfer) {
      window.sent.push(JSON.parse(JSON.stringify({ op: m.op, options: m.options, table: m.table })));
      return post.call(this, m, transfer);
    };
  });
}

test("cut new seams on a mesh with UVs: the options reach the worker, the table is scored again, seams drawn", async (t) => {
  const { page, problems } = await openPage(t);
  await recordWorkerMessages(page);
  assert.equal(await page.locator("#reseam").isChecked(), false);
  assert.equal(await page.locator("#seam-mode").inputValue(), "learned");
  assert.equal(await page.locator("#seam-mode").isDisabled(), true, "no new seams are cut: the seam source does not apply");
  assert.equal(await page.locator("#show-seams").isChecked(), true);
  await page.selectOption("#method", "lscm+align");
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page), /done in/);
  assert.equal(await page.locator("#reseam").isDisabled(), false);
  const last = () => page.evaluate(() => window.sent.at(-1));
  assert.equal((await last()).options.reseam, false);

  // the file's own seams, as laid out by the unwrap: drawn on the mesh
  const islands = async () => (await metricsTable(page)).map((r) => `${r.method}:${r.cells[4]}`).join(" ");
  const seamsOf = async () => Number(await page.locator("#view3d").getAttribute("data-seams"));
  const before = { islands: await islands(), seams: await seamsOf(), charts: await page.locator("#charts").textContent() };
  assert.ok(before.seams > 0, `no seams on the axe: ${before.seams}`);
  assert.match(await page.locator("#seam-count").textContent(), new RegExp(`\\(${before.seams} edges\\)`));
  assert.ok(await seamPixels(page) > 20, "the seams are not drawn on the 3D view");
  await page.click("#show-seams");
  assert.equal(await seamPixels(page), 0, "seams are drawn with show seams off");
  await page.click("#show-seams");
  assert.ok(await seamPixels(page) > 20);
  // the file's own UVs have seams too
  await page.selectOption("#view-uv", "own");
  assert.ok(await seamsOf() > 0);
  await page.selectOption("#view-uv", "new");

  // new seams (the learned seam source by default): unwrap and table again, other charts
  await page.click("#reseam");
  assert.match(await waitDone(page), /done in/);
  assert.equal(await page.locator("#error").isHidden(), true, await page.locator("#error").textContent());
  const reseamed = await last();
  assert.equal(reseamed.op, "unwrap");
  assert.equal(reseamed.table, true);
  assert.equal(reseamed.options.reseam, true);
  assert.equal(reseamed.options.seams.mode, "learned");
  assert.equal(await page.locator("#seam-mode").isDisabled(), false);
  const after = { islands: await islands(), seams: await seamsOf(), charts: await page.locator("#charts").textContent() };
  assert.notDeepEqual(after, before, "cutting new seams changed nothing");
  assert.notEqual(after.islands, before.islands, `the islands did not change: ${after.islands}`);
  assert.equal(after.islands.split(" ")[0], before.islands.split(" ")[0], "the file's own layout (gt) does not depend on the seams");
  assert.ok(after.seams > 0 && await seamPixels(page) > 20);
  await page.screenshot({ path: path.join(outDir, "axe-reseam.png"), fullPage: true });

  // the rule-based seams: another request, scored again
  await page.selectOption("#seam-mode", "heuristic");
  assert.match(await waitDone(page), /done in/);
  assert.equal(await page.locator("#error").isHidden(), true, await page.locator("#error").textContent());
  const heuristic = await last();
  assert.equal(heuristic.options.seams.mode, "heuristic");
  assert.equal(heuristic.table, true);
  // and back to the file's seams
  await page.click("#reseam");
  assert.match(await waitDone(page), /done in/);
  assert.equal((await last()).options.reseam, false);
  assert.equal(await islands(), before.islands);
  assert.equal(await seamsOf(), before.seams);
  assert.deepEqual(problems, []);
});

test("pack by shape and the learned straightening's options reach the engine; a refused value is named", async (t) => {
  const { page, problems } = await openPage(t);
  await recordWorkerMessages(page);
  const last = () => page.evaluate(() => window.sent.at(-1));
  // a typed value counts once it is committed (the field left), as a user does it
  const enter = async (selector, value) => {
    await page.fill(selector, value);
    await page.press(selector, "Tab");
  };
  const chosenCells = async () => (await metricsTable(page)).find((r) => r.chosen).cells.slice(0, 7).join(" ");

  // the straightening options belong to their method: off for the others
  const straightenOff = () => page.locator("#straighten-threshold").isDisabled();
  assert.equal(await straightenOff(), true, "the straightening options are on for the learned model");
  await page.selectOption("#method", "lscm+straighten");
  assert.equal(await straightenOff(), false);
  assert.equal(await page.locator("#straighten-max-distortion").getAttribute("placeholder"), "1.5");
  assert.equal(await page.locator("#straighten-attempts").getAttribute("placeholder"), "4");
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page, "tool_axe.glb"), /done in/);
  assert.equal((await metricsTable(page)).find((r) => r.chosen)?.method, "lscm+straighten");
  // empty fields: the engine's defaults
  assert.deepEqual((await last()).options.straighten, { threshold: 0, max_distortion: 1.5, attempts: 4 });
  const straightened = { cells: await chosenCells(), pixels: await layoutPixels(page) };

  // a threshold few edges reach: fewer runs are straightened, another layout
  await enter("#straighten-threshold", "0.99");
  assert.match(await waitDone(page), /done in/);
  assert.equal((await last()).op, "unwrap");
  assert.equal((await last()).options.straighten.threshold, 0.99);
  assert.notEqual(await chosenCells(), straightened.cells, "a threshold of 0.99 changed nothing");
  assert.notEqual(await layoutPixels(page), straightened.pixels);
  // emptied again: the model's own threshold, the first layout
  await enter("#straighten-threshold", "");
  assert.match(await waitDone(page), /done in/);
  assert.equal(await chosenCells(), straightened.cells);

  // values the engine refuses: the message names the option, and the next valid value unwraps again
  for (const [selector, bad, name, label, good] of [
    ["#straighten-max-distortion", "0.5", "max_distortion", "max distortion", "1.5"],
    ["#straighten-attempts", "0", "attempts", "attempts", "2"],
  ]) {
    await enter(selector, bad);
    assert.match(await waitDone(page), /tool_axe\.glb: failed/);
    assert.equal(await page.locator("#error").isVisible(), true);
    assert.match(await page.locator("#error").textContent(),
      new RegExp(`^tool_axe\\.glb: invalid option ${name}: must be at least 1 \\(the learned straightening's "${label}"\\)$`));
    assert.equal(await page.locator(selector).isDisabled(), false, "the options stay usable after a refused value");
    await page.screenshot({ path: path.join(outDir, `axe-straighten-${name}.png`), fullPage: true });
    await enter(selector, good);
    assert.match(await waitDone(page), /tool_axe\.glb: done in/);
    assert.equal(await page.locator("#error").isHidden(), true, await page.locator("#error").textContent());
    assert.equal((await last()).options.straighten[name], Number(good));
  }
  await page.selectOption("#method", "lscm+align");
  assert.equal(await straightenOff(), true);
  assert.match(await waitDone(page), /done in/);

  // pack by shape (on by default): off packs the same islands again by their boxes, which leaves more gaps
  // on the bixie; on again restores the layout
  assert.equal(await page.locator("#shapes").isChecked(), true);
  await page.setInputFiles("#file", fixture("han_bixie.glb"));
  assert.match(await waitDone(page, "han_bixie.glb"), /done in/);
  assert.equal((await last()).options.pack.shapes, true);
  const packOf = async () => Number(/pack (\d+\.\d+)/.exec(await page.locator("#status").textContent())[1]);
  const shaped = { pack: await packOf(), pixels: await layoutPixels(page), cells: await chosenCells() };
  await page.click("#shapes");
  assert.match(await waitDone(page), /done in/);
  assert.equal((await last()).op, "repack");
  assert.equal((await last()).options.pack.shapes, false);
  const boxes = { pack: await packOf(), pixels: await layoutPixels(page) };
  assert.notEqual(boxes.pixels, shaped.pixels, "packing by boxes changed nothing");
  assert.ok(boxes.pack < shaped.pack, `by boxes ${boxes.pack}, by shape ${shaped.pack}`);
  await page.screenshot({ path: path.join(outDir, "bixie-boxes.png"), fullPage: true });
  await page.click("#shapes");
  assert.match(await waitDone(page), /done in/);
  assert.equal((await last()).options.pack.shapes, true);
  assert.equal(await packOf(), shaped.pack);
  assert.equal(await layoutPixels(page), shaped.pixels);
  assert.equal(await chosenCells(), shaped.cells);
  assert.deepEqual(problems, []);
});

/** glTF-Transform's NodeIO with every extension and the Draco and meshopt codecs. */
async function codecIO() {
  await MeshoptDecoder.ready;
  await MeshoptEncoder.ready;
  return new NodeIO().setLogger(new Logger(Logger.Verbosity.WARN)).registerExtensions(ALL_EXTENSIONS).registerDependencies({
    "meshopt.decoder": MeshoptDecoder,
    "meshopt.encoder": MeshoptEncoder,
    "draco3d.decoder": await draco3d.createDecoderModule(),
    "draco3d.encoder": await draco3d.createEncoderModule(),
  });
}

/** `glb` with the bytes of every Draco buffer view overwritten: a file whose Draco data cannot be decoded. */
function breakDraco(glb) {
  const out = Buffer.from(glb);
  const jsonLength = out.readUInt32LE(12);
  const json = JSON.parse(out.subarray(20, 20 + jsonLength).toString());
  const bin = 20 + jsonLength + 8;
  const views = json.meshes.flatMap((m) => m.primitives).map((p) => p.extensions.KHR_draco_mesh_compression.bufferView);
  for (const v of views) {
    const view = json.bufferViews[v];
    out.fill(0xa5, bin + (view.byteOffset ?? 0), bin + (view.byteOffset ?? 0) + view.byteLength);
  }
  return out;
}

test("Draco- and meshopt-compressed GLBs are decoded on the page, unwrapped and downloaded compressed again", async (t) => {
  assert.ok(existsSync(path.join(root, "www", "vendor", "codecs.js")), "www/vendor is not built: run ./build.sh wasm (or ./build.sh codecs)");
  const io = await codecIO();
  const source = new Uint8Array(readFileSync(fixture("tool_axe.glb")));
  const { page, problems } = await openPage(t);
  const fetched = [];
  page.on("request", (r) => fetched.push(new URL(r.url()).pathname));
  // a plain file goes to the engine as it is: the decoders are not even fetched
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page, "tool_axe.glb"), /done in/);
  assert.deepEqual(fetched.filter((p) => p.startsWith("/vendor/")), [], "the decoders were loaded for a plain file");

  // compressed copies, as web pipelines ship them (meshopt() also quantizes with KHR_mesh_quantization)
  const cases = [
    ["axe.meshopt.glb", meshopt({ encoder: MeshoptEncoder }), "EXT_meshopt_compression"],
    ["axe.draco.glb", draco(), "KHR_draco_mesh_compression"],
  ];
  const esc = (s) => s.replace(/[.+]/g, "\\$&");
  for (const [name, compress, extension] of cases) {
    const shipped = await io.readBinary(source);
    await shipped.transform(compress);
    const bytes = await io.writeBinary(shipped);
    await page.setInputFiles("#file", [{ name, mimeType: "model/gltf-binary", buffer: Buffer.from(bytes) }]);
    const status = await waitDone(page, name);
    assert.match(status, new RegExp(`^${esc(name)}: done in`), `${status} ${await page.locator("#error").textContent()}`);
    assert.equal(await page.locator("#error").isHidden(), true, await page.locator("#error").textContent());
    assert.match(await page.locator("#warnings").textContent(), new RegExp(`${esc(name)} is \\w+-compressed \\(${extension}\\): decoded on this page`));
    assert.match(await page.locator("#charts").textContent(), /charts?, 104 triangles/);
    const layout = await coverage(page, "#layout");
    assert.ok(layout.fraction > 0.05 && layout.colours > 10, `${name}: new layout looks blank: ${JSON.stringify(layout)}`);
    await page.screenshot({ path: path.join(outDir, `${name}.png`), fullPage: true });

    // the download: compressed with the same extension, new UVs on every primitive, valid
    const [download] = await Promise.all([page.waitForEvent("download"), page.click("#download-glb")]);
    const saved = path.join(outDir, download.suggestedFilename());
    await download.saveAs(saved);
    const glb = new Uint8Array(readFileSync(saved));
    const document = await io.readBinary(glb);
    const used = document.getRoot().listExtensionsUsed().map((e) => e.extensionName);
    assert.ok(used.includes(extension), `${saved}: extensions ${used}`);
    const prims = document.getRoot().listMeshes().flatMap((m) => m.listPrimitives());
    assert.ok(prims.length > 0 && prims.every((p) => p.getAttribute("TEXCOORD_0")), `${saved}: a primitive without TEXCOORD_0`);
    const report = await validator.validateBytes(glb, { maxIssues: 0 });
    const serious = report.issues.messages.filter((m) => m.severity <= 1);
    assert.equal(report.issues.numErrors + report.issues.numWarnings, 0, `${saved}: ${JSON.stringify(serious, null, 1)}`);
  }
  assert.ok(fetched.includes("/vendor/codecs.js"));

  // a Draco-compressed .gltf with its .bin (and images) beside it
  const gltfCopy = await io.readBinary(source);
  await gltfCopy.transform(draco());
  const { json, resources } = await io.writeJSON(gltfCopy, { format: Format.GLTF, basename: "axe_draco" });
  await page.setInputFiles("#file", [
    { name: "axe_draco.gltf", mimeType: "model/gltf+json", buffer: Buffer.from(JSON.stringify(json)) },
    ...Object.entries(resources).map(([uri, bytes]) => ({ name: uri, mimeType: "application/octet-stream", buffer: Buffer.from(bytes) })),
  ]);
  assert.match(await waitDone(page, "axe_draco.gltf"), /^axe_draco\.gltf: done in/, await page.locator("#error").textContent());
  assert.match(await page.locator("#charts").textContent(), /charts?, 104 triangles/);
  const [gltfDownload] = await Promise.all([page.waitForEvent("download"), page.click("#download-glb")]);
  assert.equal(gltfDownload.suggestedFilename(), "axe_draco.lscm_rectify_aspect_proportions.glb");
  const gltfSaved = path.join(outDir, gltfDownload.suggestedFilename());
  await gltfDownload.saveAs(gltfSaved);
  const fromGltf = await io.readBinary(new Uint8Array(readFileSync(gltfSaved)));
  assert.ok(fromGltf.getRoot().listExtensionsUsed().some((e) => e.extensionName === "KHR_draco_mesh_compression"));

  // KHR_meshopt_compression: glTF-Transform does not read it yet, and the page says so
  const meshoptCopy = await io.readBinary(source);
  await meshoptCopy.transform(meshopt({ encoder: MeshoptEncoder }));
  const khr = Buffer.from(Buffer.from(await io.writeBinary(meshoptCopy)).toString("latin1")
    .replaceAll("EXT_meshopt_compression", "KHR_meshopt_compression"), "latin1");
  await page.setInputFiles("#file", [{ name: "axe.khr.glb", mimeType: "model/gltf-binary", buffer: khr }]);
  assert.match(await waitDone(page, "axe.khr.glb"), /^axe\.khr\.glb: failed/);
  assert.match(await page.locator("#error").textContent(), /^axe\.khr\.glb is meshopt-compressed \(KHR_meshopt_compression\), and it could not be decoded: this page's decoders read KHR_draco_mesh_compression and EXT_meshopt_compression, not KHR_meshopt_compression\.$/);

  // Draco data that cannot be decoded: the page names the file, and the next file still works
  const dracoCopy = await io.readBinary(source);
  await dracoCopy.transform(draco());
  const broken = breakDraco(await io.writeBinary(dracoCopy));
  await page.setInputFiles("#file", [{ name: "broken.draco.glb", mimeType: "model/gltf-binary", buffer: broken }]);
  assert.match(await waitDone(page, "broken.draco.glb"), /^broken\.draco\.glb: failed/);
  assert.match(await page.locator("#error").textContent(),
    /^broken\.draco\.glb is Draco-compressed \(KHR_draco_mesh_compression\), and it could not be decoded: ./);
  assert.match(await page.locator("#layout-empty").textContent(), /could not be decoded/);
  await page.screenshot({ path: path.join(outDir, "error-draco.png"), fullPage: true });
  await page.setInputFiles("#file", fixture("tool_axe.glb"));
  assert.match(await waitDone(page, "tool_axe.glb"), /tool_axe\.glb: done in/);
  assert.equal(await page.locator("#error").isHidden(), true);
  assert.deepEqual(problems, []);
});
