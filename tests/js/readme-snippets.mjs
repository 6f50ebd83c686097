// The npm package's README against its examples: every ```js block of the README must be part of the example
// the text before it names (`examples/NAME.mjs`), line by line in order (each line trimmed; blank lines
// ignored), so the example, which `./build.sh package check` runs, runs the snippet. A snippet that drifts
// from its example, or names none, fails.
//
//   node tests/js/readme-snippets.mjs README.md examples/
//
// Exits 1 on a mismatch, 2 on bad usage; prints one line per snippet.
import { existsSync, readFileSync } from "node:fs";
import path from "node:path";

const [readme, examples] = process.argv.slice(2);
if (!readme || !examples) {
  console.error("usage: node tests/js/readme-snippets.mjs README.md examples/");
  process.exit(2);
}

const text = readFileSync(readme, "utf8");
const fence = /^```(\S*)[^\n]*\n([\s\S]*?)^```[ \t]*$/gm;
const lines = (s) => s.split("\n").map((l) => l.trim()).filter((l) => l !== "");
let failed = false;
let count = 0;
let prose = 0; // where the text since the previous block starts
for (const m of text.matchAll(fence)) {
  const [block, lang, code] = m;
  const before = text.slice(prose, m.index);
  prose = m.index + block.length;
  if (!/^(js|javascript|mjs)$/i.test(lang)) continue;
  count += 1;
  const where = `${readme}:${text.slice(0, m.index).split("\n").length}`;
  const named = [...before.matchAll(/examples\/([\w.-]+\.mjs)/g)].map((x) => x[1]);
  if (named.length === 0) {
    console.log(`${where}: FAIL: the text before this snippet names no examples/*.mjs to run it`);
    failed = true;
    continue;
  }
  const example = path.join(examples, named.at(-1));
  if (!existsSync(example)) {
    console.log(`${where}: FAIL: ${example} does not exist`);
    failed = true;
    continue;
  }
  const want = lines(code);
  const have = lines(readFileSync(example, "utf8"));
  let at = 0;
  const missing = [];
  for (const line of want) {
    const i = have.indexOf(line, at);
    if (i < 0) missing.push(line);
    else at = i + 1;
  }
  if (missing.length) {
    console.log(`${where}: FAIL: not in ${example} (in this order):\n${missing.map((l) => `    ${l}`).join("\n")}`);
    failed = true;
  } else {
    console.log(`${where}: ${want.length} lines, all in ${example}`);
  }
}
if (count === 0) {
  console.log(`${readme}: FAIL: no js snippets found`);
  failed = true;
}
process.exit(failed ? 1 : 0);
