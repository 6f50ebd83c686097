//! ABF++: angle-based flattening (Sheffer & de Sturler 2001) with the ABF++ solver (Sheffer, Lévy,
//! Mogilnitsky & Bogomyakov 2005), the classical baseline Blender uses by default.
//!
//! Unknowns: the UV angle `α` of every triangle corner. Targets `β`: the 3D angles, scaled around each interior
//! vertex so that they sum to 2π; weights `w = β⁻²`. Minimise `Σ w (α − β)²` subject to, per triangle, the
//! angle sum `π`; per interior vertex, the angle sum `2π` (planarity) and the wheel condition
//! `Π sin α_next = Π sin α_prev` (the edge lengths around the vertex close up). Newton's method on the
//! Lagrangian with the diagonal Hessian `2w`; ABF++ eliminates the angles and then the triangle multipliers
//! (whose blocks are diagonal), leaving one sparse symmetric system of size `2 ×` (interior vertices) per
//! step, solved by sparse Cholesky (sparse LU if that fails). The angles then define each triangle's shape,
//! and [`super::lscm`]'s least-squares conformal reconstruction (two pins) turns them into UVs.
//!
//! Angles are clamped to `[1°, 178°]` before and during the solve, as production implementations do, so that
//! sliver triangles cannot make `cot α` blow up. Charts where Newton does not converge within
//! [`MAX_ITERATIONS`] still give the reconstruction of the best iterate (lowest constraint residual).

use super::sparse::Triplet;
use glam::{DVec2, Vec2, Vec3};

use super::lscm::lscm_with;
use super::sparse::{solve, Factor};
use crate::charts::Patch;
use crate::Result;

/// Newton iterations at most.
pub const MAX_ITERATIONS: usize = 20;
/// Stop when the KKT residual (gradient of the Lagrangian and constraints, Euclidean norm) is below this.
const TOLERANCE: f64 = 1e-9;
const MIN_ANGLE: f64 = std::f64::consts::PI / 180.0;
const MAX_ANGLE: f64 = std::f64::consts::PI * 178.0 / 180.0;

/// ABF++ flattening of one chart; the same contract as [`super::lscm`] (one UV per vertex, v up, scale of
/// the pins, errors for charts that cannot be flattened).
pub fn abf(chart: &Patch) -> Result<Vec<Vec2>> {
    chart.require_flattenable()?;
    let positions = chart.positions();
    let alpha = solve_angles(chart);
    // each triangle's shape from its angles (law of sines), at the length of its first 3D edge
    let corners: Vec<[DVec2; 3]> = chart
        .proper()
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let a = [alpha[3 * f], alpha[3 * f + 1], alpha[3 * f + 2]];
            let l01 = positions[t[0] as usize]
                .as_dvec3()
                .distance(positions[t[1] as usize].as_dvec3())
                .max(1e-12);
            let l02 = l01 * a[1].sin() / a[2].sin();
            [
                DVec2::ZERO,
                DVec2::new(l01, 0.0),
                DVec2::new(a[0].cos(), a[0].sin()) * l02,
            ]
        })
        .collect();
    lscm_with(chart, Some(&corners))
}

/// The 3D angle at each corner, clamped.
fn corner_angles(positions: &[Vec3], tris: &[[u32; 3]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        let p = t.map(|i| positions[i as usize].as_dvec3());
        for k in 0..3 {
            let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            let ang = a.cross(b).length().atan2(a.dot(b));
            out.push(if ang.is_finite() { ang } else { MIN_ANGLE }.clamp(MIN_ANGLE, MAX_ANGLE));
        }
    }
    out
}

