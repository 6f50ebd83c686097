//! Fixed-boundary harmonic maps: the interior solver, and the disk baseline.
//!
//! Free vertex `i` satisfies `sum_j w_ij (x_i - x_j) = 0` over its neighbours, the fixed ones keep their UV.
//! - **Cotangent** weights `w_ij = (cot a_ij + cot b_ij) / 2` (the angles opposite edge ij, in 3D): the
//!   Dirichlet energy of the piecewise-linear map, a symmetric positive definite system (sparse Cholesky).
//!   Weights turn negative across edges whose opposite angles sum past 180 degrees (obtuse triangles), and then
//!   the map can fold.
//! - **Mean-value** weights (Floater 2003) `w_ij = (tan(g_ij/2) + tan(d_ij/2)) / |x_i - x_j|` (the angles at
//!   `i` beside edge ij, in 3D) are always positive, so with a convex fixed boundary the map is an embedding
//!   (Tutte, Floater); the system is not symmetric: BiCGSTAB preconditioned by the Cholesky factor of the
//!   symmetrised weights (a few steps to a relative residual of 1e-12), sparse LU if that does not converge.
//!
//! Both reproduce linear functions on a flat mesh, so a planar chart with its boundary fixed at its true
//! positions gets its interior back exactly. [`HarmonicWeights::Auto`] uses cotangent weights unless one of
//! them at a free vertex is negative (below `-1e-9`) or the Cholesky factorization fails, and mean-value
//! weights then; [`HarmonicMap::weights`] says which were used. Free vertices on a boundary (hole loops that
//! are not fixed) get the natural boundary condition of the same weights.

use super::sparse::Triplet;
use glam::{DVec2, Vec2, Vec3};

use super::sparse::{solve, solve_preconditioned, Factor};
use super::{index_degenerate, tri_geom, DEGENERATE_EDGE_WEIGHT};
use crate::charts::{check_finite, check_indices, Patch};
use crate::mesh::UnionFind;
use crate::{Error, Result};

/// Cotangent weights below this count as negative in [`HarmonicWeights::Auto`] (they are dimensionless).
const NEGATIVE_COT: f64 = -1e-9;

/// Which edge weights a harmonic solve uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HarmonicWeights {
    /// Cotangent weights when all of them at free vertices are non-negative and the solve succeeds, else
    /// mean-value weights.
    #[default]
    Auto,
    /// Cotangent weights (the discrete Dirichlet energy); may fold at obtuse triangles.
    Cotangent,
    /// Mean-value weights (Floater 2003): positive, an embedding for a convex fixed boundary.
    MeanValue,
}

/// The result of [`harmonic_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicMap {
    /// One UV per vertex of `positions` (v up).
    pub uv: Vec<Vec2>,
    /// The weights that were used: [`HarmonicWeights::Cotangent`] or [`HarmonicWeights::MeanValue`], never
    /// `Auto`.
    pub weights: HarmonicWeights,
}

/// Fixed-boundary harmonic map with [`HarmonicWeights::Auto`]: `fixed` vertices keep their UV, the free ones
/// are solved.
///
/// See [`harmonic_with`] for the rules and errors.
pub fn harmonic(positions: &[Vec3], tris: &[[u32; 3]], fixed: &[(u32, Vec2)]) -> Result<Vec<Vec2>> {
    harmonic_with(positions, tris, fixed, HarmonicWeights::Auto).map(|h| h.uv)
}

/// Fixed-boundary harmonic map with the chosen weights.
///
/// `fixed` lists `(vertex, uv)`; a vertex listed twice keeps the last entry. The mesh needs no particular
/// topology (it need not be a disk or manifold), but every used free vertex must be joined by edges to some
/// fixed vertex. Unused free vertices get the mean UV of the used ones. Errors: [`Error::Chart`] (chart id 0:
/// the mesh need not be a chart) for a non-finite position or fixed UV, an index out of range, no fixed
/// vertex, or a free vertex not connected to any fixed one; [`Error::Solver`] on numerical failure.
pub fn harmonic_with(
    positions: &[Vec3],
    tris: &[[u32; 3]],
    fixed: &[(u32, Vec2)],
    weights: HarmonicWeights,
) -> Result<HarmonicMap> {
    harmonic_for(0, positions, tris, fixed, weights)
}

