//! Classical flatteners for one chart: the baselines, the prior for the learned model, and the interior solver.
//!
//! The flatteners take one chart as a [`Patch`] (chart-local indexing: its vertices, model units, and its
//! triangles, counter-clockwise seen from the front), checked once by [`Patch::new`]: one edge-connected
//! manifold piece with at least one boundary loop (a disk, or a disk with holes) and positive area. UVs are
//! returned per vertex of the patch, v up: a triangle with the orientation of its 3D winding has positive
//! signed UV area. The helpers that must take any input ([`planar_projection`], [`scale_to_area`], the
//! fixed-boundary [`harmonic`] solve, which needs no particular topology) take slices.
//!
//! | what | item | how |
//! |---|---|---|
//! | free-boundary conformal map | [`lscm`] | Lévy et al. 2002, two pins, normal equations + sparse Cholesky (`lscm.rs`) |
//! | conformal map with straight runs | [`lscm_straight`] | LSCM in real form, axis-parallel boundary runs tied as exact linear constraints ([`StraightRun`]) |
//! | angle-based flattening | [`abf`] | ABF++ (Sheffer et al. 2005): Newton on the angles, reduced system, LSCM reconstruction (`abf.rs`) |
//! | fixed-boundary harmonic map | [`harmonic`], [`harmonic_with`] | cotangent weights, mean-value fallback (Floater 2003) |
//! | disk baseline | [`harmonic_disk`] | longest loop on a circle by arc length, interior harmonic |
//! | axis alignment | [`align_to_axes`], [`min_area_rect_angle`] | rotating calipers on the convex hull (`align.rs`) |
//! | fallback for any input | [`planar_projection`] | onto the plane of the area-weighted normal (PCA when it cancels) |
//! | scale | [`scale_to_area`] | total UV area = total 3D area |
//!
//! Errors: a chart that cannot be flattened (non-finite position, index out of range, closed, non-manifold,
//! disconnected, zero area) gives [`Error::Chart`] with the patch's id (from [`Patch::new`], or from the
//! flattener for a patch of [`Patch::surface`]); a numerical failure gives [`Error::Solver`]. The slice
//! functions know no chart: their `Error::Chart::chart` is `0`.
//!
//! Degenerate triangles (zero or near-zero area, see [`DEGENERATE_REL`]) contribute nothing to the energies. So
//! that the systems stay non-singular, the edges of degenerate triangles carry a tiny uniform (graph-Laplacian)
//! weight: a vertex touched only by degenerate triangles lands at the mean of its neighbours, and pieces that
//! only degenerate triangles join are held together. Vertices that no triangle uses get the mean UV of the
//! used vertices (inside the chart's convex hull, so they never change its bounding box).

// `!(x > 0.0)` is how the code says "not positive, or NaN"; index loops mirror the formulas.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

mod abf;
mod align;
mod harmonic;
mod lscm;
mod sparse;

#[cfg(test)]
pub(crate) mod testmesh;

use glam::{DMat3, DVec2, DVec3, Vec2, Vec3};

use crate::mesh::{repeats_vertex as index_degenerate, tri_area_3d};
#[cfg(doc)]
use crate::{charts::Patch, Error};

pub use abf::abf;
pub use align::{align_to_axes, min_area_rect_angle};
pub(crate) use harmonic::harmonic_for;
pub use harmonic::{harmonic, harmonic_disk, harmonic_with, HarmonicMap, HarmonicWeights};
pub use lscm::{lscm, lscm_straight, StraightRun};

/// A triangle is degenerate when twice its area is at most `DEGENERATE_REL` times its longest edge squared
/// (all angles below ~1e-8 rad or within it of 180 degrees, beneath f32 position noise). Degenerate triangles
/// contribute nothing to the LSCM and harmonic energies.
pub const DEGENERATE_REL: f64 = 1e-8;

/// Weight of the uniform regulariser on the edges of degenerate triangles (the energies' weights are O(1),
/// being dimensionless).
const DEGENERATE_EDGE_WEIGHT: f64 = 1e-6;

/// One triangle in f64, with its degeneracy decided.
struct TriGeom {
    /// 3D corners.
    p: [DVec3; 3],
    /// Twice the area.
    area2: f64,
    /// Whether it is degenerate (see [`DEGENERATE_REL`]).
    degenerate: bool,
}

