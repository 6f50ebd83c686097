// dreamuv for glTF-Transform, with the names and meaning of `@gltf-transform/functions`' xatlas functions, so
// switching is one import: `document.transform(unwrap({ texcoord, overwrite, groupBy, ...options }))` and
// `await unwrapPrimitives(primitives, { texcoord, overwrite, weights, ...options })` (a `watlas` option is
// accepted and not needed).
import { Document } from "@gltf-transform/core";

import { remap, unwrapArrays } from "./index.js";

const TRIANGLES = 4;

/** Defaults, as `@gltf-transform/functions`' `UNWRAP_DEFAULTS`: TEXCOORD_0, keep existing sets, one atlas per mesh. */
export const UNWRAP_DEFAULTS = { texcoord: 0, overwrite: false, groupBy: "mesh" };

/** A primitive's triangle indices (its own, or 0..n-1). */
function triangleIndices(prim, count) {
  const idx = prim.getIndices();
  return idx ? Uint32Array.from(idx.getArray()) : Uint32Array.from({ length: count }, (_, i) => i);
}

/** `position`'s values as floats times `scale`, written to `out` from float `at`: normalized integers (a
 * quantized mesh) decoded as glTF-Transform's `getElement` decodes them. */
function positionsInto(out, at, position, scale) {
  const src = position.getArray();
  const n = position.getCount();
  if (src instanceof Float32Array && position.getElementSize() === 3) {
    for (let i = 0; i < n * 3; i++) out[at + i] = src[i] * scale;
    return;
  }
  const el = [];
  for (let i = 0; i < n; i++) {
    position.getElement(i, el);
    for (let k = 0; k < 3; k++) out[at + 3 * i + k] = (el[k] ?? 0) * scale;
  }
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

/** How much larger than its own space a mesh is drawn: the largest world scale of the nodes that use it (1
 * when none does), the weight glTF-Transform's "scene" grouping gives its primitives. */
function nodeScale(mesh) {
  let scale = 0;
  for (const parent of mesh.listParents()) {
    if (parent.propertyType !== "Node") continue;
    for (const s of parent.getWorldScale()) if (Number.isFinite(s)) scale = Math.max(scale, Math.abs(s));
  }
  return scale > 0 ? scale : 1;
}

/**
 * Unwrap `prims` into one atlas: their triangles concatenated (each primitive's positions times its weight),
 * unwrapped once, and each primitive rebuilt over its split vertices (every attribute and morph target
 * copied, new indices, the new set at `texcoord`, and the same set at every lower index the primitive lacks,
 * since glTF's sets must be numbered from 0 without gaps).
 */
async function unwrapGroup(document, prims, options) {
  const { texcoord = 0, overwrite = false, groupBy, weights, watlas, ...engine } = options;
  if (!Number.isInteger(texcoord) || texcoord < 0) {
    throw new Error(`dreamuv: texcoord must be a whole number >= 0, not ${JSON.stringify(texcoord)}`);
  }
  const semantic = `TEXCOORD_${texcoord}`;
  const parts = [];
  for (const [i, prim] of prims.entries()) {
    const position = prim.getAttribute("POSITION");
    if (prim.getMode() !== TRIANGLES || !position || (!overwrite && prim.getAttribute(semantic))) continue;
    const weight = weights?.[i] ?? 1;
    if (!(weight > 0) || !Number.isFinite(weight)) {
      throw new Error(`dreamuv: weights[${i}] must be a positive number, not ${JSON.stringify(weights[i])}`);
    }
    parts.push({ prim, position, weight, indices: triangleIndices(prim, position.getCount()) });
  }
  if (parts.length === 0) return;
  const vertices = parts.reduce((n, p) => n + p.position.getCount(), 0);
  const triangles = parts.reduce((n, p) => n + p.indices.length, 0);
  const positions = new Float32Array(vertices * 3);
  const indices = new Uint32Array(triangles);
  let v = 0;
  let t = 0;
  for (const p of parts) {
    positionsInto(positions, v * 3, p.position, p.weight);
    for (let i = 0; i < p.indices.length; i++) indices[t + i] = p.indices[i] + v;
    Object.assign(p, { firstVertex: v, firstIndex: t });
    v += p.position.getCount();
    t += p.indices.length;
  }
  const out = await unwrapArrays({ positions, indices }, { ...engine, metrics: false }); // a transform returns no scores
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
    for (let k = texcoord - 1; k >= 0; k--) {
      if (!p.prim.getAttribute(`TEXCOORD_${k}`)) p.prim.setAttribute(`TEXCOORD_${k}`, uv);
    }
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
 * New UVs at `TEXCOORD_<texcoord>` for `primitives`, all in one atlas, as `@gltf-transform/functions`'
 * `unwrapPrimitives`: primitives that already have that set are left alone unless `overwrite`; `weights` (one
 * per primitive, default 1) scale each one's positions, so a primitive of weight 2 gets twice the texels
 * along each side. Any other option is an engine unwrap option. Returns a Promise (the engine loads on first
 * use).
 */
export async function unwrapPrimitives(primitives, options = {}) {
  const prims = [...primitives];
  if (prims.length === 0) return;
  const document = Document.fromGraph(prims[0].getGraph());
  if (!document) throw new Error("dreamuv: these primitives belong to no glTF-Transform Document");
  await unwrapGroup(document, prims, { ...UNWRAP_DEFAULTS, ...options });
}

/**
 * A glTF-Transform transform that gives every triangle primitive new UVs at `TEXCOORD_<texcoord>`:
 * `groupBy` `"primitive"` (one atlas each), `"mesh"` (default: a mesh's primitives share one) or `"scene"`
 * (all share one; each mesh weighted by the largest world scale of the nodes that draw it, as
 * glTF-Transform weights them). Primitives that already have that set are left alone unless `overwrite`.
 * Any other option is an engine unwrap option (`method`, `pack`, `seams`, ..., `unwrapper` for one made with
 * weights). The replaced accessors are disposed of where nothing else uses them.
 */
export function unwrap(options = {}) {
  const opts = { ...UNWRAP_DEFAULTS, ...options, weights: undefined }; // weights: unwrapPrimitives'
  if (!["primitive", "mesh", "scene"].includes(opts.groupBy)) {
    throw new Error(`dreamuv: groupBy must be "primitive", "mesh" or "scene", not ${JSON.stringify(opts.groupBy)}`);
  }
  const transform = async (document) => {
    const meshes = document.getRoot().listMeshes();
    if (opts.groupBy === "scene") {
      const prims = [];
      const weights = [];
      for (const mesh of meshes) {
        const weight = nodeScale(mesh);
        for (const prim of mesh.listPrimitives()) {
          prims.push(prim);
          weights.push(weight);
        }
      }
      await unwrapGroup(document, prims, { ...opts, weights });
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
