// Small glTF files built in JS for the wasm tests: a cube without UVs, as .gltf + .bin or as .glb.

/** A unit cube (8 vertices, 12 triangles, no TEXCOORD) as `{ json, bin }`; `uri` names the buffer file. */
export function cubeGltf(uri = "cube.bin") {
  const p = [
    [0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
    [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1],
  ];
  // counter-clockwise seen from outside
  const tris = [
    [0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7],
    [0, 1, 5], [0, 5, 4], [3, 6, 2], [3, 7, 6],
    [0, 4, 7], [0, 7, 3], [1, 2, 6], [1, 6, 5],
  ];
  const pos = new Float32Array(p.flat());
  const idx = new Uint16Array(tris.flat());
  const bin = new Uint8Array(pos.byteLength + idx.byteLength);
  bin.set(new Uint8Array(pos.buffer), 0);
  bin.set(new Uint8Array(idx.buffer), pos.byteLength);
  const json = {
    asset: { version: "2.0" },
    scene: 0,
    scenes: [{ nodes: [0] }],
    nodes: [{ mesh: 0 }],
    meshes: [{ primitives: [{ attributes: { POSITION: 0 }, indices: 1 }] }],
    buffers: [{ byteLength: bin.length, ...(uri ? { uri } : {}) }],
    bufferViews: [
      { buffer: 0, byteOffset: 0, byteLength: pos.byteLength, target: 34962 },
      { buffer: 0, byteOffset: pos.byteLength, byteLength: idx.byteLength, target: 34963 },
    ],
    accessors: [
      { bufferView: 0, componentType: 5126, count: 8, type: "VEC3", min: [0, 0, 0], max: [1, 1, 1] },
      { bufferView: 1, componentType: 5123, count: idx.length, type: "SCALAR" },
    ],
  };
  return { json, bin };
}

/** `json` + `bin` as one GLB. */
export function toGlb(json, bin) {
  const enc = new TextEncoder();
  let text = enc.encode(JSON.stringify(json));
  const pad4 = (n) => (n + 3) & ~3;
  const jsonLen = pad4(text.length);
  const binLen = pad4(bin.length);
  const out = new Uint8Array(12 + 8 + jsonLen + 8 + binLen);
  const dv = new DataView(out.buffer);
  dv.setUint32(0, 0x46546c67, true); // "glTF"
  dv.setUint32(4, 2, true);
  dv.setUint32(8, out.length, true);
  dv.setUint32(12, jsonLen, true);
  dv.setUint32(16, 0x4e4f534a, true); // JSON
  out.fill(0x20, 20, 20 + jsonLen);
  out.set(text, 20);
  const b = 20 + jsonLen;
  dv.setUint32(b, binLen, true);
  dv.setUint32(b + 4, 0x004e4942, true); // BIN
  out.set(bin, b + 8);
  return out;
}

/** The cube as a GLB without UVs. */
export function cubeGlb() {
  const { json, bin } = cubeGltf(null);
  return toGlb(json, bin);
}
