//! Test meshes with known answers, and the distortion measures the tests use.

use glam::{DMat2, DVec2, Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, TAU};

use crate::charts::Patch;
use crate::mesh::{local_frame, signed_area_2d};
use crate::Result;

/// `f` on the patch (chart 0) of `p` and `t`, or the patch's own error.
pub fn on<T>(p: &[Vec3], t: &[[u32; 3]], f: impl FnOnce(&Patch) -> Result<T>) -> Result<T> {
    f(&Patch::new(0, p, t)?)
}

/// Deterministic pseudo-random numbers in `[-1, 1)`.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// Triangles of an `nx x ny` cell grid over vertex ids `id(i, j)`, counter-clockwise, alternating diagonals.
fn grid_tris(nx: usize, ny: usize) -> Vec<[u32; 3]> {
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::with_capacity(nx * ny * 2);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, b, d]);
                t.push([b, c, d]);
            }
        }
    }
    t
}

/// The unit square in the z = 0 plane, `nx x ny` cells, interior vertices moved by up to `jitter` cells.
pub fn grid(nx: usize, ny: usize, jitter: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut rng = Lcg(7);
    let mut p = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let mut q = Vec2::new(i as f32 / nx as f32, j as f32 / ny as f32);
            if i > 0 && i < nx && j > 0 && j < ny {
                q += Vec2::new(rng.next() / nx as f32, rng.next() / ny as f32) * jitter;
            }
            p.push(q.extend(0.0));
        }
    }
    let t = grid_tris(nx, ny);
    let flat: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
    assert!(
        t.iter().all(|f| signed_area_2d(&flat, f) > 0.0),
        "grid folds"
    );
    (p, t)
}

/// A flat grid sheared by `s` (cell (1, 0), (s, 1)), split along the long diagonals: obtuse pairs.
pub fn sheared_grid(nx: usize, ny: usize, s: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut p = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            p.push(Vec3::new(i as f32 + s * j as f32, j as f32, 0.0) / nx as f32);
        }
    }
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (p, t)
}

/// Rings between radius `r0` and 1 around a centre (`r0 = 0`: a disk with a centre vertex), mapped by `f`.
fn polar(
    rings: usize,
    segs: usize,
    r0: f32,
    f: impl Fn(f32, f32) -> Vec3,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let with_centre = r0 == 0.0;
    let mut p = Vec::new();
    if with_centre {
        p.push(f(0.0, 0.0));
    }
    let base = p.len();
    let nrings = if with_centre { rings } else { rings + 1 };
    for k in 0..nrings {
        let r = if with_centre {
            (k + 1) as f32 / rings as f32
        } else {
            r0 + (1.0 - r0) * k as f32 / rings as f32
        };
        for s in 0..segs {
            p.push(f(r, TAU * s as f32 / segs as f32));
        }
    }
    let v = |k: usize, s: usize| (base + k * segs + s % segs) as u32;
    let mut t = Vec::new();
    if with_centre {
        for s in 0..segs {
            t.push([0, v(0, s), v(0, s + 1)]);
        }
    }
    for k in 0..nrings - 1 {
        for s in 0..segs {
            let (a, b, c, d) = (v(k, s), v(k, s + 1), v(k + 1, s), v(k + 1, s + 1));
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
    }
    (p, t)
}

/// A flat unit disk.
pub fn disk(rings: usize, segs: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    polar(rings, segs, 0.0, |r, a| {
        Vec3::new(r * a.cos(), r * a.sin(), 0.0)
    })
}

/// A flat annulus, radii 0.5 and 1.
pub fn annulus(rings: usize, segs: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    polar(rings, segs, 0.5, |r, a| {
        Vec3::new(r * a.cos(), r * a.sin(), 0.0)
    })
}

/// A spherical cap of the unit sphere up to polar angle `max_angle` (radians), facing outwards.
pub fn cap(rings: usize, segs: usize, max_angle: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    polar(rings, segs, 0.0, |r, a| {
        let phi = r * max_angle;
        Vec3::new(phi.sin() * a.cos(), phi.sin() * a.sin(), phi.cos())
    })
}

/// A quarter of the unit cylinder, height 1, `na x nz` cells along the rulings (exactly developable).
pub fn quarter_cylinder(na: usize, nz: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for j in 0..=nz {
        for i in 0..=na {
            let a = FRAC_PI_2 * i as f32 / na as f32;
            p.push(Vec3::new(a.cos(), a.sin(), j as f32 / nz as f32));
        }
    }
    (p, grid_tris(na, nz))
}

/// A closed torus, welded: `n` segments around its axis (radius 1), `m` around its tube (radius `r`), two
/// triangles per cell, outward winding.
pub fn torus(n: u32, m: u32, r: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for i in 0..n {
        let a = i as f32 / n as f32 * TAU;
        for j in 0..m {
            let b = j as f32 / m as f32 * TAU;
            let d = 1.0 + r * b.cos();
            p.push(Vec3::new(d * a.cos(), r * b.sin(), -d * a.sin()));
        }
    }
    let at = |i: u32, j: u32| (i % n) * m + j % m;
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..m {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (p, t)
}

/// The closed unit cube [0,1]³, two triangles per side, outward winding.
pub fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let p = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32))
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (p, t)
}

/// A regular-ish closed tetrahedron, outward winding.
pub fn tetrahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let p = vec![
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
        Vec3::new(-1.0, -1.0, 1.0),
    ];
    (p, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
}

/// Relative RMS residual of the best similarity (rotation, uniform scale, translation; no reflection)
/// taking `a` onto `b`.
pub fn procrustes_rms(a: &[Vec2], b: &[Vec2]) -> f64 {
    let n = a.len() as f64;
    let ca = a.iter().map(|p| p.as_dvec2()).sum::<DVec2>() / n;
    let cb = b.iter().map(|p| p.as_dvec2()).sum::<DVec2>() / n;
    let (mut num, mut den) = (DVec2::ZERO, 0.0);
    for (p, q) in a.iter().zip(b) {
        let (x, y) = (p.as_dvec2() - ca, q.as_dvec2() - cb);
        // conj(x) * y
        num += DVec2::new(x.x * y.x + x.y * y.y, x.x * y.y - x.y * y.x);
        den += x.length_squared();
    }
    let z = num / den;
    let (mut res, mut size) = (0.0, 0.0);
    for (p, q) in a.iter().zip(b) {
        let (x, y) = (p.as_dvec2() - ca, q.as_dvec2() - cb);
        let fit = DVec2::new(z.x * x.x - z.y * x.y, z.x * x.y + z.y * x.x);
        res += (fit - y).length_squared();
        size += y.length_squared();
    }
    (res / size).sqrt()
}

/// Per triangle, the singular values `(max, min)` of the map from its 3D frame to UV.
pub fn singular_values(p: &[Vec3], t: &[[u32; 3]], uv: &[Vec2]) -> Vec<(f64, f64)> {
    t.iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize].as_dvec3());
            let (x1, x2) = local_frame(a, b, c);
            let [u0, u1, u2] = f.map(|i| uv[i as usize].as_dvec2());
            let j = DMat2::from_cols(u1 - u0, u2 - u0) * DMat2::from_cols(x1, x2).inverse();
            let (m00, m10, m01, m11) = (j.x_axis.x, j.x_axis.y, j.y_axis.x, j.y_axis.y);
            let s = ((m00 + m11).powi(2) + (m10 - m01).powi(2)).sqrt();
            let d = ((m00 - m11).powi(2) + (m10 + m01).powi(2)).sqrt();
            ((s + d) / 2.0, ((s - d) / 2.0).abs())
        })
        .collect()
}
