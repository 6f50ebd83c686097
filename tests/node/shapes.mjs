// Generated meshes from outside the dataset: the parametric primitives a web developer tries first, built the
// way three.js builds its geometries (a UV sphere with a duplicated seam column and one vertex per pole
// triangle, a capped cylinder whose caps have their own vertices, a box of six separate faces), plus the
// tubes and rings that game meshes rarely hold (a torus, a torus knot, a bent pipe). Each is
// `{ positions: Float32Array, indices: Uint32Array }`, unwelded where three.js leaves it unwelded, so the
// engine's own welding is part of what is measured. Used by `unwrap.test.mjs` (every shape unwraps validly)
// and `bench.mjs` (beside xatlas: charts, pack, time).

const TAU = 2 * Math.PI;

/** A `nu × nv` grid of quads over `f(s, t)`, s and t in [0, 1], as triangles; `wrapU`/`wrapV`: the last
 * column (row) is the first one (a closed direction, welded). */
function grid(nu, nv, f, wrapU = false, wrapV = false) {
  const cu = wrapU ? nu : nu + 1;
  const cv = wrapV ? nv : nv + 1;
  const positions = [];
  for (let j = 0; j < cv; j++) for (let i = 0; i < cu; i++) positions.push(...f(i / nu, j / nv));
  const at = (j, i) => (j % cv) * cu + (i % cu);
  const indices = [];
  for (let j = 0; j < nv; j++) {
    for (let i = 0; i < nu; i++) indices.push(at(j, i), at(j, i + 1), at(j + 1, i + 1), at(j, i), at(j + 1, i + 1), at(j + 1, i));
  }
  return { positions, indices };
}

/** Several meshes as one (their vertices renumbered). */
function merge(...parts) {
  const positions = [];
  const indices = [];
  for (const p of parts) {
    const base = positions.length / 3;
    positions.push(...p.positions);
    indices.push(...p.indices.map((i) => i + base));
  }
  return { positions, indices };
}

const typed = ({ positions, indices }) => ({ positions: new Float32Array(positions), indices: new Uint32Array(indices) });

/** three.js's SphereGeometry(1, ws, hs): (ws + 1) × (hs + 1) vertices, the seam column twice, one pole vertex
 * per pole triangle, the degenerate pole triangles left out. */
function sphere(ws, hs) {
  const positions = [];
  for (let iy = 0; iy <= hs; iy++) {
    const v = iy / hs;
    for (let ix = 0; ix <= ws; ix++) {
      const u = ix / ws;
      positions.push(-Math.cos(u * TAU) * Math.sin(v * Math.PI), Math.cos(v * Math.PI), Math.sin(u * TAU) * Math.sin(v * Math.PI));
    }
  }
  const at = (iy, ix) => iy * (ws + 1) + ix;
  const indices = [];
  for (let iy = 0; iy < hs; iy++) {
    for (let ix = 0; ix < ws; ix++) {
      const [a, b, c, d] = [at(iy, ix + 1), at(iy, ix), at(iy + 1, ix), at(iy + 1, ix + 1)];
      if (iy !== 0) indices.push(a, b, d);
      if (iy !== hs - 1) indices.push(b, c, d);
    }
  }
  return { positions, indices };
}

/** A torus: ring radius 3, tube radius 1, closed both ways. */
const torus = (nu, nv) =>
  grid(nu, nv, (s, t) => {
    const r = 3 + Math.cos(TAU * t);
    return [r * Math.cos(TAU * s), r * Math.sin(TAU * s), Math.sin(TAU * t)];
  }, true, true);

/** three.js's TorusKnotGeometry(1, 0.4, tubular, radial, 2, 3): a tube along a (2, 3) torus knot whose rings
 * turn with the curve's frame (so the tube's long edges spiral). */
function torusKnot(tubular, radial) {
  const [p, q] = [2, 3];
  const curve = (u) => {
    const r = 0.5 * (2 + Math.cos((q / p) * u));
    return [r * Math.cos(u), r * Math.sin(u), 0.5 * Math.sin((q / p) * u)];
  };
  const sub = (a, b) => a.map((x, k) => x - b[k]);
  const add = (a, b) => a.map((x, k) => x + b[k]);
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = (a) => a.map((x) => x / Math.hypot(...a));
  const positions = [];
  for (let i = 0; i <= tubular; i++) {
    const u = (i / tubular) * p * TAU;
    const p1 = curve(u);
    const p2 = curve(u + 0.01);
    const t = sub(p2, p1);
    const b = unit(cross(t, add(p2, p1)));
    const n = unit(cross(b, t));
    for (let j = 0; j <= radial; j++) {
      const v = (j / radial) * TAU;
      const [cx, cy] = [-0.4 * Math.cos(v), 0.4 * Math.sin(v)];
      positions.push(...p1.map((x, k) => x + cx * n[k] + cy * b[k]));
    }
  }
  const at = (i, j) => i * (radial + 1) + j;
  const indices = [];
  for (let i = 1; i <= tubular; i++) {
    for (let j = 1; j <= radial; j++) {
      const [a, b, c, d] = [at(i - 1, j - 1), at(i, j - 1), at(i, j), at(i - 1, j)];
      indices.push(a, b, d, b, c, d);
    }
  }
  return { positions, indices };
}

/** A pipe of radius 0.5 bent along a half circle of radius 4, open at both ends. */
const bentPipe = (nu, nv) =>
  grid(nu, nv, (s, t) => {
    const a = t * Math.PI;
    const r = 4 + 0.5 * Math.cos(TAU * s);
    return [r * Math.cos(a), r * Math.sin(a), 0.5 * Math.sin(TAU * s)];
  }, true, false);

/** A cylinder of radius 1 and height 4 with caps of their own vertices (three.js's CylinderGeometry). */
function cylinder(radial, height) {
  const side = grid(radial, height, (s, t) => [Math.cos(TAU * s), Math.sin(TAU * s), 4 * t], true, false);
  const cap = (z, flip) => {
    const positions = [0, 0, z];
    const indices = [];
    for (let i = 0; i < radial; i++) positions.push(Math.cos((TAU * i) / radial), Math.sin((TAU * i) / radial), z);
    for (let i = 0; i < radial; i++) {
      const [a, b] = [1 + i, 1 + ((i + 1) % radial)];
      indices.push(...(flip ? [0, b, a] : [0, a, b]));
    }
    return { positions, indices };
  };
  return merge(side, cap(0, true), cap(4, false));
}

/** A box 2 × 1 × 3 of six separate faces, each an `n × n` grid (three.js's BoxGeometry with segments). */
function box(n) {
  const [w, h, d] = [2, 1, 3];
  const face = (f) => grid(n, n, (s, t) => f(s, t));
  return merge(
    face((s, t) => [w * s, h * t, d]),
    face((s, t) => [w * (1 - s), h * t, 0]),
    face((s, t) => [w, h * t, d * (1 - s)]),
    face((s, t) => [0, h * t, d * s]),
    face((s, t) => [w * s, h, d * (1 - t)]),
    face((s, t) => [w * s, 0, d * t]),
  );
}

/** The shapes, by name: each a function returning fresh typed arrays. */
export const SHAPES = {
  "sphere 32x16": () => typed(sphere(32, 16)),
  "sphere 128x64": () => typed(sphere(128, 64)),
  "torus 96x24": () => typed(torus(96, 24)),
  "torus knot 256x32": () => typed(torusKnot(256, 32)),
  "bent pipe 32x60": () => typed(bentPipe(32, 60)),
  "capped cylinder 48x8": () => typed(cylinder(48, 8)),
  "box 8x8 per face": () => typed(box(8)),
};
