// The Unwrapper API as JS sees it: `./build.sh wasm`, then `node --test tests/node/`.
import assert from "node:assert/strict";
import fs, { readFileSync } from "node:fs";
import path from "node:path";
import { test } from "node:test";

import { Document, NodeIO } from "@gltf-transform/core";

import { cubeGlb, cubeGltf } from "./gltf.mjs";
import { SHAPES } from "./shapes.mjs";
import { fixtureFiles, gltfValidator, leanWasmPath, loadDreamuv, loadLean, root, shippedWeights, wasmPath } from "./load.mjs";

const dreamuv = await loadDreamuv();
const fixtures = fixtureFiles();
const noFixtures = fixtures.length === 0 && "no tests/fixtures/*.glb";
const read = (file) => new Uint8Array(readFileSync(file));

// the Khronos validator (null where tests/js has not been installed)
const validator = gltfValidator();

const STAGES = ["parse", "charts", "flatten", "pack", "export", "metrics"];

function assertFiniteMetrics(m, label) {
  for (const key of ["pack", "e_conf", "e_iso", "overlap", "flipped"]) {
    assert.ok(Number.isFinite(m[key]), `${label}: ${key} = ${m[key]} is not finite`);
  }
  assert.ok(Number.isInteger(m.islands) && m.islands >= 1, `${label}: islands = ${m.islands}`);
}

test("defaultOptions() is UnwrapOptions::default() and round-trips through unwrap()", () => {
  const d = dreamuv.defaultOptions();
  assert.deepEqual(d, {
    method: "lscm+align",
    uv_set: 0,
    pack: { padding: 4, resolution: 1024, rotate: true, stack: false, shapes: true },
    reseam: false,
    seams: {
      mode: "learned",
      max_angle: 50,
      sharp_angle: 70,
      materials: true,
      max_charts: 0,
      merge_distortion: 1.15,
      max_chart_area: 0,
      threshold: 0,
      max_distortion: 2,
    },
    straighten: { threshold: 0, max_distortion: 1.5, attempts: 4 },
    validate: true,
    sample: { steps: 2, seed: 0, temperature: null },
    samples: 1,
    model_min_triangles: 4,
    max_charts: 100000,
    // the browser's input caps (LoadOptions::BROWSER) and where the new UVs go
    load: { max_triangles: 500000, max_vertices: 1500000, max_bytes: 256 * 2 ** 20 },
    uv_target: "replace",
  });
  assert.deepEqual(dreamuv.methods(), ["gt", "lscm", "lscm+align", "harmonic", "abf", "lscm+rectify", "lscm+rectify+aspect", "lscm+rectify+aspect+proportions", "lscm+straighten"]);
  const r = dreamuv.defaultRenderOptions();
  assert.equal(r.size, 1024);
  assert.equal(r.seams, true);
  if (fixtures.length > 0) {
    const u = new dreamuv.Unwrapper();
    const bytes = read(fixtures[0]);
    // the library's defaults, and the unwrapper's (its default method), as the engine reads them back
    assert.deepEqual(u.unwrap(bytes, d).uv, u.unwrap(bytes, { method: "lscm+align" }).uv);
    const a = u.unwrap(bytes, u.defaultOptions());
    const b = u.unwrap(bytes, {});
    const c = u.unwrap(bytes);
    assert.deepEqual(a.uv, b.uv);
    assert.deepEqual(a.uv, c.uv);
  }
});

test("the straightening options reach the executor: bad ones are refused by name", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const bytes = read(fixtures[0]);
  assert.throws(() => u.unwrap(bytes, { method: "lscm+straighten", straighten: { max_distortion: 0.5 } }), /max_distortion/);
  assert.throws(() => u.unwrap(bytes, { method: "lscm+straighten", straighten: { threshold: 2 } }), /threshold/);
  // the other methods do not straighten, so they do not check
  assert.ok(u.unwrap(bytes, { method: "lscm+align", straighten: { threshold: 2 } }).uv.length > 0);
  assert.ok(u.unwrap(bytes, { method: "lscm+straighten", straighten: { threshold: 0.9, attempts: 1 } }).uv.length > 0);
});