fn tri_geom(positions: &[Vec3], t: &[u32; 3]) -> TriGeom {
    let p = t.map(|i| positions[i as usize].as_dvec3());
    let area2 = (p[1] - p[0]).cross(p[2] - p[0]).length();
    let lmax2 = (p[1] - p[0])
        .length_squared()
        .max((p[2] - p[1]).length_squared())
        .max((p[0] - p[2]).length_squared());
    let degenerate = index_degenerate(t) || !area2.is_finite() || area2 <= DEGENERATE_REL * lmax2;
    TriGeom {
        p,
        area2,
        degenerate,
    }
}

/// Give every unused vertex the mean UV of the used ones (0 when none is used).
fn fill_unused(uv: &mut [Vec2], used: &[bool]) {
    let (mut sum, mut cnt) = (DVec2::ZERO, 0usize);
    for (p, &u) in uv.iter().zip(used) {
        if u {
            sum += p.as_dvec2();
            cnt += 1;
        }
    }
    let mean = if cnt > 0 {
        (sum / cnt as f64).as_vec2()
    } else {
        Vec2::ZERO
    };
    for (p, &u) in uv.iter_mut().zip(used) {
        if !u {
            *p = mean;
        }
    }
}

/// Project the chart onto a plane: the fallback for charts that cannot be flattened (closed, non-manifold).
///
/// The plane is the one of the area-weighted normal. When the normals cancel (a closed or nearly closed
/// surface: the summed normal is below 10% of the summed normal lengths), it is the plane of the two largest
/// principal axes of the area-weighted vertex spread instead, which shows the largest silhouette. The basis is
/// right-handed around the normal, so front-facing triangles keep positive signed area, and the result is
/// centred on the chart's centroid. Never fails: non-finite positions map to the centroid, triangles with
/// indices out of range are ignored, and fully degenerate input projects along +Z. Always finite.
pub fn planar_projection(positions: &[Vec3], tris: &[[u32; 3]]) -> Vec<Vec2> {
    let n = positions.len();
    let ok = |t: &[u32; 3]| {
        t.iter()
            .all(|&i| (i as usize) < n && positions[i as usize].is_finite())
    };
    let (mut nsum, mut nabs) = (DVec3::ZERO, 0.0f64);
    let (mut csum, mut wsum) = (DVec3::ZERO, 0.0f64);
    for t in tris.iter().filter(|t| ok(t)) {
        let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
        let cr = (b - a).cross(c - a);
        let w = cr.length();
        if !w.is_finite() {
            continue;
        }
        nsum += cr;
        nabs += w;
        csum += (a + b + c) * (w / 3.0);
        wsum += w;
    }
    // Centroid: area-weighted, or the plain mean of finite positions when there is no area.
    let finite: Vec<DVec3> = positions
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.as_dvec3())
        .collect();
    let centre = if wsum > 0.0 {
        csum / wsum
    } else if !finite.is_empty() {
        finite.iter().copied().sum::<DVec3>() / finite.len() as f64
    } else {
        DVec3::ZERO
    };
    let normal = if nabs > 0.0 && nsum.length() >= 0.1 * nabs {
        nsum.normalize()
    } else {
        smallest_spread_axis(&finite, centre).unwrap_or(DVec3::Z)
    };
    let (tu, tv) = basis(normal);
    positions
        .iter()
        .map(|p| {
            if !p.is_finite() {
                return Vec2::ZERO;
            }
            let d = p.as_dvec3() - centre;
            let uv = DVec2::new(d.dot(tu), d.dot(tv)).as_vec2();
            if uv.is_finite() {
                uv
            } else {
                Vec2::ZERO
            }
        })
        .collect()
}

/// Right-handed orthonormal tangents `(u, v)` with `u x v = n`, chosen deterministically: `u` is the world
/// axis least aligned with `n`, made orthogonal to it.
fn basis(n: DVec3) -> (DVec3, DVec3) {
    let a = n.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        DVec3::X
    } else if a.y <= a.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let u = (axis - n * n.dot(axis)).normalize();
    let v = n.cross(u);
    (u, v)
}