/// [`harmonic_with`] on a mesh made from chart `chart` (the chart itself, or it with its holes closed): its
/// errors name that chart.
pub(crate) fn harmonic_for(
    chart: usize,
    positions: &[Vec3],
    tris: &[[u32; 3]],
    fixed: &[(u32, Vec2)],
    weights: HarmonicWeights,
) -> Result<HarmonicMap> {
    check_finite(chart, positions)?;
    let n = positions.len();
    check_indices(chart, n, tris)?;
    let mut fix: Vec<Option<DVec2>> = vec![None; n];
    for &(v, uv) in fixed {
        if v as usize >= n {
            return Err(Error::chart(
                chart,
                format!("fixed vertex {v} is past the {n} vertices"),
            ));
        }
        if !uv.is_finite() {
            return Err(Error::chart(
                chart,
                format!("fixed UV of vertex {v} is not finite"),
            ));
        }
        fix[v as usize] = Some(uv.as_dvec2());
    }
    if fixed.is_empty() {
        return Err(Error::chart(chart, "harmonic map without fixed vertices"));
    }
    let good: Vec<[u32; 3]> = tris
        .iter()
        .copied()
        .filter(|t| !index_degenerate(t))
        .collect();
    solve_fixed(chart, positions, &good, &fix, weights)
}

/// The longest boundary loop (by 3D length) on a circle by arc length, everything else harmonic.
///
/// The circle is centred at the origin, counter-clockwise (so the chart keeps its orientation), with the
/// radius that gives it the chart's 3D area. Other boundary loops are free. The chart must be one that
/// [`super::lscm`] takes (same errors). Weights as [`HarmonicWeights::Auto`]; with mean-value weights the
/// result is an embedding unless the outer loop's own vertices alone make a triangle.
pub fn harmonic_disk(chart: &Patch) -> Result<Vec<Vec2>> {
    chart.require_flattenable()?;
    let positions = chart.positions();
    let p = |v: u32| positions[v as usize].as_dvec3();
    let perimeter = |lp: &Vec<u32>| -> f64 {
        (0..lp.len())
            .map(|k| p(lp[k]).distance(p(lp[(k + 1) % lp.len()])))
            .sum()
    };
    let outer = chart
        .loops()
        .iter()
        .max_by(|a, b| perimeter(a).total_cmp(&perimeter(b)))
        .ok_or_else(|| chart.err("no boundary loop"))?;
    let total = perimeter(outer);
    let area = chart.area_3d();
    let radius = (area / std::f64::consts::PI).sqrt();
    let mut fix: Vec<Option<DVec2>> = vec![None; positions.len()];
    let mut s = 0.0f64;
    for (k, &v) in outer.iter().enumerate() {
        let frac = if total > 0.0 {
            s / total
        } else {
            k as f64 / outer.len() as f64
        };
        let a = frac * std::f64::consts::TAU;
        fix[v as usize] = Some(DVec2::new(a.cos(), a.sin()) * radius);
        s += p(v).distance(p(outer[(k + 1) % outer.len()]));
    }
    Ok(solve_fixed(
        chart.id(),
        positions,
        chart.proper(),
        &fix,
        HarmonicWeights::Auto,
    )?
    .uv)
}

/// Symmetric cotangent edge weights `(min, max, w)`, merged; degenerate triangles give the regulariser.
pub(super) fn cotangent_edges(positions: &[Vec3], tris: &[[u32; 3]]) -> Vec<(u32, u32, f64)> {
    let mut e: Vec<(u32, u32, f64)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        let g = tri_geom(positions, t);
        for k in 0..3 {
            let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let w = if g.degenerate {
                DEGENERATE_EDGE_WEIGHT
            } else {
                let (e1, e2) = (g.p[(k + 1) % 3] - g.p[k], g.p[(k + 2) % 3] - g.p[k]);
                0.5 * e1.dot(e2) / g.area2
            };
            e.push((i.min(j), i.max(j), w));
        }
    }
    merge(e)
}

/// Directed mean-value weights `(i, j, w_ij)`, merged, sorted by `i`.
fn mean_value_edges(positions: &[Vec3], tris: &[[u32; 3]]) -> Vec<(u32, u32, f64)> {
    let mut e: Vec<(u32, u32, f64)> = Vec::with_capacity(tris.len() * 6);
    let mut len_sum = 0.0f64;
    let mut len_cnt = 0usize;
    for t in tris {
        let g = tri_geom(positions, t);
        for k in 0..3 {
            let (a, b) = (g.p[(k + 1) % 3] - g.p[k], g.p[(k + 2) % 3] - g.p[k]);
            if !g.degenerate {
                let (la, lb) = (a.length(), b.length());
                let tan_half = g.area2 / (la * lb + a.dot(b));
                e.push((t[k], t[(k + 1) % 3], tan_half / la));
                e.push((t[k], t[(k + 2) % 3], tan_half / lb));
                len_sum += la;
                len_cnt += 1;
            }
        }
    }
    // Regulariser on degenerate triangles' edges, scaled like the weights (1 / length).
    let mean_len = if len_cnt > 0 {
        len_sum / len_cnt as f64
    } else {
        1.0
    };
    let w = DEGENERATE_EDGE_WEIGHT / mean_len.max(f64::MIN_POSITIVE);
    for t in tris {
        if tri_geom(positions, t).degenerate {
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                e.push((i, j, w));
                e.push((j, i, w));
            }
        }
    }
    merge(e)
}