test("new Unwrapper() accepts no weights or empty weights, and rejects bytes that are not weights", () => {
  assert.equal(new dreamuv.Unwrapper().hasWeights, false);
  assert.equal(new dreamuv.Unwrapper(undefined).hasWeights, false);
  assert.equal(new dreamuv.Unwrapper(new Uint8Array(0)).hasWeights, false);
  assert.throws(() => new dreamuv.Unwrapper(new Uint8Array([1, 2, 3])), /weights/);
  assert.throws(() => new dreamuv.Unwrapper().unwrap(cubeGlb(), { method: "model" }), /weights/);
});

const weightsPath = path.join(root, "crate/weights/default.safetensors");
test("the shipped model unwraps every fixture with both learned methods", () => {
  assert.ok(fs.existsSync(weightsPath), `${weightsPath} is missing`);
  const u = new dreamuv.Unwrapper(new Uint8Array(fs.readFileSync(weightsPath)));
  assert.equal(u.hasWeights, true);
  assert.deepEqual(u.methods(), [...dreamuv.methods(), "model", "model+rectify"]);
  // the default is classical, with weights or without (chosen on val: README, "Straightening that keeps the
  // proportions"), and a left-out method is that default, in unwrap() and in unwrapArrays()
  assert.equal(u.defaultOptions().method, "lscm+rectify+aspect+proportions");
  assert.equal(new dreamuv.Unwrapper().defaultOptions().method, "lscm+rectify+aspect+proportions");
  assert.equal(dreamuv.defaultOptions().method, "lscm+align", "the library's UnwrapOptions::default()");
  const first = read(fixtures[0]);
  for (const o of [undefined, {}, { method: undefined }, { method: undefined, pack: { padding: 2 } }]) {
    assert.equal(u.unwrap(first, o).method, "lscm+rectify+aspect+proportions", JSON.stringify(o));
    assert.equal(new dreamuv.Unwrapper().unwrap(first, o).method, "lscm+rectify+aspect+proportions", JSON.stringify(o));
  }
  assert.equal(u.unwrap(first, { method: "model+rectify+aspect" }).method, "model+rectify+aspect");
  const quad = { positions: new Float32Array([0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0]), indices: new Uint32Array([0, 1, 2, 0, 2, 3]) };
  assert.equal(u.unwrapArrays(quad, {}).method, "lscm+rectify+aspect+proportions");
  assert.equal(u.unwrapArrays(quad, { method: "lscm+rectify" }).method, "lscm+rectify");
  // a key set to undefined is a key left out, nested ones too
  assert.deepEqual(u.unwrap(first, { method: "lscm+align", pack: { padding: undefined } }).uv, u.unwrap(first, { method: "lscm+align" }).uv);
  for (const method of ["model", "model+rectify"]) {
    for (const file of fixtures) {
      const stages = [];
      const out = u.unwrap(read(file), { method, sample: { steps: 4, seed: 3 } }, (p) => stages.push(p.stage));
      // charts under the model's smallest (4 triangles by default) get the classical method of the family
      const classical = method.replace("model", "lscm+align").replace("align+rectify", "rectify");
      for (const c of out.charts.filter((c) => !c.fallback && c.method !== "point")) {
        assert.equal(c.method, c.faces >= 4 ? method : classical, `${method} ${path.basename(file)} chart ${c.id}`);
      }
      const every = u.unwrap(read(file), { method, sample: { steps: 4, seed: 3 }, model_min_triangles: 1 });
      assert.ok(every.charts.some((c) => c.method === method), `${method} ${path.basename(file)}, every chart`);
      assert.ok(out.uv.every((x) => x >= 0 && x <= 1));
      assert.ok(stages.includes("flatten"));
      const again = u.unwrap(read(file), { method, sample: { steps: 4, seed: 3 } });
      assert.deepEqual(out.uv, again.uv, "same seed, same layout");
    }
  }
  // temperature: 0 ignores the seed, 1 explores
  const f = read(fixtures[fixtures.length - 1]);
  const at = (seed, temperature) => u.unwrap(f, { method: "model", sample: { steps: 4, seed, temperature } }).uv;
  assert.deepEqual(at(1, 0), at(2, 0));
  assert.notDeepEqual(at(1, 1), at(2, 1));
  const rows = u.compare(read(fixtures[0]));
  for (const m of ["model", "model+rectify"]) {
    assert.ok(rows.some((r) => r.method === m && r.metrics), JSON.stringify(rows.map((r) => r.method)));
  }
});

