// glTF-Transform: the same calls as `@gltf-transform/functions`' unwrap and unwrapPrimitives, without watlas.
import { readFile, writeFile } from "node:fs/promises";
import { NodeIO } from "@gltf-transform/core";
import { unwrap, unwrapPrimitives } from "dreamuv/gltf-transform";

const [input, output] = process.argv.slice(2);
const io = new NodeIO();
const document = await io.readBinary(new Uint8Array(await readFile(input)));
await document.transform(unwrap({ texcoord: 0, overwrite: true, groupBy: "mesh" }));
// a second set, for a lightmap: every primitive of the scene in one atlas
const prims = document.getRoot().listMeshes().flatMap((m) => m.listPrimitives());
await unwrapPrimitives(prims, { texcoord: 1, overwrite: true });
await writeFile(output, await io.writeBinary(document));
console.log(`${prims.length} primitive(s) unwrapped into ${output}, TEXCOORD_0 and TEXCOORD_1`);
if (!prims.every((p) => p.getAttribute("TEXCOORD_0") && p.getAttribute("TEXCOORD_1"))) process.exit(1);
