// Typed arrays in, as xatlas takes them: new UVs, indices and a vertex map out.
import { unwrapArrays } from "dreamuv";

// the unit cube: 8 vertices, 12 triangles wound outwards
const positions = new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1]);
const quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
const triangles = new Uint32Array(quads.flatMap(([a, b, c, d]) => [a, b, c, a, c, d]));

const { uvs, indices, vertexMap, metrics } = await unwrapArrays({ positions, indices: triangles }, { method: "lscm+rectify" });
// uvs: 2 per new vertex (v up); indices: 3 per triangle; vertexMap: new vertex -> input vertex
console.log(`${vertexMap.length} vertices (from 8), ${indices.length / 3} triangles, ${uvs.length / 2} UVs, pack ${metrics.pack.toFixed(3)}`);
if (metrics.flipped !== 0 || vertexMap.length <= 8 || indices.length !== triangles.length) process.exit(1);
