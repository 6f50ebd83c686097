// The npm package's glTF-Transform entry point (www/package/gltf-transform.js) on the lean engine of www/pkg:
// xatlas's semantics where a switching user relies on them (the lower texcoord sets, unwrapPrimitives' weights,
// the scene grouping's node scales, quantized positions, the `watlas` option), and valid GLBs out.
import assert from "node:assert/strict";
import { cpSync, existsSync, mkdtempSync, readdirSync, rmSync } from "node:fs";
import path from "node:path";
import { after, test } from "node:test";
import { pathToFileURL } from "node:url";

import { Accessor, Document, NodeIO } from "@gltf-transform/core";
import { KHRMeshQuantization } from "@gltf-transform/extensions";

import { gltfValidator, pkgDir, root } from "./load.mjs";

// The package's modules beside the lean engine, as `./build.sh package` lays them out, in a folder under this
// directory's node_modules, so that the entry point's import of @gltf-transform/core resolves to ours.
const stage = mkdtempSync(path.join(root, "tests", "node", "node_modules", ".dreamuv-package-"));
after(() => rmSync(stage, { recursive: true, force: true }));
const packageDir = path.join(root, "www", "package");
for (const f of readdirSync(packageDir).filter((f) => f.endsWith(".js"))) cpSync(path.join(packageDir, f), path.join(stage, f));
for (const f of ["dreamuv_lean.js", "dreamuv_lean_bg.wasm"]) {
  if (!existsSync(path.join(pkgDir, f))) throw new Error(`www/pkg/${f} is missing: run ./build.sh wasm`);
  cpSync(path.join(pkgDir, f), path.join(stage, f));
}
const { unwrap, unwrapPrimitives } = await import(pathToFileURL(path.join(stage, "gltf-transform.js")).href);

// the Khronos validator (null where tests/js has not been installed)
const validator = gltfValidator();

/** A bent strip of `n` x 2 quads (positions only, indexed): a disk the engine flattens without cuts. */
function stripPositions(n = 6) {
  const pos = [];
  for (let i = 0; i <= n; i++) {
    for (let j = 0; j <= 2; j++) pos.push(i, j, 0.3 * Math.sin(i));
  }
  const idx = [];
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < 2; j++) {
      const a = i * 3 + j;
      idx.push(a, a + 3, a + 4, a, a + 4, a + 1);
    }
  }
  return { positions: new Float32Array(pos), indices: new Uint16Array(idx) };
}

/** A document whose meshes are `count` strips, each drawn by a node of scale `scales[k]` (default 1);
 * `quantize`: positions as normalized Int16 (the strip scaled into [-1, 1]). */
function stripDocument({ count = 1, scales = [], quantize = false } = {}) {
  const doc = new Document();
  if (quantize) doc.createExtension(KHRMeshQuantization).setRequired(true);
  const buffer = doc.createBuffer();
  const scene = doc.createScene();
  const { positions, indices } = stripPositions();
  const prims = [];
  for (let k = 0; k < count; k++) {
    const position = doc.createAccessor().setType("VEC3").setBuffer(buffer);
    if (quantize) {
      position.setArray(Int16Array.from(positions, (v) => Math.round((v / 8) * 32767))).setNormalized(true);
    } else {
      position.setArray(positions.slice());
    }
    const prim = doc
      .createPrimitive()
      .setAttribute("POSITION", position)
      .setIndices(doc.createAccessor().setType("SCALAR").setArray(indices.slice()).setBuffer(buffer));
    const mesh = doc.createMesh().addPrimitive(prim);
    const s = scales[k] ?? 1;
    scene.addChild(doc.createNode().setMesh(mesh).setScale([s, s, s]));
    prims.push(prim);
  }
  return { doc, prims };
}

/** The UV area of a primitive's triangles (the set at `semantic`). */
function uvArea(prim, semantic = "TEXCOORD_0") {
  const uv = prim.getAttribute(semantic);
  const idx = prim.getIndices().getArray();
  const a = [];
  const b = [];
  const c = [];
  let area = 0;
  for (let t = 0; t < idx.length; t += 3) {
    uv.getElement(idx[t], a);
    uv.getElement(idx[t + 1], b);
    uv.getElement(idx[t + 2], c);
    area += Math.abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])) / 2;
  }
  return area;
}

async function assertValid(doc) {
  if (!validator) return;
  const bytes = await new NodeIO().registerExtensions([KHRMeshQuantization]).writeBinary(doc);
  const report = await validator.validateBytes(bytes, { maxIssues: 0 });
  assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages, null, 1));
}

