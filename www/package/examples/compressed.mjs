// Compressed inputs as the web ships them (EXT_meshopt_compression, KHR_draco_mesh_compression): glTF-Transform
// decodes them with the ecosystem's decoders, dreamuv unwraps the geometry, and the file is written back
// compressed with the same extension.
import { readFile, writeFile } from "node:fs/promises";
import { NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { draco, meshopt } from "@gltf-transform/functions";
import draco3d from "draco3dgltf";
import { MeshoptDecoder, MeshoptEncoder } from "meshoptimizer";
import { unwrap } from "dreamuv/gltf-transform";

const [input, outDir] = process.argv.slice(2);
await MeshoptDecoder.ready;
await MeshoptEncoder.ready;
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({
  "meshopt.decoder": MeshoptDecoder,
  "meshopt.encoder": MeshoptEncoder,
  "draco3d.decoder": await draco3d.createDecoderModule(),
  "draco3d.encoder": await draco3d.createEncoderModule(),
});
const source = new Uint8Array(await readFile(input));
for (const [name, compress, extension] of [
  ["meshopt", meshopt({ encoder: MeshoptEncoder }), "EXT_meshopt_compression"],
  ["draco", draco(), "KHR_draco_mesh_compression"],
]) {
  // a compressed copy, as a web pipeline would serve it
  const shipped = await io.readBinary(source);
  await shipped.transform(compress);
  const bytes = await io.writeBinary(shipped);
  // read (decoded), unwrap, write (compressed again: the extension stays in the document)
  const document = await io.readBinary(bytes);
  await document.transform(unwrap({ overwrite: true, method: "lscm+rectify" }));
  const out = await io.writeBinary(document);
  await writeFile(`${outDir}/${name}.glb`, out);
  const used = document.getRoot().listExtensionsUsed().map((e) => e.extensionName);
  const prims = document.getRoot().listMeshes().flatMap((m) => m.listPrimitives());
  console.log(`${name}: ${bytes.length} bytes in, ${out.length} out, ${prims.length} primitive(s), extensions ${used.join(", ")}`);
  if (!used.includes(extension) || !prims.every((p) => p.getAttribute("TEXCOORD_0"))) process.exit(1);
}