fn merge(mut e: Vec<(u32, u32, f64)>) -> Vec<(u32, u32, f64)> {
    crate::sort::sort_by_key(&mut e, |x| (x.0, x.1));
    let mut out: Vec<(u32, u32, f64)> = Vec::with_capacity(e.len() / 2 + 1);
    for (i, j, w) in e {
        match out.last_mut() {
            Some(last) if (last.0, last.1) == (i, j) => last.2 += w,
            _ => out.push((i, j, w)),
        }
    }
    out
}

/// The shared solver: `fix[v]` = the fixed UV of `v`; `tris` without repeated indices.
fn solve_fixed(
    chart: usize,
    positions: &[Vec3],
    tris: &[[u32; 3]],
    fix: &[Option<DVec2>],
    weights: HarmonicWeights,
) -> Result<HarmonicMap> {
    let n = positions.len();
    let mut used = vec![false; n];
    tris.iter().flatten().for_each(|&v| used[v as usize] = true);
    let mut var = vec![u32::MAX; n];
    let mut nfree = 0u32;
    for v in 0..n {
        if used[v] && fix[v].is_none() {
            var[v] = nfree;
            nfree += 1;
        }
    }
    // every free vertex must reach a fixed one (nothing to check when all are fixed: small charts)
    if nfree > 0 {
        let mut dsu = UnionFind::new(n);
        for t in tris {
            for k in 0..3 {
                dsu.union(t[k], t[(k + 1) % 3]);
            }
        }
        let mut root_fixed = vec![false; n];
        for v in 0..n {
            if fix[v].is_some() {
                let r = dsu.find(v as u32);
                root_fixed[r as usize] = true;
            }
        }
        if let Some(v) =
            (0..n).find(|&v| var[v] != u32::MAX && !root_fixed[dsu.find(v as u32) as usize])
        {
            return Err(Error::chart(
                chart,
                format!("vertex {v} is not connected to any fixed vertex"),
            ));
        }
    }
    let x = if nfree == 0 {
        (
            vec![Vec::new(), Vec::new()],
            match weights {
                HarmonicWeights::MeanValue => HarmonicWeights::MeanValue,
                _ => HarmonicWeights::Cotangent,
            },
        )
    } else {
        let mv = |()| -> Result<_> {
            Ok((
                solve_mean_value(positions, tris, fix, &var, nfree)?,
                HarmonicWeights::MeanValue,
            ))
        };
        match weights {
            HarmonicWeights::MeanValue => mv(())?,
            HarmonicWeights::Cotangent => {
                let e = cotangent_edges(positions, tris);
                (
                    solve_cotangent(&e, fix, &var, nfree)?,
                    HarmonicWeights::Cotangent,
                )
            }
            HarmonicWeights::Auto => {
                let e = cotangent_edges(positions, tris);
                let negative = e.iter().any(|&(i, j, w)| {
                    w < NEGATIVE_COT && (var[i as usize] != u32::MAX || var[j as usize] != u32::MAX)
                });
                if negative {
                    mv(())?
                } else {
                    match solve_cotangent(&e, fix, &var, nfree) {
                        Ok(x) => (x, HarmonicWeights::Cotangent),
                        Err(_) => mv(())?,
                    }
                }
            }
        }
    };
    let (cols, used_weights) = x;
    let mut uv = vec![Vec2::ZERO; n];
    let mut known = vec![false; n];
    for v in 0..n {
        if let Some(f) = fix[v] {
            uv[v] = f.as_vec2();
            known[v] = true;
        } else if var[v] != u32::MAX {
            let k = var[v] as usize;
            uv[v] = DVec2::new(cols[0][k], cols[1][k]).as_vec2();
            known[v] = true;
        }
    }
    super::fill_unused(&mut uv, &known);
    if uv.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solver("harmonic: non-finite UV".into()));
    }
    Ok(HarmonicMap {
        uv,
        weights: used_weights,
    })
}