test("a set above 0 on a primitive without the lower sets also fills them, and the file is valid", async () => {
  const { doc, prims } = stripDocument();
  await doc.transform(unwrap({ texcoord: 2 }));
  const uv2 = prims[0].getAttribute("TEXCOORD_2");
  assert.ok(uv2, "no TEXCOORD_2");
  assert.equal(prims[0].getAttribute("TEXCOORD_0"), uv2);
  assert.equal(prims[0].getAttribute("TEXCOORD_1"), uv2);
  assert.ok(uvArea(prims[0], "TEXCOORD_2") > 0.1, "the new set has no area");
  await assertValid(doc);
  // a primitive that has set 0 keeps it (carried through the new split): only missing sets are filled
  const other = stripDocument();
  await other.doc.transform(unwrap({ texcoord: 0 }));
  await unwrapPrimitives(other.prims, { texcoord: 1 });
  const [uv0, uv1] = ["TEXCOORD_0", "TEXCOORD_1"].map((s) => other.prims[0].getAttribute(s));
  assert.ok(uv0 && uv1 && uv0 !== uv1);
  assert.equal(uv0.getCount(), other.prims[0].getAttribute("POSITION").getCount());
  await assertValid(other.doc);
});

test("quantized positions are decoded: the same UVs as the float positions they stand for", async () => {
  const q = stripDocument({ quantize: true });
  const position = q.prims[0].getAttribute("POSITION");
  assert.equal(position.getComponentType(), Accessor.ComponentType.SHORT);
  // the float copy holds exactly what glTF-Transform decodes the integers to
  const f = stripDocument();
  const el = [];
  const decoded = new Float32Array(position.getCount() * 3);
  for (let i = 0; i < position.getCount(); i++) decoded.set(position.getElement(i, el), i * 3);
  f.prims[0].getAttribute("POSITION").setArray(decoded);
  await q.doc.transform(unwrap({ method: "lscm+rectify" }));
  await f.doc.transform(unwrap({ method: "lscm+rectify" }));
  assert.deepEqual(
    Array.from(q.prims[0].getAttribute("TEXCOORD_0").getArray()),
    Array.from(f.prims[0].getAttribute("TEXCOORD_0").getArray()),
  );
  await assertValid(q.doc);
  // in one atlas with a float copy, the quantized strip gets the same share (its integers are not positions)
  const both = stripDocument({ count: 2, quantize: true });
  both.prims[1].setAttribute("POSITION", both.doc.createAccessor().setType("VEC3").setArray(decoded.slice()));
  await both.doc.transform(unwrap({ method: "lscm+rectify", groupBy: "scene" }));
  const share = uvArea(both.prims[0]) / uvArea(both.prims[1]);
  assert.ok(Math.abs(share - 1) < 1e-3, `quantized against float: UV areas ${share.toFixed(4)}x apart`);
});

test("unwrapPrimitives' weights and the scene grouping's node scales set each primitive's share of texels", async () => {
  const opts = { method: "lscm+rectify", watlas: {} }; // a watlas left in from xatlas's call is no error
  const w = stripDocument({ count: 2 });
  await unwrapPrimitives(w.prims, { ...opts, weights: [1, 2] });
  const ratio = uvArea(w.prims[1]) / uvArea(w.prims[0]);
  assert.ok(Math.abs(ratio - 4) < 1e-3, `weights [1, 2]: UV areas ${ratio.toFixed(4)}x apart, not 4x`);
  await assertValid(w.doc);
  const s = stripDocument({ count: 2, scales: [1, 3] });
  await s.doc.transform(unwrap({ ...opts, groupBy: "scene" }));
  const scaled = uvArea(s.prims[1]) / uvArea(s.prims[0]);
  assert.ok(Math.abs(scaled - 9) < 1e-2, `node scales 1 and 3: UV areas ${scaled.toFixed(4)}x apart, not 9x`);
  // by mesh, each gets an atlas of its own: the node scale changes nothing
  const m = stripDocument({ count: 2, scales: [1, 3] });
  await m.doc.transform(unwrap({ ...opts, groupBy: "mesh" }));
  assert.ok(Math.abs(uvArea(m.prims[1]) / uvArea(m.prims[0]) - 1) < 1e-6);
  await assert.rejects(unwrapPrimitives(w.prims, { overwrite: true, weights: [1, 0] }), /weights\[1\] must be a positive number/);
  await assert.rejects(w.doc.transform(unwrap({ overwrite: true, texcoord: -1 })), /texcoord must be a whole number/);
});
