// New seams through the wasm API: `{reseam: true, seams: {mode}}` with the learned seam model (built into the
// wasm) and with the heuristic rules. `./build.sh wasm`, then `node --test tests/node/`.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import path from "node:path";
import { test } from "node:test";

import { fixtureFiles, loadDreamuv, root } from "./load.mjs";

const dreamuv = await loadDreamuv();
const fixtures = fixtureFiles();
const noFixtures = fixtures.length === 0 && "no tests/fixtures/*.glb";
const read = (file) => new Uint8Array(readFileSync(file));

const options = (mode) => ({ method: "lscm+rectify", reseam: true, seams: { mode } });

function assertValid(out, label) {
  assert.equal(out.metrics.flipped, 0, `${label}: flipped ${out.metrics.flipped}`);
  assert.equal(out.metrics.overlap, 0, `${label}: overlap ${out.metrics.overlap}`);
  assert.equal(out.uv.length, out.faces * 6, label);
  for (const x of out.uv) assert.ok(Number.isFinite(x) && x >= -1e-4 && x <= 1 + 1e-4, `${label}: UV ${x}`);
  assert.equal(out.charts.reduce((s, c) => s + c.faces, 0), out.faces, label);
  assert.ok(out.charts.every((c) => c.fallback === undefined || c.fallback === null), `${label}: a chart fell back`);
}

test("the seam options take a mode, learned by default", () => {
  const seams = dreamuv.defaultOptions().seams;
  assert.equal(seams.mode, "learned");
  assert.throws(() => new dreamuv.Unwrapper().unwrap(read(fixtures[0]), options("guessed")), /unknown variant|guessed/);
});

test("learned and heuristic seams unwrap every fixture validly; the learned ones twice alike", { skip: noFixtures }, async (t) => {
  const u = new dreamuv.Unwrapper();
  let differ = 0;
  for (const file of fixtures) {
    await t.test(path.relative(root, file), () => {
      const bytes = read(file);
      const learned = u.unwrap(bytes, options("learned"));
      const heuristic = u.unwrap(bytes, options("heuristic"));
      assertValid(learned, `${file} learned`);
      assertValid(heuristic, `${file} heuristic`);
      if (JSON.stringify(learned.charts) !== JSON.stringify(heuristic.charts)) differ += 1;
      // the learned seams are the model's, not the heuristic fallback for weights that did not load
      assert.ok(!learned.warnings.some((w) => /heuristic seams/.test(w)), learned.warnings.join("\n"));
      // a fresh instance too: nothing is carried over between calls
      for (const again of [u.unwrap(bytes, options("learned")), new dreamuv.Unwrapper().unwrap(bytes, options("learned"))]) {
        assert.deepEqual(again.uv, learned.uv, `${file}: the learned unwrap changed between calls`);
        assert.deepEqual(again.charts, learned.charts);
        assert.deepEqual(again.metrics, learned.metrics);
      }
    });
  }
  // the mode is honoured: the two kinds of seams are not the same on every mesh
  assert.ok(fixtures.length < 2 || differ > 0, "learned and heuristic seams gave the same charts on every fixture");
});
