//! Least-squares conformal map (Lévy, Petitjean, Ray, Maillot 2002) with a free boundary.
//!
//! Per triangle, written in its own orthonormal frame ([`crate::mesh::local_frame`]) as complex corners
//! `p_0, p_1, p_2`, the conformal residual of UVs `U_j = u_j + i v_j` is `sum_j W_j U_j / sqrt(2A)` with
//! `W_j = p_{j+2} - p_{j+1}`; it vanishes exactly for orientation-preserving similarities. Two boundary
//! vertices (the pair farthest apart in 3D) are pinned at `(0, 0)` and `(d, 0)`, `d` their 3D distance, and
//! the least-squares problem is solved by its normal equations in complex form: `H U = -H_pinned U_pinned`
//! with the Hermitian positive definite `H_jk = sum_t conj(W_j) W_k / (2A)`, one complex unknown per free
//! vertex, by the sparse Cholesky of `classic/sparse.rs`. (This is the real 2n x 2n normal system written with complex numbers;
//! it has a quarter of the entries and factors about twice as fast.)

use glam::{DVec2, Vec2, Vec3};

use super::sparse::{solve_hermitian, Triplet, C64};
use super::{fill_unused, tri_geom, DEGENERATE_EDGE_WEIGHT};
use crate::charts::Patch;
use crate::mesh::local_frame;
use crate::{Error, Result};

/// Exact farthest pair up to this many boundary vertices; beyond, three rounds of the double sweep.
const EXACT_PIN_LIMIT: usize = 1500;

/// Least-squares conformal map of one chart, free boundary, two pins.
///
/// Returns one UV per vertex of the patch, v up, oriented so most triangles have positive signed area (the
/// result is reflected if needed). The scale is that of the pins (their UV distance equals their 3D distance)
/// but is not area-preserving: follow with [`super::scale_to_area`]. Errors: [`Error::Chart`] with the
/// patch's id when a position is not finite or the chart is closed, not edge-connected, or has zero area (the
/// checks of [`Patch::new`]); [`Error::Solver`] on numerical failure. Degenerate triangles and unused vertices
/// are handled as the [module docs](super) describe.
pub fn lscm(chart: &Patch) -> Result<Vec<Vec2>> {
    lscm_with(chart, None)
}

