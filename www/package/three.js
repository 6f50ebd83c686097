// dreamuv for three.js: unwrapGeometry(geometry, options) -> a new BufferGeometry with new UVs, every other
// attribute (and morph attribute) carried through the vertex split, groups kept.
import { BufferAttribute, BufferGeometry } from "three";
import { remap, unwrapArrays } from "./index.js";

/** An attribute's values as a plain typed array (interleaved attributes read element by element). */
function values(attr) {
  const n = attr.count * attr.itemSize;
  if (!attr.isInterleavedBufferAttribute && attr.array.length === n) return attr.array;
  const out = new attr.array.constructor(n);
  for (let i = 0; i < attr.count; i++) {
    for (let k = 0; k < attr.itemSize; k++) out[i * attr.itemSize + k] = attr.getComponent(i, k);
  }
  return out;
}

/**
 * Unwrap a three.js `BufferGeometry` (triangles, indexed or not). `options.attribute` names the new UV
 * attribute (default `"uv"`; `"uv1"` for a lightmap set); the rest are `unwrapArrays` options.
 * Returns `{ geometry, result }`: the new geometry and what `unwrapArrays` returned.
 */
export async function unwrapGeometry(geometry, options = {}) {
  const { attribute = "uv", ...rest } = options;
  const position = geometry.getAttribute("position");
  if (!position) throw new Error("dreamuv: the geometry has no position attribute");
  // through the getters, which decode normalized integers (a quantized mesh's positions)
  const positions = new Float32Array(position.count * 3);
  for (let i = 0; i < position.count; i++) {
    positions[3 * i] = position.getX(i);
    positions[3 * i + 1] = position.getY(i);
    positions[3 * i + 2] = position.getZ(i);
  }
  const indices = geometry.index
    ? Uint32Array.from(values(geometry.index))
    : Uint32Array.from({ length: position.count }, (_, i) => i);
  const result = await unwrapArrays({ positions, indices }, rest);
  const out = new BufferGeometry();
  for (const [name, attr] of Object.entries(geometry.attributes)) {
    if (name === attribute) continue;
    out.setAttribute(name, new BufferAttribute(remap(values(attr), attr.itemSize, result.vertexMap), attr.itemSize, attr.normalized));
  }
  for (const [name, list] of Object.entries(geometry.morphAttributes)) {
    out.morphAttributes[name] = list.map(
      (attr) => new BufferAttribute(remap(values(attr), attr.itemSize, result.vertexMap), attr.itemSize, attr.normalized),
    );
  }
  out.morphTargetsRelative = geometry.morphTargetsRelative;
  out.setAttribute(attribute, new BufferAttribute(result.uvs, 2));
  out.setIndex(new BufferAttribute(result.indices, 1));
  for (const g of geometry.groups) out.addGroup(g.start, g.count, g.materialIndex);
  out.name = geometry.name;
  out.userData = { ...geometry.userData };
  return { geometry: out, result };
}
