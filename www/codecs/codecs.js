// Compressed glTF on the page: glTF-Transform with the ecosystem's codecs (draco3dgltf, meshoptimizer) reads a
// Draco- or meshopt-compressed file into a plain GLB for the engine, and compresses the engine's GLB again
// with the same extension. `./build.sh wasm` bundles this module into www/vendor/codecs.js, with Draco's
// wasm beside it; the page imports it only for a file that needs it.
import { WebIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS, EXTMeshoptCompression, KHRDracoMeshCompression } from "@gltf-transform/extensions";
import createDracoDecoder from "draco3dgltf/draco_decoder_gltf_nodejs.js";
import createDracoEncoder from "draco3dgltf/draco_encoder_gltf_nodejs.js";
import { MeshoptDecoder } from "meshoptimizer/decoder";
import { MeshoptEncoder } from "meshoptimizer/encoder";

/** The compression extensions this module reads and writes. */
export const SUPPORTED = ["KHR_draco_mesh_compression", "EXT_meshopt_compression"];

const wasm = async (name) => {
  const res = await fetch(new URL(`./${name}`, import.meta.url));
  if (!res.ok) throw new Error(`${name}: HTTP ${res.status}`);
  return new Uint8Array(await res.arrayBuffer());
};

// each codec is loaded once, on first use
const once = (f) => {
  let p = null;
  return () => (p ??= f().catch((e) => { p = null; throw e; }));
};
const codecs = {
  "draco3d.decoder": once(async () => createDracoDecoder({ wasmBinary: await wasm("draco_decoder_gltf.wasm") })),
  "draco3d.encoder": once(async () => createDracoEncoder({ wasmBinary: await wasm("draco_encoder.wasm") })),
  "meshopt.decoder": once(async () => (await MeshoptDecoder.ready, MeshoptDecoder)),
  "meshopt.encoder": once(async () => (await MeshoptEncoder.ready, MeshoptEncoder)),
};
const NEEDS = {
  KHR_draco_mesh_compression: "draco3d",
  EXT_meshopt_compression: "meshopt",
};

/** A WebIO with every extension and the codecs (`decoder` or `encoder`) of the given extensions. */
async function ioFor(extensions, role) {
  const deps = {};
  for (const name of extensions) {
    const key = `${NEEDS[name]}.${role}`;
    if (codecs[key]) deps[key] = await codecs[key]();
  }
  return new WebIO().registerExtensions(ALL_EXTENSIONS).registerDependencies(deps);
}

const isGlb = (bytes) => bytes.length >= 12 && new TextDecoder().decode(bytes.subarray(0, 4)) === "glTF";

/**
 * Decode a compressed model: `files` is `{ path: ArrayBuffer }` (a .gltf's buffers and images beside it),
 * `key` the model's path, `extensions` its compression extensions. Returns a plain GLB (an ArrayBuffer)
 * holding everything the model refers to.
 */
export async function decode(files, key, extensions) {
  const io = await ioFor(extensions, "decoder");
  const bytes = new Uint8Array(files[key]);
  let document;
  if (isGlb(bytes)) {
    document = await io.readBinary(bytes);
  } else {
    const json = JSON.parse(new TextDecoder().decode(bytes));
    const dir = key.includes("/") ? key.slice(0, key.lastIndexOf("/") + 1) : "";
    const resources = {};
    for (const def of [...(json.buffers ?? []), ...(json.images ?? [])]) {
      if (!def.uri || def.uri.startsWith("data:")) continue;
      const path = new URL(def.uri, `file:///${dir}`).pathname.slice(1);
      const file = files[decodeURIComponent(path)] ?? files[path];
      if (!file) throw new Error(`missing ${def.uri} (expected beside the .gltf as ${decodeURIComponent(path)})`);
      resources[def.uri] = new Uint8Array(file);
    }
    document = await io.readJSON({ json, resources });
  }
  // the data is decoded: written without the compression extensions, the GLB is plain
  for (const ext of document.getRoot().listExtensionsUsed()) {
    if (SUPPORTED.includes(ext.extensionName)) ext.dispose();
  }
  const out = await io.writeBinary(document);
  return out.buffer.slice(out.byteOffset, out.byteOffset + out.byteLength);
}

/** A plain GLB (an ArrayBuffer) compressed with the given extensions: the GLB as an ArrayBuffer. */
export async function encode(glb, extensions) {
  const io = await ioFor(extensions, "encoder");
  const document = await io.readBinary(new Uint8Array(glb));
  for (const name of extensions) {
    if (name === "KHR_draco_mesh_compression") {
      // Draco's defaults, as @gltf-transform/functions' draco() sets them
      document.createExtension(KHRDracoMeshCompression).setRequired(true).setEncoderOptions({
        method: KHRDracoMeshCompression.EncoderMethod.EDGEBREAKER,
      });
    } else if (name === "EXT_meshopt_compression") {
      // the attributes as they are (the new UVs are not quantized again), compressed without loss
      document.createExtension(EXTMeshoptCompression).setRequired(true).setEncoderOptions({
        method: EXTMeshoptCompression.EncoderMethod.QUANTIZE,
      });
    }
  }
  const out = await io.writeBinary(document);
  return out.buffer.slice(out.byteOffset, out.byteOffset + out.byteLength);
}
