// xatlas layouts for `dreamuv eval --protocol b --external xatlas=DIR`: each input GLB unwrapped by xatlas
// (watlas, through glTF-Transform's unwrap) in this Node process, one file at a time on one thread.
//
//   node tests/node/xatlas.mjs --data DATASET --split val [--every N] [--limit N] --out DIR
//   node tests/node/xatlas.mjs --out DIR [--data ROOT] FILE.glb...
//
// Per file: read it (NodeIO), drop every vertex attribute but POSITION (TEXCOORD_n and NORMAL above all, so
// xatlas cuts its own seams on the welded topology, as `dreamuv --reseam` does: dreamuv's loader welds equal
// positions), weld(), then unwrap({ watlas, overwrite: true, groupBy: "scene" }) (one atlas for the whole
// file, like dreamuv's one layout per file) with xatlas's pack options set to dreamuv's defaults (padding
// 4 texels at resolution 1024, crate/src/pack.rs PackOptions; glTF-Transform's unwrap calls
// atlas.generate() without options, so the Atlas it is given fills them in, and packs again where xatlas
// missed the resolution: see watlasWithPackOptions). Only the unwrap is timed
// (performance.now). Writes DIR/<path relative to the data root>.glb (for a file outside it, or without
// --data: DIR/<file name>.glb) and DIR/timings.json ({"<relative path>": ms}); DIR/xatlas.json records the
// options and, per file, the atlas count and size (more than one atlas means overlapping layouts: the
// scores show it) or the error. A failing file is logged and skipped; the exit status is 1 if any failed.
//
// The files are the manifest rows of the split in the order `dreamuv eval` walks them (sorted by path,
// component by component), so `--every N` here and there picks the same files.

import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { performance } from "node:perf_hooks";

import { Logger, NodeIO, PropertyType } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { prune, unwrap, weld } from "@gltf-transform/functions";
import * as watlas from "watlas";

import { manifestFiles } from "./load.mjs";

const USAGE = "usage: node tests/node/xatlas.mjs --out DIR [--data DATASET [--split S] [--every N] [--limit N]] [FILE.glb...]";

function parseArgs(argv) {
  const a = { every: 1, limit: Infinity, padding: 4, resolution: 1024, files: [] };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) throw new Error(`${k} needs a value\n${USAGE}`);
      return argv[++i];
    };
    const number = () => {
      const v = Number(value());
      if (!Number.isFinite(v) || v < 0) throw new Error(`${k} needs a number\n${USAGE}`);
      return v;
    };
    if (k === "--data") a.data = value();
    else if (k === "--split") a.split = value();
    else if (k === "--every") a.every = Math.max(1, number());
    else if (k === "--limit") a.limit = number();
    else if (k === "--out") a.out = value();
    else if (k === "--padding") a.padding = number();
    else if (k === "--resolution") a.resolution = number();
    else if (k === "-h" || k === "--help") {
      console.log(USAGE);
      process.exit(0);
    } else if (k.startsWith("--")) throw new Error(`unknown option ${k}\n${USAGE}`);
    else a.files.push(k);
  }
  if (!a.out) throw new Error(`--out is required\n${USAGE}`);
  if (a.files.length === 0 && !a.data) throw new Error(`give --data or files\n${USAGE}`);
  return a;
}

/** `file` relative to `root` with `/` separators, or its file name when outside it (or no root). */
function relativeName(file, root) {
  if (root) {
    const rel = path.relative(root, file);
    if (rel && !rel.startsWith("..") && !path.isAbsolute(rel)) return rel.split(path.sep).join("/");
  }
  return path.basename(file);
}

/**
 * watlas whose atlas.generate() packs with `pack` ({ padding, resolution }); `stats` gets each atlas's shape.
 * xatlas only approximates `resolution` when it estimates the texel density itself (a 1024 request may give
 * a 1274² atlas, so its 4 texels of padding would be a smaller share of the square than dreamuv's): when the
 * atlas is not exactly resolution², the charts are packed again at the density that makes it so (that is
 * part of the timed unwrap), a little lower while they do not fit in one atlas.
 */