test("unwrap() on every fixture: valid GLB, per-corner UVs in [0,1], charts cover the faces", { skip: noFixtures }, async (t) => {
  const u = new dreamuv.Unwrapper();
  for (const file of fixtures) {
    await t.test(path.relative(root, file), async () => {
      const events = [];
      const out = u.unwrap(read(file), { method: "lscm+align" }, (p) => events.push({ ...p }));
      assert.ok(out.glb instanceof Uint8Array);
      assert.equal(new TextDecoder().decode(out.glb.subarray(0, 4)), "glTF");
      assert.ok(out.uv instanceof Float32Array);
      assert.equal(out.uv.length, out.faces * 6);
      for (const x of out.uv) assert.ok(x >= -1e-4 && x <= 1 + 1e-4, `UV ${x} outside [0,1]`);
      assert.equal(out.charts.reduce((s, c) => s + c.faces, 0), out.faces);
      for (const c of out.charts) {
        assert.ok(Number.isInteger(c.id) && typeof c.method === "string");
        assert.ok(c.fallback === undefined || c.fallback === null || typeof c.fallback === "string");
      }
      assert.equal(out.method, "lscm+align");
      assertFiniteMetrics(out.metrics, file);
      // LSCM may overlap itself inside a chart (it is not injective), but packed islands never cover the square twice
      assert.ok(out.metrics.overlap >= 0 && out.metrics.overlap < 0.5, `overlap ${out.metrics.overlap}`);
      assert.ok(Array.isArray(out.warnings));
      // every stage reported, in order, each ending with done == total
      const order = [...new Set(events.map((e) => e.stage))];
      assert.deepEqual(order, STAGES);
      for (const s of STAGES) {
        const last = events.filter((e) => e.stage === s).at(-1);
        assert.equal(last.done, last.total, `${s}: ${JSON.stringify(last)}`);
      }
      if (validator) {
        const report = await validator.validateBytes(out.glb, { maxIssues: 0 });
        const errors = report.issues.messages.filter((m) => m.severity <= 1);
        assert.equal(report.issues.numErrors + report.issues.numWarnings, 0, JSON.stringify(errors, null, 1));
      }
      // the exported GLB carries the same UVs: its own metrics equal the result's
      const again = u.evaluate(out.glb);
      assert.ok(Math.abs(again.pack - out.metrics.pack) < 1e-4, `${again.pack} vs ${out.metrics.pack}`);
    });
  }
});

test("every method unwraps, and compare() gives one row per method", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const bytes = read(fixtures.find((f) => f.includes("tool_axe")) ?? fixtures[0]);
  for (const method of ["lscm", "lscm+align", "harmonic", "lscm+rectify"]) {
    const out = u.unwrap(bytes, { method });
    assert.equal(out.method, method);
    assertFiniteMetrics(out.metrics, method);
  }
  const rows = u.compare(bytes, {});
  assert.deepEqual(rows.map((r) => r.method), dreamuv.methods());
  for (const r of rows) {
    assert.equal(r.error ?? null, null, `${r.method}: ${r.error}`);
    assertFiniteMetrics(r.metrics, r.method);
    assert.ok(r.ms >= 0 && r.charts >= 1);
  }
  // gt is the file's own layout: the same numbers as evaluate()
  assert.deepEqual(rows[0].metrics, u.evaluate(bytes));
  // a file without UVs: gt has an error, the methods still run
  const noUv = u.compare(cubeGlb());
  assert.match(noUv[0].error, /TEXCOORD_0/);
  for (const r of noUv.slice(1)) assertFiniteMetrics(r.metrics, r.method);
});