fn solve_cotangent(
    edges: &[(u32, u32, f64)],
    fix: &[Option<DVec2>],
    var: &[u32],
    nfree: u32,
) -> Result<Vec<Vec<f64>>> {
    let m = nfree as usize;
    let mut trip: Vec<Triplet<f64>> = Vec::with_capacity(edges.len() * 3);
    let mut bu = vec![0.0f64; m];
    let mut bv = vec![0.0f64; m];
    for &(i, j, w) in edges {
        let (vi, vj) = (var[i as usize], var[j as usize]);
        match (vi != u32::MAX, vj != u32::MAX) {
            (true, true) => {
                trip.push(Triplet::new(vi, vi, w));
                trip.push(Triplet::new(vj, vj, w));
                trip.push(Triplet::new(vi.max(vj), vi.min(vj), -w));
            }
            (true, false) | (false, true) => {
                let (f, other) = if vi != u32::MAX { (vi, j) } else { (vj, i) };
                trip.push(Triplet::new(f, f, w));
                if let Some(x) = fix[other as usize] {
                    bu[f as usize] += w * x.x;
                    bv[f as usize] += w * x.y;
                }
            }
            (false, false) => {}
        }
    }
    solve(m, &trip, &[bu, bv], Factor::Cholesky)
}

fn solve_mean_value(
    positions: &[Vec3],
    tris: &[[u32; 3]],
    fix: &[Option<DVec2>],
    var: &[u32],
    nfree: u32,
) -> Result<Vec<Vec<f64>>> {
    let edges = mean_value_edges(positions, tris);
    let m = nfree as usize;
    // Rows `sum_j w_ij (x_i - x_j) = 0` (not symmetric), and their symmetrised weights as preconditioner.
    let mut trip: Vec<Triplet<f64>> = Vec::with_capacity(edges.len() * 2);
    let mut sym: Vec<Triplet<f64>> = Vec::with_capacity(edges.len() * 3);
    let mut bu = vec![0.0f64; m];
    let mut bv = vec![0.0f64; m];
    for &(i, j, w) in &edges {
        if !(w >= 0.0) || !w.is_finite() {
            return Err(Error::Solver(format!(
                "mean-value weight of edge ({i}, {j}) is {w}"
            )));
        }
        let (vi, vj) = (var[i as usize], var[j as usize]);
        let half = 0.5 * w;
        if vi != u32::MAX {
            trip.push(Triplet::new(vi, vi, w));
            sym.push(Triplet::new(vi, vi, half));
            if vj != u32::MAX {
                trip.push(Triplet::new(vi, vj, -w));
            } else if let Some(x) = fix[j as usize] {
                bu[vi as usize] += w * x.x;
                bv[vi as usize] += w * x.y;
            }
        }
        if vj != u32::MAX {
            sym.push(Triplet::new(vj, vj, half));
        }
        if vi != u32::MAX && vj != u32::MAX {
            sym.push(Triplet::new(vi.max(vj), vi.min(vj), -half));
        }
    }
    solve_preconditioned(m, &trip, &sym, &[bu, bv])
}

#[cfg(test)]
mod tests {
    use super::super::testmesh::*;
    use super::*;
    use crate::mesh::{boundary_loops, signed_area_2d};

    fn boundary_fixed(p: &[Vec3], t: &[[u32; 3]]) -> Vec<(u32, Vec2)> {
        let loops = boundary_loops(t, p.len()).unwrap();
        loops
            .iter()
            .flatten()
            .map(|&v| (v, p[v as usize].truncate()))
            .collect()
    }

    #[test]
    fn flat_square_interior_is_reproduced_exactly() {
        let (p, t) = grid(10, 10, 0.3);
        let fixed = boundary_fixed(&p, &t);
        for w in [
            HarmonicWeights::Auto,
            HarmonicWeights::Cotangent,
            HarmonicWeights::MeanValue,
        ] {
            let h = harmonic_with(&p, &t, &fixed, w).unwrap();
            let err = p
                .iter()
                .zip(&h.uv)
                .map(|(a, b)| (a.truncate() - *b).length())
                .fold(0.0f32, f32::max);
            assert!(err < 1e-5, "{w:?}: max error {err}");
            assert_ne!(h.weights, HarmonicWeights::Auto);
        }
    }