function watlasWithPackOptions(pack, stats) {
  function Atlas() {
    const atlas = new watlas.Atlas();
    atlas.generate = (chartOptions = {}, packOptions = {}) => {
      const opts = { ...pack, ...packOptions };
      atlas.computeCharts(chartOptions);
      atlas.packCharts(opts);
      const first = { width: atlas.width, height: atlas.height, texelsPerUnit: atlas.texelsPerUnit };
      const side = Math.max(atlas.width, atlas.height);
      let repacks = 0;
      if (opts.resolution > 0 && (side !== opts.resolution || atlas.atlasCount > 1)) {
        let tpu = (atlas.texelsPerUnit * opts.resolution) / side;
        while (repacks < 8 && tpu > 0) {
          atlas.packCharts({ ...opts, texelsPerUnit: tpu });
          repacks += 1;
          if (atlas.atlasCount <= 1) break;
          tpu *= 0.97;
        }
      }
      stats.push({
        atlases: atlas.atlasCount,
        charts: atlas.chartCount,
        width: atlas.width,
        height: atlas.height,
        texelsPerUnit: atlas.texelsPerUnit,
        first,
        repacks,
      });
    };
    return atlas;
  }
  return { ...watlas, Atlas };
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  let files = args.files.length > 0 ? args.files.map((f) => path.resolve(f)) : manifestFiles(args.data, args.split);
  files = files.filter((_, i) => i % args.every === 0).slice(0, args.limit);
  const root = args.data ? path.resolve(args.data) : undefined;
  const pack = { padding: args.padding, resolution: args.resolution };

  await watlas.Initialize();
  const io = new NodeIO().registerExtensions(ALL_EXTENSIONS);
  mkdirSync(args.out, { recursive: true });
  const timings = {};
  const report = { tool: "xatlas (watlas via glTF-Transform unwrap)", pack, groupBy: "scene", files: {} };
  const save = () => {
    writeFileSync(path.join(args.out, "timings.json"), JSON.stringify(timings, null, 1) + "\n");
    writeFileSync(path.join(args.out, "xatlas.json"), JSON.stringify(report, null, 1) + "\n");
  };
  let failed = 0;
  const t0 = performance.now();
  for (const [i, file] of files.entries()) {
    const rel = relativeName(path.resolve(file), root);
    const outFile = path.join(args.out, rel.replace(/\.(glb|gltf)$/i, "") + ".glb");
    try {
      const doc = await io.read(file);
      doc.setLogger(new Logger(Logger.Verbosity.WARN));
      for (const mesh of doc.getRoot().listMeshes()) {
        for (const prim of mesh.listPrimitives()) {
          for (const semantic of prim.listSemantics()) {
            if (semantic !== "POSITION") prim.setAttribute(semantic, null);
          }
        }
      }
      await doc.transform(weld(), prune({ propertyTypes: [PropertyType.ACCESSOR] }));
      const stats = [];
      const start = performance.now();
      await doc.transform(unwrap({ watlas: watlasWithPackOptions(pack, stats), overwrite: true, groupBy: "scene" }));
      const ms = performance.now() - start;
      mkdirSync(path.dirname(outFile), { recursive: true });
      await io.write(outFile, doc);
      timings[rel] = ms;
      report.files[rel] = { ms, atlas: stats };
      const multi = stats.some((s) => s.atlases > 1) ? " (more than one atlas: overlapping)" : "";
      console.log(`[${i + 1}/${files.length}] ${rel}: ${ms.toFixed(1)} ms${multi}`);
    } catch (e) {
      failed += 1;
      report.files[rel] = { error: String(e?.message ?? e) };
      console.error(`[${i + 1}/${files.length}] ${rel}: failed: ${e?.stack ?? e}`);
    }
    save();
  }
  save();
  const secs = ((performance.now() - t0) / 1000).toFixed(1);
  console.log(`xatlas: ${files.length - failed} of ${files.length} files in ${secs} s into ${args.out}`);
  if (failed > 0) process.exitCode = 1;
}

main().catch((e) => {
  console.error(e?.message ?? e);
  process.exit(2);
});