test("repack() packs the last unwrap again without flattening it again", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  assert.throws(() => u.repack({}), /call unwrap\(\) first/);
  const bytes = read(fixtures.find((f) => f.includes("tool_axe")) ?? fixtures[0]);
  const base = { method: "lscm+rectify" };
  u.unwrap(bytes, base);
  const stages = [];
  for (const padding of [0, 12]) {
    const opts = { ...base, pack: { ...dreamuv.defaultOptions().pack, padding } };
    const again = u.repack(opts, (p) => stages.push(p.stage));
    const direct = new dreamuv.Unwrapper().unwrap(bytes, opts);
    assert.deepEqual(again.uv, direct.uv, `padding ${padding}`);
    assert.deepEqual(again.metrics, direct.metrics);
    assert.deepEqual(again.glb, direct.glb);
    assert.equal(again.method, "lscm+rectify");
  }
  assert.ok(!stages.includes("flatten") && !stages.includes("charts"), stages.join(","));
  assert.ok(stages.includes("pack") && stages.includes("export"));
  // the last result is the repacked one
  assert.ok(u.renderLayout(null, { size: 64 }).length > 0);
});

test("layout_only leaves the GLB and the metrics to exportLast(), which gives what a whole unwrap gives", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  assert.throws(() => u.exportLast(), /call unwrap\(\) first/);
  const bytes = read(fixtures.find((f) => f.includes("tool_axe")) ?? fixtures[0]);
  for (const uv_target of ["replace", "overwrite"]) {
    const opts = { method: "lscm+rectify", uv_target };
    const whole = new dreamuv.Unwrapper().unwrap(bytes, opts);
    const stages = [];
    const first = u.unwrap(bytes, { ...opts, layout_only: true }, (p) => stages.push(p.stage));
    assert.equal(first.glb, undefined);
    assert.equal(first.metrics, undefined);
    assert.deepEqual(first.uv, whole.uv, uv_target);
    assert.deepEqual(first.charts, whole.charts);
    assert.ok(stages.includes("pack") && !stages.includes("export") && !stages.includes("metrics"), stages.join(","));
    const later = u.exportLast();
    assert.deepEqual(later.glb, whole.glb, `${uv_target}: the GLB`);
    assert.deepEqual(later.metrics, whole.metrics);
    // a repack with layout_only leaves them to exportLast too, for the repacked layout
    const pack = { ...dreamuv.defaultOptions().pack, padding: 12 };
    const again = u.repack({ ...opts, pack, layout_only: true });
    assert.equal(again.glb, undefined);
    assert.deepEqual(u.exportLast().glb, new dreamuv.Unwrapper().unwrap(bytes, { ...opts, pack }).glb);
  }
});

test("evaluate() equals metrics() and names the missing UV set", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  for (const file of fixtures) {
    assert.deepEqual(u.evaluate(read(file)), dreamuv.metrics(read(file)));
  }
  assert.throws(() => u.evaluate(cubeGlb()), /mesh 0 primitive 0 has no TEXCOORD_0/);
  assert.throws(() => u.evaluate(read(fixtures[0]), { uv_set: 5 }), /TEXCOORD_5/);
});

