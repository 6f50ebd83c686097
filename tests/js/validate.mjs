// Validate GLB files with the Khronos glTF validator.
//
//   node tests/js/validate.mjs file.glb [more.glb ...]
//
// Prints one summary line per file (errors / warnings / infos / hints, and each issue at warning level or
// above). Exits 1 when any file has an error or a warning, 2 on bad usage or a missing dependency, else 0.
// Infos and hints (for example UNUSED_OBJECT for what a source file itself leaves unused) are printed as
// counts and do not fail.
import { readFile } from "node:fs/promises";

let validator;
try {
  validator = await import("gltf-validator");
} catch (e) {
  console.error("gltf-validator is not installed: run `npm ci --prefix tests/js`");
  process.exit(2);
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node tests/js/validate.mjs file.glb [more.glb ...]");
  process.exit(2);
}

let failed = false;
for (const file of files) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, {
    uri: file,
    maxIssues: 0,
    // Exports are single GLBs: any external resource is reported as missing rather than read.
    externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri} not available`)),
  });
  const s = report.issues;
  console.log(
    `${file}: ${s.numErrors} errors, ${s.numWarnings} warnings, ${s.numInfos} infos, ${s.numHints} hints`
  );
  const minor = {};
  for (const m of s.messages) {
    if (m.severity >= 2) minor[m.code] = (minor[m.code] ?? 0) + 1;
  }
  const codes = Object.entries(minor).map(([c, n]) => `${c} x${n}`);
  if (codes.length > 0) console.log(`  infos/hints: ${codes.join(", ")}`);
  for (const m of s.messages) {
    if (m.severity <= 1) {
      const level = m.severity === 0 ? "error" : "warning";
      console.log(`  ${level} ${m.code} at ${m.pointer ?? "-"}: ${m.message}`);
    }
  }
  if (s.numErrors > 0 || s.numWarnings > 0) failed = true;
}
process.exit(failed ? 1 : 0);