    #[test]
    fn obtuse_mesh_falls_back_to_mean_value_without_flips() {
        // A sheared grid split along the long diagonals: angles of ~153 degrees face each other.
        let (p, t) = sheared_grid(8, 8, 2.0);
        let e = cotangent_edges(&p, &t);
        assert!(
            e.iter().any(|x| x.2 < -0.1),
            "the test mesh must have negative cotangent weights"
        );
        // Exact with its true boundary, and mean-value weights were chosen.
        let h = harmonic_with(&p, &t, &boundary_fixed(&p, &t), HarmonicWeights::Auto).unwrap();
        assert_eq!(h.weights, HarmonicWeights::MeanValue);
        for (a, b) in p.iter().zip(&h.uv) {
            assert!((a.truncate() - *b).length() < 1e-4);
        }
        // On a circle (convex), no triangle flips.
        let uv = on(&p, &t, harmonic_disk).unwrap();
        let worst = t
            .iter()
            .map(|f| signed_area_2d(&uv, f))
            .fold(f64::MAX, f64::min);
        assert!(worst > 0.0, "min signed area {worst}");
    }

    #[test]
    fn disk_map_of_a_cap_has_no_flips() {
        let (p, t) = cap(10, 24, 1.4);
        let uv = on(&p, &t, harmonic_disk).unwrap();
        assert!(t.iter().all(|f| signed_area_2d(&uv, f) > 0.0));
        // the outer loop is on the circle
        let loops = boundary_loops(&t, p.len()).unwrap();
        let r = uv[loops[0][0] as usize].length();
        for &v in &loops[0] {
            assert!((uv[v as usize].length() - r).abs() < 1e-4 * r);
        }
    }

    #[test]
    fn disk_with_a_hole_keeps_the_hole_free() {
        let (p, t) = annulus(4, 20);
        let uv = on(&p, &t, harmonic_disk).unwrap();
        assert!(uv.iter().all(|u| u.is_finite()));
        assert!(t.iter().all(|f| signed_area_2d(&uv, f) > 0.0));
    }

    #[test]
    fn fixed_input_errors() {
        let (p, t) = grid(4, 4, 0.0);
        assert!(harmonic(&p, &t, &[]).is_err());
        assert!(harmonic(&p, &t, &[(999, Vec2::ZERO)]).is_err());
        assert!(harmonic(&p, &t, &[(0, Vec2::NAN)]).is_err());
        // a second piece with no fixed vertex
        let mut p2 = p.clone();
        let base = p2.len() as u32;
        p2.extend([
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(5.0, 1.0, 0.0),
        ]);
        let mut t2 = t.clone();
        t2.push([base, base + 1, base + 2]);
        assert!(harmonic(&p2, &t2, &boundary_fixed(&p, &t)).is_err());
    }

    #[test]
    fn all_fixed_unused_and_degenerate_vertices() {
        let (mut p, mut t) = grid(5, 5, 0.2);
        let all: Vec<(u32, Vec2)> = (0..p.len() as u32)
            .map(|v| (v, Vec2::splat(v as f32)))
            .collect();
        let uv = harmonic(&p, &t, &all).unwrap();
        assert_eq!(uv[7], Vec2::splat(7.0));
        let fixed = boundary_fixed(&p, &t);
        // a zero-area triangle on a boundary edge with a new vertex at its midpoint, plus an unused vertex
        let m = p.len() as u32;
        p.push((p[0] + p[1]) * 0.5);
        t.push([m, 1, 0]);
        p.push(Vec3::splat(50.0));
        let uv = harmonic(&p, &t, &fixed).unwrap();
        assert!(uv.iter().all(|u| u.is_finite()));
        assert!((uv[m as usize] - (uv[0] + uv[1]) * 0.5).length() < 1e-4);
    }

    /// Timing of the interior re-solve on a ~10k-vertex grid (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn bench_harmonic_10k() {
        let cases = [
            ("regular grid", grid(100, 100, 0.0)),
            ("jittered grid", grid(100, 100, 0.2)),
            ("sheared grid", sheared_grid(100, 100, 2.0)),
        ];
        for (name, (p, t)) in &cases {
            let f = boundary_fixed(p, t);
            let runs = 5;
            let start = std::time::Instant::now();
            let mut w = HarmonicWeights::Auto;
            for _ in 0..runs {
                w = std::hint::black_box(harmonic_with(p, t, &f, HarmonicWeights::Auto).unwrap())
                    .weights;
            }
            let ms = start.elapsed().as_secs_f64() * 1e3 / runs as f64;
            println!(
                "harmonic ({name}, {w:?} weights): {} vertices: {ms:.1} ms",
                p.len()
            );
        }
    }
}