/// [`lscm`] with each triangle's target shape given as 2D corners (`corners[f]` for the `f`-th proper
/// triangle, [`Patch::proper`]) instead of its 3D shape: ABF++ reconstructs its UVs this way.
pub(super) fn lscm_with(chart: &Patch, corners: Option<&[[DVec2; 3]]>) -> Result<Vec<Vec2>> {
    chart.require_flattenable()?;
    let positions = chart.positions();
    if corners.is_some_and(|c| c.len() != chart.proper().len()) {
        return Err(Error::Internal(
            "lscm: one corner triple per triangle".into(),
        ));
    }
    let n = positions.len();
    let mut boundary: Vec<u32> = chart.loops().iter().flatten().copied().collect();
    crate::sort::sort(&mut boundary);
    boundary.dedup();
    let (pa, pb) = farthest_pair(positions, &boundary)
        .ok_or_else(|| Error::Internal("lscm: a boundary with fewer than two vertices".into()))?;
    let d = positions[pa as usize]
        .as_dvec3()
        .distance(positions[pb as usize].as_dvec3());
    let d = if d > 0.0 && d.is_finite() { d } else { 1.0 };
    let mut pinned: Vec<Option<DVec2>> = vec![None; n];
    pinned[pa as usize] = Some(DVec2::ZERO);
    pinned[pb as usize] = Some(DVec2::new(d, 0.0));

    // Free-vertex numbering (used, not pinned).
    let mut var = vec![u32::MAX; n];
    let mut nfree = 0u32;
    for v in 0..n {
        if chart.used()[v] && pinned[v].is_none() {
            var[v] = nfree;
            nfree += 1;
        }
    }
    // Complex Hermitian normal equations: H_jk = conj(W_j) W_k / (2A) per triangle, lower triangle only.
    let m = nfree as usize;
    let mut trip: Vec<Triplet<C64>> = Vec::with_capacity(chart.proper().len() * 6);
    let mut rhs = vec![C64::new(0.0, 0.0); m];
    let pin = |v: u32| pinned[v as usize].map(|p| C64::new(p.x, p.y));
    for (f, t) in chart.proper().iter().enumerate() {
        let g = tri_geom(positions, t);
        let mut h = [[C64::new(0.0, 0.0); 3]; 3];
        // the triangle's target shape in 2D and twice its area: prescribed, or its own 3D shape
        let shape = match corners {
            Some(c) => {
                let p = c[f];
                Some((p, (p[1] - p[0]).perp_dot(p[2] - p[0]).abs().max(1e-300)))
            }
            None if g.degenerate => None,
            None => {
                let (b, c) = local_frame(g.p[0], g.p[1], g.p[2]);
                Some(([DVec2::ZERO, b, c], g.area2))
            }
        };
        if let Some((p, area2)) = shape {
            let s = 1.0 / area2.sqrt();
            let w: [C64; 3] = std::array::from_fn(|j| {
                let d = (p[(j + 2) % 3] - p[(j + 1) % 3]) * s;
                C64::new(d.x, d.y)
            });
            for j in 0..3 {
                for k in 0..3 {
                    h[j][k] = w[j].conj() * w[k];
                }
            }
        } else {
            // Uniform regulariser on the triangle's edges.
            let w = C64::new(DEGENERATE_EDGE_WEIGHT, 0.0);
            for (a, b) in [(0usize, 1usize), (1, 2), (2, 0)] {
                h[a][a] += w;
                h[b][b] += w;
                h[a][b] -= w;
                h[b][a] -= w;
            }
        }
        for j in 0..3 {
            let vj = var[t[j] as usize];
            if vj == u32::MAX {
                continue;
            }
            for k in 0..3 {
                let vk = var[t[k] as usize];
                if vk != u32::MAX {
                    if vj >= vk {
                        trip.push(Triplet::new(vj, vk, h[j][k]));
                    }
                } else if let Some(z) = pin(t[k]) {
                    rhs[vj as usize] -= h[j][k] * z;
                }
            }
        }
    }
    let x = solve_hermitian(m, &trip, &rhs)?;
    let mut uv = vec![Vec2::ZERO; n];
    for v in 0..n {
        if let Some(p) = pinned[v] {
            uv[v] = p.as_vec2();
        } else if var[v] != u32::MAX {
            let z = x[var[v] as usize];
            uv[v] = DVec2::new(z.re, z.im).as_vec2();
        }
    }
    orient_positive(&mut uv, chart.proper());
    fill_unused(&mut uv, chart.used());
    if uv.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solver("lscm: non-finite UV".into()));
    }
    Ok(uv)
}

/// One straight run of a boundary for [`lscm_straight`]: its vertices lie on one line parallel to an axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StraightRun {
    /// The run's vertices (chart-local ids), in boundary order.
    pub vertices: Vec<u32>,
    /// 0: the run is horizontal (its vertices share v); 1: vertical (they share u).
    pub axis: usize,
}