test("renderLayout(): PNG of the file's own UVs and of the last unwrap; RGBA is not blank", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const bytes = read(fixtures[0]);
  assert.throws(() => u.renderLayout(null, {}), /call unwrap\(\) first/);
  const own = u.renderLayout(bytes, { size: 128 });
  assert.ok(own instanceof Uint8Array);
  assert.deepEqual([...own.subarray(1, 4)], [0x50, 0x4e, 0x47]); // "PNG"
  const ihdr = new DataView(own.buffer, own.byteOffset + 16, 8);
  assert.equal(ihdr.getUint32(0), 128);
  assert.equal(ihdr.getUint32(4), 128);
  u.unwrap(bytes);
  for (const heat of [null, "conformal", "isometric"]) {
    const png = u.renderLayout(null, { size: 64, heat });
    assert.deepEqual([...png.subarray(1, 4)], [0x50, 0x4e, 0x47]);
  }
  const img = u.renderLayoutRgba(undefined, { size: 96 });
  assert.equal(img.width, 96);
  assert.equal(img.data.length, 96 * 96 * 4);
  const colours = new Set();
  for (let i = 0; i < img.data.length; i += 4) colours.add(img.data[i] * 65536 + img.data[i + 1] * 256 + img.data[i + 2]);
  assert.ok(colours.size > 8, `only ${colours.size} colours: the layout looks blank`);
  assert.throws(() => u.renderLayout(null, { size: 4 }), /invalid option size/);
  assert.throws(() => u.renderLayout(null, { heat: "rainbow" }), /invalid render options/);

  // the last result's drawing is kept per options: the same options draw the same, others and a new
  // result draw anew, as a fresh unwrapper would
  const eq = (a, b) => a.length === b.length && a.every((v, i) => v === b[i]);
  const drawn = u.renderLayout(null, { size: 96 });
  assert.ok(eq(u.renderLayoutRgba(null, { size: 96 }).data, img.data));
  assert.ok(eq(u.renderLayout(null, { size: 96 }), drawn));
  assert.ok(!eq(u.renderLayout(null, { size: 96, highlight: 0 }), drawn));
  assert.ok(eq(u.renderLayout(null, { size: 96 }), drawn));
  const other = read(fixtures[1]);
  u.unwrap(other);
  const fresh = new dreamuv.Unwrapper();
  fresh.unwrap(other);
  const again = u.renderLayout(null, { size: 96 });
  assert.ok(!eq(again, drawn), "a new result drew the last one's layout");
  assert.ok(eq(again, fresh.renderLayout(null, { size: 96 })));
  const before = u.renderLayoutRgba(null, { size: 96 }).data;
  u.repack({ pack: { rotate: false, padding: 12 } });
  fresh.repack({ pack: { rotate: false, padding: 12 } });
  const repacked = u.renderLayoutRgba(null, { size: 96 }).data;
  assert.ok(!eq(repacked, before), "a repack drew the layout before it");
  assert.ok(eq(repacked, fresh.renderLayoutRgba(null, { size: 96 }).data));
});

test("meshData() gives positions, indices, per-corner normals and UVs", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const d = u.meshData(read(fixtures[0]));
  assert.ok(d.positions instanceof Float32Array && d.indices instanceof Uint32Array);
  assert.equal(d.indices.length, d.faces * 3);
  assert.equal(d.normals.length, d.faces * 9);
  assert.equal(d.uv.length, d.faces * 6);
  const nverts = d.positions.length / 3;
  for (const i of d.indices) assert.ok(i < nverts);
  assert.equal(u.meshData(cubeGlb()).uv, null);
});

test("a mesh without UVs still unwraps, with a warning", () => {
  const u = new dreamuv.Unwrapper();
  const out = u.unwrap(cubeGlb());
  assert.equal(out.faces, 12);
  assert.equal(out.uv.length, 72);
  assert.ok(out.warnings.some((w) => /TEXCOORD_0/.test(w)), out.warnings.join("\n"));
  assertFiniteMetrics(out.metrics, "cube");
});

test("a .gltf with an external .bin loads from a Map or an object of files", () => {
  const u = new dreamuv.Unwrapper();
  const { json, bin } = cubeGltf("buffers/cube.bin");
  const gltf = new TextEncoder().encode(JSON.stringify(json));
  const asMap = new Map([["scene/cube.gltf", gltf], ["scene/buffers/cube.bin", bin], ["scene/readme.txt", new Uint8Array(3)]]);
  assert.equal(u.unwrap(asMap).faces, 12);
  assert.equal(u.meshData({ "cube.gltf": gltf, "buffers/cube.bin": bin.buffer }).faces, 12);
  assert.throws(() => u.unwrap({ "cube.gltf": gltf }), /missing buffer 0 .*buffers\/cube\.bin/);
  assert.throws(() => u.unwrap({ "cube.bin": bin }), /no \.glb or \.gltf among the files given \(cube\.bin\)/);
  assert.throws(() => u.unwrap({ "a.glb": cubeGlb(), "b.glb": cubeGlb() }), /several models.*options\.main/);
  assert.equal(u.unwrap({ "a.glb": cubeGlb(), "b.glb": cubeGlb() }, { main: "b.glb" }).faces, 12);
  assert.throws(() => u.unwrap(new Map()), /no files given/);
  assert.throws(() => u.unwrap(42), /files must be a Uint8Array/);
});

