// glTF-Transform: the same call as `@gltf-transform/functions`' unwrap, without watlas.
import { readFile, writeFile } from "node:fs/promises";
import { NodeIO } from "@gltf-transform/core";
import { unwrap } from "dreamuv/gltf-transform";

const [input, output] = process.argv.slice(2);
const io = new NodeIO();
const document = await io.readBinary(new Uint8Array(await readFile(input)));
await document.transform(unwrap({ texcoord: 0, overwrite: true, groupBy: "mesh" }));
await writeFile(output, await io.writeBinary(document));
const prims = document.getRoot().listMeshes().flatMap((m) => m.listPrimitives());
console.log(`${prims.length} primitive(s) unwrapped into ${output}`);
if (!prims.every((p) => p.getAttribute("TEXCOORD_0"))) process.exit(1);