/// LSCM with straight axis-parallel runs as exact linear constraints.
///
/// Each run ties one coordinate of its vertices into one unknown (v for a horizontal run, u for a vertical
/// one); the conformal energy of [`lscm`] is then minimised in real form (two residual rows per triangle) over
/// the remaining unknowns, by the normal equations and the sparse Cholesky of `classic/sparse.rs`. `init` (a layout of the chart
/// in the frame the runs are meant in, e.g. LSCM aligned to its minimum-area box, at 3D scale) fixes the
/// similarity the energy leaves free: one boundary vertex keeps its position, and the boundary vertex
/// farthest from it keeps the coordinate along which they lie farther apart (taken on a coordinate that is
/// not tied to the first vertex's). The runs fix the rotation. The result is in that frame at about that
/// scale; it can fold or cross itself where the runs ask for the impossible, so check it
/// ([`crate::post::check`]).
///
/// Errors: as [`lscm`]; [`Error::Internal`] when `init` does not have one UV per vertex or a run names a
/// vertex out of range or an axis other than 0 and 1.
pub fn lscm_straight(chart: &Patch, init: &[Vec2], runs: &[StraightRun]) -> Result<Vec<Vec2>> {
    chart.require_flattenable()?;
    let positions = chart.positions();
    let n = positions.len();
    if init.len() != n {
        return Err(Error::Internal(
            "lscm_straight: one initial UV per vertex".into(),
        ));
    }
    if runs
        .iter()
        .any(|r| r.axis > 1 || r.vertices.iter().any(|&v| v as usize >= n))
    {
        return Err(Error::Internal("lscm_straight: a run out of range".into()));
    }
    // coordinate 2v is u of v, 2v + 1 its v; runs tie coordinates into classes
    let mut uf = crate::mesh::UnionFind::new(2 * n);
    for r in runs {
        let off = 1 - r.axis as u32;
        for w in r.vertices.windows(2) {
            uf.union(2 * w[0] + off, 2 * w[1] + off);
        }
    }
    let class: Vec<u32> = (0..2 * n as u32).map(|c| uf.find(c)).collect();
    // pins: a boundary vertex, and the boundary vertex farthest from it in the initial layout
    let mut boundary: Vec<u32> = chart.loops().iter().flatten().copied().collect();
    crate::sort::sort(&mut boundary);
    boundary.dedup();
    let Some(&pa) = boundary.first() else {
        return Err(Error::Internal("lscm_straight: no boundary".into()));
    };
    let at = |v: u32| init[v as usize].as_dvec2();
    let pb = boundary
        .iter()
        .copied()
        .max_by(|&x, &y| {
            at(pa)
                .distance_squared(at(x))
                .total_cmp(&at(pa).distance_squared(at(y)))
        })
        .unwrap_or(pa);
    // per class: its pinned value (NaN: free)
    let mut pinned = vec![f64::NAN; 2 * n];
    pinned[class[2 * pa as usize] as usize] = at(pa).x;
    pinned[class[2 * pa as usize + 1] as usize] = at(pa).y;
    let d = at(pb) - at(pa);
    let order = if d.x.abs() >= d.y.abs() {
        [0usize, 1]
    } else {
        [1, 0]
    };
    let mut pins = 2;
    for k in order {
        let c = class[2 * pb as usize + k] as usize;
        if pinned[c].is_nan() && d[k].abs() > 0.0 {
            pinned[c] = at(pb)[k];
            pins += 1;
            break;
        }
    }
    if pins < 3 {
        return Err(Error::Solver(
            "lscm_straight: the runs leave no second coordinate to fix the scale".into(),
        ));
    }
    // unknowns: the free classes of used vertices (per class its unknown, u32::MAX: none)
    let mut var = vec![u32::MAX; 2 * n];
    let mut m = 0usize;
    for v in 0..n {
        if chart.used()[v] {
            for k in 0..2 {
                let c = class[2 * v + k] as usize;
                if pinned[c].is_nan() && var[c] == u32::MAX {
                    var[c] = m as u32;
                    m += 1;
                }
            }
        }
    }
    // per triangle, the normal matrix of its two residual rows over its six coordinates (u_j at 2j, v_j at
    // 2j + 1), added into the classes' system (lower triangle; pinned classes go to the right-hand side)
    let mut trip: Vec<Triplet<f64>> = Vec::with_capacity(chart.proper().len() * 21);
    let mut rhs = vec![0f64; m];
    for t in chart.proper() {
        let g = tri_geom(positions, t);
        let mut h = [[0f64; 6]; 6];
        if g.degenerate {
            // a uniform regulariser on the edges, on u and v alike
            for (a, b) in [(0usize, 1usize), (1, 2), (2, 0)] {
                for k in 0..2 {
                    let (i, j) = (2 * a + k, 2 * b + k);
                    h[i][i] += DEGENERATE_EDGE_WEIGHT;
                    h[j][j] += DEGENERATE_EDGE_WEIGHT;
                    h[i][j] -= DEGENERATE_EDGE_WEIGHT;
                    h[j][i] -= DEGENERATE_EDGE_WEIGHT;
                }
            }
        } else {
            let (b, c) = local_frame(g.p[0], g.p[1], g.p[2]);
            let p = [DVec2::ZERO, b, c];
            let s = 1.0 / g.area2.sqrt();
            let w: [DVec2; 3] = std::array::from_fn(|j| (p[(j + 2) % 3] - p[(j + 1) % 3]) * s);
            // the residual sum_j w_j (u_j + i v_j) has real part sum (x u - y v) and imaginary part
            // sum (y u + x v); the sum of their squares is, per vertex pair, the block [[a, -b], [b, a]] of
            // conj(w_j) w_k = a + i b
            for j in 0..3 {
                for k in 0..3 {
                    let a = w[j].x * w[k].x + w[j].y * w[k].y;
                    let b = w[j].x * w[k].y - w[j].y * w[k].x;
                    h[2 * j][2 * k] = a;
                    h[2 * j][2 * k + 1] = -b;
                    h[2 * j + 1][2 * k] = b;
                    h[2 * j + 1][2 * k + 1] = a;
                }
            }
        }
        let cls: [usize; 6] =
            std::array::from_fn(|l| class[2 * t[l / 2] as usize + l % 2] as usize);
        for l in 0..6 {
            let i = var[cls[l]];
            if i == u32::MAX {
                continue;
            }
            for (k, &ck) in cls.iter().enumerate() {
                match var[ck] {
                    u32::MAX => rhs[i as usize] -= h[l][k] * pinned[ck],
                    j if i >= j => trip.push(Triplet::new(i, j, h[l][k])),
                    _ => {}
                }
            }
        }
    }
    let x = super::sparse::solve(m, &trip, &[rhs], super::sparse::Factor::Cholesky)?;
    let value = |c: u32| match var[c as usize] {
        u32::MAX if pinned[c as usize].is_finite() => pinned[c as usize],
        u32::MAX => 0.0,
        i => x[0][i as usize],
    };
    let mut uv = vec![Vec2::ZERO; n];
    for v in 0..n {
        if chart.used()[v] {
            uv[v] = DVec2::new(value(class[2 * v]), value(class[2 * v + 1])).as_vec2();
        }
    }
    fill_unused(&mut uv, chart.used());
    if uv.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solver("lscm_straight: non-finite UV".into()));
    }
    Ok(uv)
}