/// The ABF++ angles, 3 per proper triangle (corner `k` of triangle `f` at `3 f + k`).
fn solve_angles(chart: &Patch) -> Vec<f64> {
    use std::f64::consts::{PI, TAU};
    let (positions, tris, used) = (chart.positions(), chart.proper(), chart.used());
    let n = positions.len();
    let nt = tris.len();
    let phi = corner_angles(positions, tris);
    let mut on_boundary = vec![false; n];
    chart
        .loops()
        .iter()
        .flatten()
        .for_each(|&v| on_boundary[v as usize] = true);
    // interior vertices get rows 0..ni (planarity) and ni..2ni (wheel)
    let mut row = vec![u32::MAX; n];
    let mut ni = 0usize;
    for v in 0..n {
        if used[v] && !on_boundary[v] {
            row[v] = ni as u32;
            ni += 1;
        }
    }
    let vert = |i: usize| tris[i / 3][i % 3] as usize;
    // targets: interior angle sums scaled to 2π
    let mut sum = vec![0.0f64; n];
    for i in 0..3 * nt {
        sum[vert(i)] += phi[i];
    }
    let beta: Vec<f64> = (0..3 * nt)
        .map(|i| {
            let v = vert(i);
            if row[v] != u32::MAX && sum[v] > 0.0 {
                phi[i] * TAU / sum[v]
            } else {
                phi[i]
            }
        })
        .collect();
    let w: Vec<f64> = beta.iter().map(|b| 1.0 / (b * b)).collect();
    if ni == 0 {
        return beta; // no interior vertex: every triangle keeps its 3D shape
    }
    // corner i is "next" in the wheel of vertex vert(prev(i)) and "prev" in that of vert(next(i))
    let nxt = |i: usize| 3 * (i / 3) + (i % 3 + 1) % 3;
    let prv = |i: usize| 3 * (i / 3) + (i % 3 + 2) % 3;
    let mut alpha = beta.clone();
    let mut lam_tri = vec![0.0f64; nt];
    let mut lam = vec![0.0f64; 2 * ni]; // planarity, then wheel
    let mut best = (f64::INFINITY, alpha.clone());
    for _ in 0..MAX_ITERATIONS {
        // sine products per interior vertex
        let (mut p_next, mut p_prev) = (vec![1.0f64; ni], vec![1.0f64; ni]);
        for i in 0..3 * nt {
            let r = row[vert(i)];
            if r != u32::MAX {
                p_next[r as usize] *= alpha[nxt(i)].sin();
                p_prev[r as usize] *= alpha[prv(i)].sin();
            }
        }
        // J2 entries of corner j: (row, value)
        let j2 = |j: usize| -> [(u32, f64); 3] {
            let mut e = [(u32::MAX, 0.0); 3];
            let r = row[vert(j)];
            if r != u32::MAX {
                e[0] = (r, 1.0);
            }
            // j is "next" for the corner before it (its vertex's wheel), "prev" for the corner after it
            let rn = row[vert(prv(j))];
            if rn != u32::MAX {
                let cot = alpha[j].cos() / alpha[j].sin();
                e[1] = (ni as u32 + rn, p_next[rn as usize] * cot);
            }
            let rp = row[vert(nxt(j))];
            if rp != u32::MAX {
                let cot = alpha[j].cos() / alpha[j].sin();
                e[2] = (ni as u32 + rp, -p_prev[rp as usize] * cot);
            }
            e
        };
        // gradient of the Lagrangian and the constraints
        let mut b1 = vec![0.0f64; 3 * nt];
        for (j, b) in b1.iter_mut().enumerate() {
            let mut g = 2.0 * w[j] * (alpha[j] - beta[j]) + lam_tri[j / 3];
            for (r, val) in j2(j) {
                if r != u32::MAX {
                    g += lam[r as usize] * val;
                }
            }
            *b = -g;
        }
        let mut b2 = vec![0.0f64; 2 * ni];
        let mut b_tri = vec![0.0f64; nt];
        for f in 0..nt {
            b_tri[f] = -(alpha[3 * f] + alpha[3 * f + 1] + alpha[3 * f + 2] - PI);
        }
        let mut plan = vec![-TAU; ni];
        for i in 0..3 * nt {
            let r = row[vert(i)];
            if r != u32::MAX {
                plan[r as usize] += alpha[i];
            }
        }
        for r in 0..ni {
            b2[r] = -plan[r];
            b2[ni + r] = -(p_next[r] - p_prev[r]);
        }
        let residual = b1
            .iter()
            .chain(&b2)
            .chain(&b_tri)
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        let constraint = b2.iter().chain(&b_tri).map(|x| x * x).sum::<f64>();
        if constraint.is_finite() && constraint < best.0 {
            best = (constraint, alpha.clone());
        }
        if !residual.is_finite() || residual < TOLERANCE {
            break;
        }
        // ABF++ elimination: d = Λ⁻¹, s_t = Σ d over the triangle, Λ* = d - d dᵀ / s_t per triangle
        let d: Vec<f64> = w.iter().map(|w| 0.5 / w).collect();
        let mut trip: Vec<Triplet<f64>> = Vec::with_capacity(nt * 36);
        let mut rhs = b2.iter().map(|b| -b).collect::<Vec<f64>>();
        for f in 0..nt {
            let ids = [3 * f, 3 * f + 1, 3 * f + 2];
            let s: f64 = ids.iter().map(|&i| d[i]).sum();
            let db: f64 = ids.iter().map(|&i| d[i] * b1[i]).sum();
            let entries = ids.map(j2);
            for (a, &i) in ids.iter().enumerate() {
                let c_i = d[i] * b1[i] - d[i] * (db - b_tri[f]) / s;
                for &(r, val) in &entries[a] {
                    if r != u32::MAX {
                        rhs[r as usize] += val * c_i;
                    }
                }
                for (b, &j) in ids.iter().enumerate() {
                    let ls = if a == b { d[i] } else { 0.0 } - d[i] * d[j] / s;
                    for &(r1, v1) in &entries[a] {
                        if r1 == u32::MAX {
                            continue;
                        }
                        for &(r2, v2) in &entries[b] {
                            if r2 != u32::MAX && r1 >= r2 {
                                trip.push(Triplet::new(r1, r2, v1 * ls * v2));
                            }
                        }
                    }
                }
            }
        }
        let dl = match solve(2 * ni, &trip, &[rhs.clone()], Factor::Cholesky) {
            Ok(mut x) => x.remove(0),
            Err(_) => {
                // LU needs the full matrix: mirror the lower triangle
                let mut full = trip.clone();
                full.extend(
                    trip.iter()
                        .filter(|t| t.row != t.col)
                        .map(|t| Triplet::new(t.col, t.row, t.val)),
                );
                match solve(2 * ni, &full, &[rhs], Factor::Lu) {
                    Ok(mut x) => x.remove(0),
                    Err(_) => break,
                }
            }
        };
        // back-substitute: q = J2ᵀ δλ2, then the triangle multipliers, then the angles
        let mut next_alpha = alpha.clone();
        for f in 0..nt {
            let ids = [3 * f, 3 * f + 1, 3 * f + 2];
            let q = ids.map(|j| {
                j2(j)
                    .iter()
                    .filter(|e| e.0 != u32::MAX)
                    .map(|&(r, v)| v * dl[r as usize])
                    .sum::<f64>()
            });
            let s: f64 = ids.iter().map(|&i| d[i]).sum();
            let num: f64 = ids
                .iter()
                .enumerate()
                .map(|(a, &i)| d[i] * (b1[i] - q[a]))
                .sum::<f64>()
                - b_tri[f];
            let dl_tri = num / s;
            lam_tri[f] += dl_tri;
            for (a, &i) in ids.iter().enumerate() {
                next_alpha[i] =
                    (alpha[i] + d[i] * (b1[i] - dl_tri - q[a])).clamp(MIN_ANGLE, MAX_ANGLE);
            }
        }
        alpha = next_alpha;
        for (l, x) in lam.iter_mut().zip(&dl) {
            *l += x;
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::lscm;
    use crate::classic::testmesh::*;
    use crate::mesh::boundary_loops;

    #[test]
    fn a_flat_chart_keeps_its_angles_and_shape() {
        // a planar grid: the 3D angles already satisfy every constraint, so ABF++ reproduces it
        let (p, t) = grid(6, 5, 0.3);
        let uv = on(&p, &t, abf).unwrap();
        let ang = corner_angles(&p, &t);
        let flat: Vec<Vec3> = uv.iter().map(|q| Vec3::new(q.x, q.y, 0.0)).collect();
        let back = corner_angles(&flat, &t);
        for (a, b) in ang.iter().zip(&back) {
            assert!((a - b).abs() < 1e-4, "angle {a} became {b}");
        }
    }

    #[test]
    fn a_curved_chart_satisfies_the_constraints_and_does_not_flip() {
        let (p, t) = cap(8, 12, 1.2);
        let alpha = solve_angles(&Patch::new(0, &p, &t).unwrap());
        for f in 0..t.len() {
            let s = alpha[3 * f] + alpha[3 * f + 1] + alpha[3 * f + 2];
            assert!((s - std::f64::consts::PI).abs() < 1e-6, "triangle {f}: {s}");
        }
        // planarity at every interior vertex
        let loops = boundary_loops(&t, p.len()).unwrap();
        let mut sums = vec![0.0f64; p.len()];
        for (i, a) in alpha.iter().enumerate() {
            sums[t[i / 3][i % 3] as usize] += a;
        }
        for (v, s) in sums.iter().enumerate() {
            if !loops.iter().flatten().any(|&b| b as usize == v) {
                assert!((s - std::f64::consts::TAU).abs() < 1e-6, "vertex {v}: {s}");
            }
        }
        // the reconstruction keeps the solved angles better than LSCM keeps the 3D ones
        let uv = on(&p, &t, abf).unwrap();
        let flat = |uv: &[Vec2]| -> Vec<f64> {
            let q: Vec<Vec3> = uv.iter().map(|q| Vec3::new(q.x, q.y, 0.0)).collect();
            corner_angles(&q, &t)
        };
        let err = |got: &[f64]| -> f64 {
            got.iter()
                .zip(&alpha)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let l = on(&p, &t, lscm).unwrap();
        assert!(
            err(&flat(&uv)) < 0.5 * err(&flat(&l)),
            "{} vs lscm {}",
            err(&flat(&uv)),
            err(&flat(&l))
        );
        for tri in &t {
            let a = crate::mesh::signed_area_2d(&uv, tri);
            assert!(a > 0.0, "flipped triangle {tri:?}");
        }
    }
}
