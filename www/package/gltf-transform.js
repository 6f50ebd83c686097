// dreamuv for glTF-Transform: `document.transform(unwrap({ texcoord, overwrite, groupBy, ...options }))`, with
// the option names and meaning of `@gltf-transform/functions`' `unwrap` (xatlas), so switching is one import.
import { remap, unwrapArrays } from "./index.js";

const TRIANGLES = 4;

/** Defaults, as `@gltf-transform/functions`' `UNWRAP_DEFAULTS`: TEXCOORD_0, keep existing sets, one atlas per mesh. */
export const UNWRAP_DEFAULTS = { texcoord: 0, overwrite: false, groupBy: "mesh" };

/** A primitive's triangle indices (its own, or 0..n-1). */
function triangleIndices(prim, count) {
  const idx = prim.getIndices();
  return idx ? Uint32Array.from(idx.getArray()) : Uint32Array.from({ length: count }, (_, i) => i);
}

/** A copy of `accessor` with one element per new vertex of `map`. */
function remapped(document, accessor, map, buffer) {
  return document
    .createAccessor()
    .setType(accessor.getType())
    .setNormalized(accessor.getNormalized())
    .setArray(remap(accessor.getArray(), accessor.getElementSize(), map))
    .setBuffer(buffer);
}

/**
 * Unwrap `prims` into one atlas: their triangles concatenated, unwrapped once, and each primitive rebuilt
 * over its split vertices (every attribute and morph target copied, new indices, the new set at `texcoord`).
 */
async function unwrapGroup(document, prims, options) {
  const { texcoord, overwrite, groupBy, ...engine } = options;
  const semantic = `TEXCOORD_${texcoord}`;
  const todo = prims.filter(
    (p) => p.getMode() === TRIANGLES && p.getAttribute("POSITION") && (overwrite || !p.getAttribute(semantic)),
  );
  if (todo.length === 0) return;
  const parts = todo.map((prim) => {
    const position = prim.getAttribute("POSITION");
    return { prim, position, indices: triangleIndices(prim, position.getCount()) };
  });
  const vertices = parts.reduce((n, p) => n + p.position.getCount(), 0);
  const triangles = parts.reduce((n, p) => n + p.indices.length, 0);
  const positions = new Float32Array(vertices * 3);
  const indices = new Uint32Array(triangles);
  let v = 0;
  let t = 0;
  for (const p of parts) {
    const src = p.position.getArray();
    for (let i = 0; i < p.position.getCount() * 3; i++) positions[v * 3 + i] = Number(src[i]);
    for (let i = 0; i < p.indices.length; i++) indices[t + i] = p.indices[i] + v;
    Object.assign(p, { firstVertex: v, firstIndex: t });
    v += p.position.getCount();
    t += p.indices.length;
  }
  const out = await unwrapArrays({ positions, indices }, engine);
  const buffer = document.getRoot().listBuffers()[0] ?? document.createBuffer();
  for (const p of parts) {
    // this primitive's new vertices, numbered in order of first use by its triangles
    const local = new Map();
    const map = [];
    const uvs = [];
    const idx = new Uint32Array(p.indices.length);
    for (let i = 0; i < p.indices.length; i++) {
      const g = out.indices[p.firstIndex + i];
      let l = local.get(g);
      if (l === undefined) {
        l = map.length;
        local.set(g, l);
        map.push(out.vertexMap[g] - p.firstVertex);
        uvs.push(out.uvs[2 * g], 1 - out.uvs[2 * g + 1]); // glTF stores v downwards
      }
      idx[i] = l;
    }
    const vertexMap = Uint32Array.from(map);
    const replaced = new Set();
    for (const sem of p.prim.listSemantics()) {
      const old = p.prim.getAttribute(sem);
      replaced.add(old);
      if (sem !== semantic) p.prim.setAttribute(sem, remapped(document, old, vertexMap, buffer));
    }
    for (const target of p.prim.listTargets()) {
      for (const sem of target.listSemantics()) {
        const old = target.getAttribute(sem);
        replaced.add(old);
        target.setAttribute(sem, remapped(document, old, vertexMap, buffer));
      }
    }
    const uv = document.createAccessor().setType("VEC2").setArray(Float32Array.from(uvs)).setBuffer(buffer);
    p.prim.setAttribute(semantic, uv);
    const IndexArray = map.length <= 65535 ? Uint16Array : Uint32Array;
    if (p.prim.getIndices()) replaced.add(p.prim.getIndices());
    p.prim.setIndices(document.createAccessor().setType("SCALAR").setArray(IndexArray.from(idx)).setBuffer(buffer));
    // the old accessors go when nothing else uses them (another primitive, an animation, a skin)
    for (const old of replaced) {
      if (old.listParents().every((parent) => parent.propertyType === "Root")) old.dispose();
    }
  }
}

/**
 * A glTF-Transform transform that gives every triangle primitive new UVs at `TEXCOORD_<texcoord>`:
 * `groupBy` `"primitive"` (one atlas each), `"mesh"` (default: a mesh's primitives share one) or `"scene"`
 * (all share one; positions are taken in each mesh's own space). Primitives that already have that set are
 * left alone unless `overwrite`. Any other option is an engine unwrap option (`method`, `pack`, `seams`, ...,
 * `unwrapper` for one made with weights). The replaced accessors are disposed of where nothing else uses them.
 */
export function unwrap(options = {}) {
  const opts = { ...UNWRAP_DEFAULTS, ...options };
  if (!["primitive", "mesh", "scene"].includes(opts.groupBy)) {
    throw new Error(`dreamuv: groupBy must be "primitive", "mesh" or "scene", not ${JSON.stringify(opts.groupBy)}`);
  }
  const transform = async (document) => {
    const meshes = document.getRoot().listMeshes();
    if (opts.groupBy === "scene") {
      await unwrapGroup(document, meshes.flatMap((m) => m.listPrimitives()), opts);
    } else {
      for (const mesh of meshes) {
        if (opts.groupBy === "mesh") await unwrapGroup(document, mesh.listPrimitives(), opts);
        else for (const prim of mesh.listPrimitives()) await unwrapGroup(document, [prim], opts);
      }
    }
  };
  Object.defineProperty(transform, "name", { value: "unwrap" });
  return transform;
}