test("the last file parsed is used again only for the same bytes and load options", () => {
  const u = new dreamuv.Unwrapper();
  const topZ = (mesh) => Math.max(...mesh.positions.filter((_, i) => i % 3 === 2));
  // z of the cube's top four vertices (4..7) in a buffer of positions at `at`
  const lower = (bytes, at) => {
    const dv = new DataView(bytes.buffer, bytes.byteOffset);
    for (const v of [4, 5, 6, 7]) dv.setFloat32(at + (3 * v + 2) * 4, 0.5, true);
  };
  const glb = cubeGlb();
  assert.equal(topZ(u.meshData(glb)), 1);
  assert.equal(u.unwrap(glb).faces, 12);
  // the same array with its content changed in place is parsed again
  const binAt = 20 + new DataView(glb.buffer).getUint32(12, true) + 8;
  lower(glb, binAt);
  assert.equal(topZ(u.meshData(glb)), 0.5);
  // other caps are applied to the same bytes
  assert.throws(() => u.meshData(glb, { load: { max_triangles: 4 } }), /max_triangles/);
  assert.equal(u.meshData(glb, { load: { max_triangles: 12 } }).faces, 12);
  // a map of files: a buffer changed in place, or another main file, is read again
  const { json, bin } = cubeGltf("cube.bin");
  const files = { "cube.gltf": new TextEncoder().encode(JSON.stringify(json)), "cube.bin": bin };
  assert.equal(topZ(u.meshData(files)), 1);
  lower(bin, 0);
  assert.equal(topZ(u.meshData(files)), 0.5);
  assert.equal(topZ(u.meshData({ ...files, "b.glb": cubeGlb() }, { main: "b.glb" })), 1);
  assert.throws(() => u.meshData({ ...files, "b.glb": cubeGlb() }, { main: "c.glb" }), /c\.glb/);
});

test("external textures among the files are embedded in the exported GLB", () => {
  const u = new dreamuv.Unwrapper();
  const { json, bin } = cubeGltf("cube.bin");
  const png = new Uint8Array([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 1, 2, 3, 4]);
  json.images = [{ uri: "tex%20a.png" }];
  const gltf = new TextEncoder().encode(JSON.stringify(json));
  const out = u.unwrap({ "cube.gltf": gltf, "cube.bin": bin, "tex a.png": png });
  const jsonLen = new DataView(out.glb.buffer, out.glb.byteOffset).getUint32(12, true);
  const doc = JSON.parse(new TextDecoder().decode(out.glb.subarray(20, 20 + jsonLen)));
  assert.equal(doc.images[0].uri, undefined);
  assert.equal(doc.images[0].mimeType, "image/png");
  assert.ok(Number.isInteger(doc.images[0].bufferView));
});