/// Eigenvector of the smallest eigenvalue of the points' covariance (Jacobi rotations), if the points spread.
fn smallest_spread_axis(points: &[DVec3], centre: DVec3) -> Option<DVec3> {
    if points.len() < 3 {
        return None;
    }
    let mut c = [[0.0f64; 3]; 3];
    for p in points {
        let d = (*p - centre).to_array();
        for (i, ci) in c.iter_mut().enumerate() {
            for (j, cij) in ci.iter_mut().enumerate() {
                *cij += d[i] * d[j];
            }
        }
    }
    let scale = c[0][0] + c[1][1] + c[2][2];
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    for row in &mut c {
        for x in row.iter_mut() {
            *x /= scale;
        }
    }
    let mut v = DMat3::IDENTITY.to_cols_array_2d();
    for _ in 0..50 {
        let off = c[0][1].abs() + c[0][2].abs() + c[1][2].abs();
        if off < 1e-15 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if c[p][q].abs() < 1e-300 {
                continue;
            }
            let theta = (c[q][q] - c[p][p]) / (2.0 * c[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let cs = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * cs;
            // c <- J^T c J, v <- v J (columns p, q)
            for k in 0..3 {
                let (ckp, ckq) = (c[k][p], c[k][q]);
                c[k][p] = cs * ckp - sn * ckq;
                c[k][q] = sn * ckp + cs * ckq;
            }
            for k in 0..3 {
                let (cpk, cqk) = (c[p][k], c[q][k]);
                c[p][k] = cs * cpk - sn * cqk;
                c[q][k] = sn * cpk + cs * cqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = cs * vp - sn * vq;
                row[q] = sn * vp + cs * vq;
            }
        }
    }
    let k = (0..3)
        .min_by(|&a, &b| c[a][a].total_cmp(&c[b][b]))
        .unwrap_or(2);
    let axis = DVec3::new(v[0][k], v[1][k], v[2][k]);
    axis.try_normalize()
}

/// Scale `uv` uniformly about the origin so the total |UV area| of `tris` equals their total 3D area.
///
/// Needed after [`lscm`], whose scale is arbitrary. Triangles with indices out of range (of `uv` or
/// `positions`) are ignored; when either total is zero or not finite, `uv` is left unchanged.
pub fn scale_to_area(uv: &mut [Vec2], positions: &[Vec3], tris: &[[u32; 3]]) {
    scale_to(uv, positions, tris, None)
}

/// [`scale_to_area`] for a chart whose 3D area `a3` over `tris` is known ([`crate::Patch::area_3d`] for its
/// proper triangles): the same result without computing the 3D areas again.
pub(crate) fn scale_to_known_area(uv: &mut [Vec2], positions: &[Vec3], tris: &[[u32; 3]], a3: f64) {
    scale_to(uv, positions, tris, Some(a3))
}

fn scale_to(uv: &mut [Vec2], positions: &[Vec3], tris: &[[u32; 3]], known: Option<f64>) {
    let (nu, np) = (uv.len(), positions.len());
    let (mut a3, mut a2) = (0.0f64, 0.0f64);
    for t in tris {
        if t.iter().any(|&i| i as usize >= nu || i as usize >= np) {
            continue;
        }
        let [a, b, c] = t.map(|i| uv[i as usize].as_dvec2());
        a2 += 0.5 * (b - a).perp_dot(c - a).abs();
        if known.is_none() {
            a3 += tri_area_3d(positions, t);
        }
    }
    let a3 = known.unwrap_or(a3);
    let ok = |x: f64| x > 0.0 && x.is_finite();
    if !ok(a2) || !ok(a3) {
        return;
    }
    let s = (a3 / a2).sqrt();
    for p in uv.iter_mut() {
        *p = (p.as_dvec2() * s).as_vec2();
    }
}

#[cfg(test)]
mod tests {
    use super::testmesh::*;
    use super::*;
    use crate::Error;

    #[test]
    fn closed_mesh_is_an_error_and_projects_finitely() {
        let (p, t) = tetrahedron();
        for r in [on(&p, &t, lscm), on(&p, &t, harmonic_disk)] {
            assert!(matches!(r, Err(Error::Chart { chart: 0, .. })), "{r:?}");
        }
        let uv = planar_projection(&p, &t);
        assert_eq!(uv.len(), 4);
        assert!(uv.iter().all(|u| u.is_finite()));
        // A tetrahedron's silhouette is not a point: some spread in both axes.
        let (lo, hi) = uv
            .iter()
            .fold((Vec2::MAX, Vec2::MIN), |(l, h), u| (l.min(*u), h.max(*u)));
        assert!((hi - lo).min_element() > 0.1);
    }

    #[test]
    fn planar_projection_of_a_plane_is_an_isometry_and_oriented() {
        let (p, t) = grid(6, 5, 0.25);
        let rot = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7);
        let p3: Vec<Vec3> = p
            .iter()
            .map(|q| rot * *q + Vec3::new(1.0, 2.0, 3.0))
            .collect();
        let uv = planar_projection(&p3, &t);
        for f in &t {
            let a3 = tri_area_3d(&p3, f);
            let a2 = crate::mesh::signed_area_2d(&uv, f);
            assert!((a2 - a3).abs() < 1e-5, "{a2} vs {a3}");
        }
    }

    #[test]
    fn planar_projection_never_fails() {
        let p = [Vec3::NAN, Vec3::ZERO, Vec3::ZERO, Vec3::INFINITY];
        let t = [[0, 1, 2], [1, 2, 3], [7, 8, 9], [1, 1, 1]];
        let uv = planar_projection(&p, &t);
        assert_eq!(uv.len(), 4);
        assert!(uv.iter().all(|u| u.is_finite()));
        assert!(planar_projection(&[], &[]).is_empty());
        let big = [
            Vec3::splat(3e38),
            Vec3::new(-3e38, 3e38, 0.0),
            Vec3::new(0.0, -3e38, 3e38),
        ];
        assert!(planar_projection(&big, &[[0, 1, 2]])
            .iter()
            .all(|u| u.is_finite()));
    }

    #[test]
    fn scale_to_area_matches_3d_area() {
        let (p, t) = quarter_cylinder(8, 4);
        let mut uv = on(&p, &t, lscm).unwrap();
        scale_to_area(&mut uv, &p, &t);
        let a2: f64 = t
            .iter()
            .map(|f| crate::mesh::signed_area_2d(&uv, f).abs())
            .sum();
        let a3: f64 = t.iter().map(|f| tri_area_3d(&p, f)).sum();
        assert!((a2 - a3).abs() < 1e-5 * a3);
        let mut zero = vec![Vec2::ZERO; p.len()];
        scale_to_area(&mut zero, &p, &t);
        assert!(zero.iter().all(|u| *u == Vec2::ZERO));
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let (mut p, t) = grid(4, 4, 0.2);
        p[5].x = f32::NAN;
        assert!(matches!(on(&p, &t, lscm), Err(Error::Chart { .. })));
        assert!(matches!(
            on(&p, &t, harmonic_disk),
            Err(Error::Chart { .. })
        ));
        assert!(matches!(
            harmonic(&p, &t, &[(0, Vec2::ZERO)]),
            Err(Error::Chart { .. })
        ));
        let (p, mut t) = grid(4, 4, 0.2);
        t.push([0, 1, 99]);
        assert!(matches!(on(&p, &t, lscm), Err(Error::Chart { .. })));
        assert!(matches!(
            harmonic(&p, &t, &[(0, Vec2::ZERO)]),
            Err(Error::Chart { .. })
        ));
        assert!(on(&p, &[], lscm).is_err());
        assert!(on(&[], &[], lscm).is_err());
        // disconnected: two separate triangles
        let p2 = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::Z + Vec3::X,
            Vec3::Z + Vec3::Y,
        ];
        assert!(matches!(
            on(&p2, &[[0, 1, 2], [3, 4, 5]], lscm),
            Err(Error::Chart { .. })
        ));
        // non-manifold: three triangles on one edge
        let p3 = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, -Vec3::Y];
        assert!(matches!(
            on(&p3, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]], lscm),
            Err(Error::Chart { .. })
        ));
        // zero area
        let p4 = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert!(matches!(
            on(&p4, &[[0, 1, 2]], lscm),
            Err(Error::Chart { .. })
        ));
    }
}