/// Reflect `u -> -u` when more triangles have negative than positive signed area (ties: by total area).
pub(super) fn orient_positive(uv: &mut [Vec2], tris: &[[u32; 3]]) {
    let (mut pos, mut neg, mut total) = (0usize, 0usize, 0.0f64);
    for t in tris {
        let a = crate::mesh::signed_area_2d(uv, t);
        total += a;
        if a > 0.0 {
            pos += 1;
        } else if a < 0.0 {
            neg += 1;
        }
    }
    if neg > pos || (neg == pos && total < 0.0) {
        for p in uv.iter_mut() {
            p.x = -p.x;
        }
    }
}

/// The two of `verts` farthest apart in 3D (exact for small sets, iterated double sweep for large ones).
fn farthest_pair(positions: &[Vec3], verts: &[u32]) -> Option<(u32, u32)> {
    if verts.len() < 2 {
        return None;
    }
    let p = |v: u32| positions[v as usize].as_dvec3();
    if verts.len() <= EXACT_PIN_LIMIT {
        let mut best = (verts[0], verts[1], -1.0f64);
        for (i, &a) in verts.iter().enumerate() {
            for &b in &verts[i + 1..] {
                let d = p(a).distance_squared(p(b));
                if d > best.2 {
                    best = (a, b, d);
                }
            }
        }
        return Some((best.0, best.1));
    }
    let farthest = |from: u32| {
        verts
            .iter()
            .copied()
            .filter(|&v| v != from)
            .max_by(|&x, &y| {
                p(from)
                    .distance_squared(p(x))
                    .total_cmp(&p(from).distance_squared(p(y)))
            })
            .unwrap_or(from)
    };
    let (mut a, mut b) = (verts[0], farthest(verts[0]));
    for _ in 0..3 {
        let c = farthest(b);
        if p(b).distance_squared(p(c)) <= p(a).distance_squared(p(b)) {
            break;
        }
        a = b;
        b = c;
    }
    Some((a.min(b), a.max(b)))
}