test("bad input throws an Error with the library's message, and the instance keeps working", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const good = read(fixtures[0]);
  const cases = [
    ["garbage", new Uint8Array([0x00, 0xff, 0x13, 0x37, 0x42]), /not a glTF/],
    ["text", new TextEncoder().encode("solid cube\n"), /not a glTF/],
    ["empty", new Uint8Array(0), /not a glTF/],
    ["truncated GLB", good.slice(0, Math.floor(good.length / 2)), /malformed glTF/],
    ["GLB header only", good.slice(0, 12), /malformed glTF/],
  ];
  for (const [name, bytes, re] of cases) {
    for (const call of [() => u.unwrap(bytes), () => u.evaluate(bytes), () => u.meshData(bytes), () => u.compare(bytes)]) {
      assert.throws(call, (e) => {
        assert.ok(e instanceof Error, `${name}: expected an Error, got ${e}`);
        assert.match(e.message, re, `${name}: message was "${e.message}"`);
        return true;
      });
    }
  }
  assert.throws(() => u.unwrap(good, { method: "gt" }), /own layout/);
  assert.throws(() => u.unwrap(good, { method: "slim" }), /invalid options: .*unknown method "slim"/);
  assert.throws(() => u.unwrap(good, { uv_target: "sideways" }), /invalid options/);
  // the caps: a mesh over one fails with a message naming the option, before any work on it
  const capped = [
    [{ load: { max_triangles: 10 } }, /triangles = \d+ exceeds the limit 10 .*max_triangles/],
    [{ load: { max_vertices: 10 } }, /vertices = \d+ exceeds the limit 10 .*max_vertices/],
    [{ load: { max_bytes: 100 } }, /the file: bytes = \d+ exceeds the limit 100 .*load\.max_bytes/],
    [{ max_charts: 1 }, /charts = \d+ exceeds the limit 1 .*max_charts/],
  ];
  for (const [opts, re] of capped) assert.throws(() => u.unwrap(good, opts), re, JSON.stringify(opts));
  assert.throws(() => u.meshData({ "a.glb": good }, { load: { max_bytes: 100 } }), /file "a\.glb": bytes = /);
  // a progress callback that throws stops the unwrap at once, with its own exception
  const stop = new Error("stop here");
  const seen = [];
  const throwing = (p) => {
    seen.push(p.stage);
    if (p.stage === "charts") throw stop;
  };
  assert.throws(() => u.unwrap(good, {}, throwing), (e) => e === stop);
  assert.deepEqual(seen, ["parse", "parse", "charts"], "nothing runs after the callback threw");
  assert.throws(() => u.compare(good, {}, () => { throw stop; }), (e) => e === stop);
  // still usable
  assert.equal(u.unwrap(good).faces > 0, true);
});

test("unwrapArrays(): positions and indices in, new UVs, indices and a vertex map out (as xatlas)", () => {
  const u = new dreamuv.Unwrapper();
  // the unit cube: 8 vertices, 12 triangles wound outwards
  const positions = new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1]);
  const quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
  const indices = new Uint32Array(quads.flatMap(([a, b, c, d]) => [a, b, c, a, c, d]));
  const stages = [];
  const out = u.unwrapArrays({ positions, indices }, { method: "lscm+rectify" }, (p) => stages.push(p.stage));
  assert.ok(out.uvs instanceof Float32Array && out.indices instanceof Uint32Array && out.vertexMap instanceof Uint32Array);
  assert.equal(out.indices.length, indices.length);
  assert.equal(out.uvs.length, 2 * out.vertexMap.length);
  assert.ok(out.vertexMap.length > 8 && out.vertexMap.length < 36, `${out.vertexMap.length} vertices`);
  for (let c = 0; c < indices.length; c++) assert.equal(out.vertexMap[out.indices[c]], indices[c], `corner ${c}`);
  assert.ok(out.uvs.every((x) => x >= 0 && x <= 1));
  assert.equal(out.metrics.flipped, 0);
  assert.equal(out.metrics.overlap, 0);
  assert.equal(out.metrics.mirrored, 0);
  assert.equal(out.method, "lscm+rectify");
  assert.ok(stages.includes("flatten") && stages.includes("pack"), stages.join());
  // plain arrays give the same layout
  const again = u.unwrapArrays({ positions: Array.from(positions), indices: Array.from(indices) }, { method: "lscm+rectify" });
  assert.deepEqual(Array.from(again.uvs), Array.from(out.uvs));
  // without the scores: the same layout, no metrics
  const unscored = u.unwrapArrays({ positions, indices }, { method: "lscm+rectify", metrics: false });
  assert.deepEqual(Array.from(unscored.uvs), Array.from(out.uvs));
  assert.equal(unscored.metrics, undefined);
  assert.ok(!("metrics" in unscored));
  // bad arrays are named
  assert.throws(() => u.unwrapArrays({ positions, indices: new Uint32Array([0, 1, 99]) }), /index 99 is past the 8 vertices/);
  assert.throws(() => u.unwrapArrays({ positions: positions.subarray(0, 7), indices }), /positions/);
  assert.throws(() => u.unwrapArrays({ indices }), /mesh\.positions is missing/);
  assert.throws(() => u.unwrapArrays({ positions, indices: [0, 1, -2] }), /not a vertex index/);
  assert.throws(() => u.unwrapArrays(null), /positions, indices/);
});

