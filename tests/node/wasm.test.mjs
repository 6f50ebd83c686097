// The wasm package as JS sees it: `./build.sh wasm`, then `node --test tests/node/`.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import path from "node:path";
import { test } from "node:test";

import { fixtureFiles, loadDreamuv, root } from "./load.mjs";

const dreamuv = await loadDreamuv();

test("version() is the crate version", () => {
  const v = dreamuv.version();
  assert.equal(typeof v, "string");
  assert.match(v, /^\d+\.\d+\.\d+/);
});

test("metrics() throws a not-glTF Error for bytes that are not glTF", () => {
  const inputs = {
    text: new TextEncoder().encode("solid cube\nfacet normal 0 0 1\n"),
    binary: new Uint8Array([0x00, 0xff, 0x13, 0x37, 0x42, 0x00, 0x00, 0x01]),
    empty: new Uint8Array(0),
  };
  for (const [name, bytes] of Object.entries(inputs)) {
    assert.throws(
      () => dreamuv.metrics(bytes),
      (e) => {
        assert.ok(e instanceof Error, `${name}: expected an Error, got ${e}`);
        assert.match(e.message, /not a glTF/i, `${name}: message was "${e.message}"`);
        return true;
      },
    );
  }
  // An error is returned, not a trap: the instance still works afterwards.
  assert.equal(typeof dreamuv.version(), "string");
});

const fixtures = fixtureFiles();

test("metrics() scores every fixture mesh", { skip: fixtures.length === 0 && "no tests/fixtures/*.glb" }, async (t) => {
  for (const file of fixtures) {
    await t.test(path.relative(root, file), () => {
      const m = dreamuv.metrics(readFileSync(file));
      assert.equal(typeof m, "object");
      for (const key of ["pack", "e_conf"]) {
        assert.ok(Number.isFinite(m[key]), `${key} = ${m[key]} is not a finite number`);
      }
      assert.ok(Number.isInteger(m.islands) && m.islands >= 1, `islands = ${m.islands}, expected >= 1`);
    });
  }
});