#[cfg(test)]
mod tests {
    /// A saddle over an `n x n` grid (LSCM bends its sides) and its four sides as runs.
    fn saddle(n: usize) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<StraightRun>) {
        let (mut p, t) = super::super::testmesh::grid(n, n, 0.0);
        for q in &mut p {
            q.z = 0.6 * ((q.x - 0.5).powi(2) - (q.y - 0.5).powi(2));
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let runs = vec![
            StraightRun {
                vertices: (0..=n).map(|i| id(i, 0)).collect(),
                axis: 0,
            },
            StraightRun {
                vertices: (0..=n).map(|j| id(n, j)).collect(),
                axis: 1,
            },
            StraightRun {
                vertices: (0..=n).rev().map(|i| id(i, n)).collect(),
                axis: 0,
            },
            StraightRun {
                vertices: (0..=n).rev().map(|j| id(0, j)).collect(),
                axis: 1,
            },
        ];
        (p, t, runs)
    }

    #[test]
    fn straight_runs_come_out_exactly_straight_and_the_rest_stays_conformal() {
        let (p, t, runs) = saddle(8);
        let chart = Patch::new(0, &p, &t).unwrap();
        let mut init = lscm(&chart).unwrap();
        crate::classic::align_to_axes(&mut init);
        // LSCM alone bends the sides of the saddle
        let bent = runs[0]
            .vertices
            .iter()
            .any(|&v| init[v as usize].y != init[runs[0].vertices[0] as usize].y);
        assert!(bent);
        let uv = lscm_straight(&chart, &init, &runs).unwrap();
        for r in &runs {
            let c = |v: u32| uv[v as usize][1 - r.axis];
            assert!(
                r.vertices.iter().all(|&v| c(v) == c(r.vertices[0])),
                "run {r:?}"
            );
        }
        let v = crate::post::check(&chart, &uv).unwrap();
        assert!(v.is_valid(), "{v:?}");
        // a rectangle, and still close to conformal inside
        let m = crate::metrics::evaluate(&p, &t, &uv, &t);
        assert!(m.pack > 0.999, "pack {}", m.pack);
        assert!(m.e_conf < 1.2, "E_conf {}", m.e_conf);
        // two opposite sides only: those two straight, the others free
        let two = [runs[0].clone(), runs[2].clone()];
        let uv2 = lscm_straight(&chart, &init, &two).unwrap();
        assert!(crate::post::check(&chart, &uv2).unwrap().is_valid());
        let side = |uv: &[Vec2], r: &StraightRun| {
            r.vertices
                .iter()
                .map(|&v| uv[v as usize].x)
                .fold(f32::NAN, f32::max)
        };
        let xs: Vec<f32> = runs[1]
            .vertices
            .iter()
            .map(|&v| uv2[v as usize].x)
            .collect();
        assert!(xs.iter().any(|&x| x != xs[0]), "the free side stays free");
        assert!(side(&uv2, &runs[0]).is_finite());
        // no runs: LSCM's own layout, up to the pins
        let free = lscm_straight(&chart, &init, &[]).unwrap();
        assert!(super::super::testmesh::procrustes_rms(&free, &init) < 1e-3);
    }

    #[test]
    fn straight_runs_reject_bad_input() {
        let (p, t, runs) = saddle(3);
        let chart = Patch::new(0, &p, &t).unwrap();
        let init = lscm(&chart).unwrap();
        assert!(lscm_straight(&chart, &init[1..], &runs).is_err());
        let far = StraightRun {
            vertices: vec![0, 99],
            axis: 0,
        };
        assert!(lscm_straight(&chart, &init, &[far]).is_err());
        let diagonal = StraightRun {
            vertices: vec![0, 1],
            axis: 2,
        };
        assert!(lscm_straight(&chart, &init, &[diagonal]).is_err());
        // every boundary vertex on one horizontal line: no second coordinate to fix the scale
        let all: Vec<u32> = chart.loops()[0].clone();
        let flat = StraightRun {
            vertices: all.clone(),
            axis: 0,
        };
        let tall = StraightRun {
            vertices: all,
            axis: 1,
        };
        assert!(lscm_straight(&chart, &init, &[flat, tall]).is_err());
    }

    use super::super::testmesh::*;
    use super::*;
    use crate::mesh::signed_area_2d;

    /// Rotate a flat mesh into a general 3D pose.
    fn pose(p: &[Vec3]) -> Vec<Vec3> {
        let rot = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.4, 1.2, -0.5);
        p.iter()
            .map(|q| rot * *q + Vec3::new(0.5, -2.0, 1.0))
            .collect()
    }

    #[test]
    fn flat_grid_is_reproduced_up_to_similarity() {
        let (p, t) = grid(9, 7, 0.3);
        let uv = on(&pose(&p), &t, lscm).unwrap();
        let truth: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let err = procrustes_rms(&uv, &truth);
        assert!(err < 1e-6, "relative RMS {err}");
        assert!(t.iter().all(|f| signed_area_2d(&uv, f) > 0.0));
    }

    #[test]
    fn flat_disk_is_reproduced_up_to_similarity() {
        let (p, t) = disk(6, 16);
        let uv = on(&pose(&p), &t, lscm).unwrap();
        let truth: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        assert!(procrustes_rms(&uv, &truth) < 1e-6);
    }

    #[test]
    fn mirrored_winding_still_gives_positive_orientation() {
        let (p, t) = grid(5, 5, 0.2);
        let flipped: Vec<[u32; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
        let uv = on(&p, &flipped, lscm).unwrap();
        assert!(flipped.iter().all(|f| signed_area_2d(&uv, f) > 0.0));
    }

    #[test]
    fn developable_cylinder_is_isometric_up_to_scale() {
        let (p, t) = quarter_cylinder(12, 5);
        let uv = on(&p, &t, lscm).unwrap();
        let sv = singular_values(&p, &t, &uv);
        let scale = sv[0].0;
        for &(s1, s2) in &sv {
            assert!((s1 / s2 - 1.0).abs() < 1e-5, "conformal {s1} {s2}");
            assert!((s1 / scale - 1.0).abs() < 1e-5, "isometric {s1} vs {scale}");
        }
    }

    #[test]
    fn curved_cap_has_no_flips_and_low_distortion() {
        let (p, t) = cap(8, 20, 1.2);
        let uv = on(&p, &t, lscm).unwrap();
        assert!(t.iter().all(|f| signed_area_2d(&uv, f) > 0.0));
        let sv = singular_values(&p, &t, &uv);
        let worst = sv.iter().map(|(a, b)| a / b).fold(1.0, f64::max);
        assert!(worst < 1.5, "conformal distortion {worst}");
    }

    #[test]
    fn degenerate_triangles_and_unused_vertices_are_handled() {
        let (mut p, mut t) = grid(6, 6, 0.25);
        // A zero-area triangle on the boundary edge (0, 1) with a new vertex m at its midpoint: m is touched
        // by that triangle only.
        let m = p.len() as u32;
        p.push((p[0] + p[1]) * 0.5);
        t.push([m, 1, 0]);
        // An index-degenerate triangle and an unused vertex.
        t.push([3, 3, 4]);
        p.push(Vec3::new(100.0, 100.0, 100.0));
        let uv = on(&p, &t, lscm).unwrap();
        assert!(uv.iter().all(|u| u.is_finite()));
        let mid = (uv[0] + uv[1]) * 0.5;
        assert!((uv[m as usize] - mid).length() < 1e-5 * (uv[0] - uv[1]).length());
        let n = m as usize;
        let truth: Vec<Vec2> = p[..n].iter().map(|q| q.truncate()).collect();
        assert!(procrustes_rms(&uv[..n], &truth) < 1e-5);
        // the unused vertex lies inside the chart's bounding box
        let (lo, hi) = uv[..n]
            .iter()
            .fold((Vec2::MAX, Vec2::MIN), |(l, h), u| (l.min(*u), h.max(*u)));
        let u = uv[n + 1];
        assert!(u.cmpge(lo).all() && u.cmple(hi).all());
    }

    #[test]
    fn a_single_triangle_is_flattened_exactly() {
        let p = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let uv = on(&p, &[[0, 1, 2]], lscm).unwrap();
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let l3 = p[i].distance(p[j]);
            assert!((uv[i].distance(uv[j]) - l3).abs() < 1e-5);
        }
        assert!(signed_area_2d(&uv, &[0, 1, 2]) > 0.0);
    }

    #[test]
    fn farthest_pair_sweep_agrees_on_a_circle() {
        let p: Vec<Vec3> = (0..4000)
            .map(|i| {
                let a = i as f32 / 4000.0 * std::f32::consts::TAU;
                Vec3::new(a.cos() * 2.0, a.sin(), 0.0)
            })
            .collect();
        let v: Vec<u32> = (0..4000).collect();
        let (a, b) = farthest_pair(&p, &v).unwrap();
        assert!((p[a as usize].distance(p[b as usize]) - 4.0).abs() < 1e-3);
    }

    /// Median-free timing of LSCM on a ~10k-vertex grid chart (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn bench_lscm_10k() {
        let (p, t) = grid(100, 100, 0.2);
        let p = pose(&p);
        let _ = on(&p, &t, lscm).unwrap();
        let runs = 5;
        let start = std::time::Instant::now();
        for _ in 0..runs {
            std::hint::black_box(on(&p, &t, lscm).unwrap());
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / runs as f64;
        println!(
            "lscm: {} vertices, {} triangles: {ms:.1} ms",
            p.len(),
            t.len()
        );
    }
}