test("unwrapArrays() on a fixture's own triangles: every corner keeps its vertex", { skip: noFixtures }, () => {
  const u = new dreamuv.Unwrapper();
  const d = u.meshData(read(fixtures[0]));
  const out = u.unwrapArrays({ positions: d.positions, indices: d.indices });
  assert.equal(out.indices.length, d.indices.length);
  for (let c = 0; c < d.indices.length; c++) assert.equal(out.vertexMap[out.indices[c]], d.indices[c]);
  assertFiniteMetrics(out.metrics, "fixture arrays");
  assert.equal(out.metrics.flipped, 0);
});

test("generated shapes from outside the dataset (spheres, tubes, rings, caps, boxes) unwrap validly with the default, as arrays and as files", async () => {
  const u = new dreamuv.Unwrapper(shippedWeights() ?? undefined);
  for (const [name, make] of Object.entries(SHAPES)) {
    const g = make();
    const out = u.unwrapArrays(g);
    assert.equal(out.indices.length, g.indices.length, name);
    for (let c = 0; c < g.indices.length; c++) assert.equal(out.vertexMap[out.indices[c]], g.indices[c], `${name}: corner ${c}`);
    assert.ok(out.uvs.every((x) => x >= 0 && x <= 1), `${name}: a UV outside [0,1]`);
    assertFiniteMetrics(out.metrics, name);
    assert.equal(out.metrics.flipped, 0, `${name}: flipped`);
    assert.equal(out.metrics.overlap, 0, `${name}: overlap`);
    assert.deepEqual(out.warnings, [], name);
    // a floor well under what each packs today (0.47-1.0), so that a layout gone wrong shows
    assert.ok(out.metrics.pack > 0.4, `${name}: pack ${out.metrics.pack}`);
    // the same geometry as a file without UVs (as an exporter writes it) unwraps the same: a file's
    // primitive without UVs is joined where its positions differ by rounding, as the arrays are
    const doc = new Document();
    const buf = doc.createBuffer();
    const prim = doc.createPrimitive()
      .setAttribute("POSITION", doc.createAccessor().setType("VEC3").setArray(g.positions).setBuffer(buf))
      .setIndices(doc.createAccessor().setType("SCALAR").setArray(g.indices).setBuffer(buf));
    doc.createScene().addChild(doc.createNode().setMesh(doc.createMesh().addPrimitive(prim)));
    const file = u.unwrap(await new NodeIO().writeBinary(doc), { ...u.defaultOptions(), layout_only: true });
    assert.equal(file.charts.length, out.charts.length, `${name}: charts of the file`);
  }
});

test("the lean engine unwraps arrays as the full engine does, without the glTF and image API, in less wasm", { skip: noFixtures }, async () => {
  const lean = await loadLean();
  const weights = shippedWeights();
  const full = new dreamuv.Unwrapper(weights ?? undefined);
  const small = new lean.Unwrapper(weights ?? undefined);
  const d = full.meshData(read(fixtures[0]));
  const mesh = { positions: d.positions, indices: d.indices };
  for (const method of weights ? ["lscm+rectify", "model+rectify"] : ["lscm+rectify"]) {
    const a = full.unwrapArrays(mesh, { method });
    const b = small.unwrapArrays(mesh, { method });
    assert.deepEqual(Array.from(b.uvs), Array.from(a.uvs), method);
    assert.deepEqual(Array.from(b.vertexMap), Array.from(a.vertexMap), method);
    assert.deepEqual(b.metrics, a.metrics, method);
  }
  assert.deepEqual(small.methods(), full.methods());
  assert.equal(small.defaultOptions().method, full.defaultOptions().method);
  for (const name of ["unwrap", "repack", "exportLast", "compare", "evaluate", "meshData", "renderLayout"]) {
    assert.equal(typeof small[name], "undefined", name);
    assert.equal(typeof full[name], "function", name);
  }
  assert.equal(lean.metrics, undefined);
  assert.ok(fs.statSync(leanWasmPath).size < 0.8 * fs.statSync(wasmPath).size, "the lean module is not smaller");
});
