//! UV quality metrics: the paper's six (plus flips, mirrored islands and closeness to the artist), exactly as
//! `docs/METRICS.md` defines them.
//!
//! Where it sits: last stage of the pipeline. [`crate::eval`] calls [`evaluate`] on every chart (protocol A)
//! or whole layout (protocol B) and aggregates with the helpers below; [`crate::render`] colours faces with
//! [`face_distortion`].
//!
//! | item | what |
//! |---|---|
//! | [`evaluate`] → [`Metrics`] | all metrics of one layout |
//! | [`face_distortion`] | per face `[E_conf, E_iso]`, for heat maps |
//! | [`artist_rmse`] | protocol A: distance of a chart layout from the artist's, up to similarity and mirror |
//! | [`artist_rmse_stretched`] | the same once the layout has the artist's proportions (its best stretch along its axes): a diagnostic |
//! | [`island_ids`] | island (UV-vertex-connected component) of every face |
//! | [`overlap()`], [`s_rect()`] | single metrics, for callers that need only one |
//! | [`seam_scores`] → [`SeamScores`] | protocol B: seam precision / recall / F1 and islands ratio against the artist's layout |
//! | [`seam_edges`], [`interior_edges`], [`EdgeKey`] | a layout's seams, keyed by the edge's 3D endpoint positions |
//! | [`median`], [`median_weighted`], [`mean_weighted`], [`share`] | aggregation over faces or charts |
//!
//! How each metric is computed (all in f64):
//! - **Validity.** A face is *valid* when its 3D area and its |UV area| both exceed `1e-10 x` the mean face
//!   area (3D and UV separately; the means are over faces whose geometry is usable: indices in range, finite
//!   coordinates). Invalid faces are excluded from `E_conf`/`E_iso` and counted in
//!   [`Metrics::degenerate_uv`].
//! - **E_conf / E_iso.** Singular values of `J = Q inv(U)` (UV -> 3D, the 3D triangle in its own frame,
//!   [`crate::local_frame`]); `s1/s2` and `max(s1, 1/s2)` after scaling the UV by
//!   `sqrt(sum A3D / sum |A_uv|)` over valid faces; 3D-area-weighted means and medians, maxima.
//! - **overlap.** Exact polygon union with `i_overlay` (each triangle oriented counter-clockwise, non-zero
//!   fill, holes subtracted) on an integer grid finer than f32 UV spacing, areas in exact integer
//!   arithmetic; see [`overlap()`].
//! - **S_rect.** Boundary edges (used by one triangle) chained into loops, split at turns above 45 degrees,
//!   PCA line per chain, chain-length-weighted RMSE, layout scaled to a unit longest bounding-box side. The
//!   chaining never fails on non-manifold boundaries: it walks every boundary edge once; see [`s_rect()`].
//! - **islands, pack, flipped, mirrored_islands, mirrored.** Components of faces sharing a UV vertex; UV area over the
//!   bounding-box area; a face is flipped when the sign of its signed UV area differs from the sign of its
//!   island's total signed UV area (the *area* majority, so an island is mirrored exactly when its reference
//!   orientation is negative, and the two columns never disagree).
//!
//! Robustness: no input panics. Faces with an index out of range, or non-finite coordinates at a corner, are
//! left out of every metric that needs that data (UV metrics need the UV corners, distortion needs both) and
//! counted in [`Metrics::bad_faces`]; when `faces` and `uv_faces` differ in length the extra faces are bad.
//! Undefined values (no valid face, zero UV area, no boundary) are `NaN`; JSON writes them as `null` and
//! reads `null` back as `NaN`.
//!
//! ```
//! use dreamuv::metrics::evaluate;
//! use glam::{Vec2, Vec3};
//! // A unit square in 3D, laid out as itself.
//! let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
//! let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
//! let f = [[0, 1, 2], [0, 2, 3]];
//! let m = evaluate(&p, &f, &uv, &f);
//! assert_eq!((m.islands, m.overlap, m.pack, m.s_rect), (1, 0.0, 1.0, 0.0));
//! assert!((m.e_conf - 1.0).abs() < 1e-6);
//! ```

mod artist;
mod boundary;
mod distortion;
mod islands;
mod overlap;
mod seams;
mod stats;

pub use artist::{artist_rmse, artist_rmse_stretched, MAX_LOG_STRETCH};
pub use seams::{
    interior_edges, position_key, precision_recall_f1, seam_edges, seam_scores, EdgeKey, SeamScores,
};
pub use stats::{mean_weighted, median, median_weighted, share};

use glam::{DVec2, DVec3, Vec2, Vec3};
use serde::{Deserialize, Deserializer, Serialize};

/// Relative area threshold for a valid face (times the mean face area).
pub const VALID_AREA_FACTOR: f64 = 1e-10;

/// The value of a score missing from older JSON.
pub(crate) fn nan() -> f64 {
    f64::NAN
}

/// `null` (how JSON stores NaN) reads back as NaN.
pub(crate) fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Scores of one layout (a whole mesh, or one chart). See the module docs for the exact definitions.
///
/// Floating-point fields are `NaN` where undefined (e.g. `e_conf` without valid faces), so `PartialEq` on a
/// value holding NaN is false. `Default` is all zeros (a blank record to fill), not the score of an empty
/// layout: [`evaluate`] on no faces gives `NaN` for the undefined fields.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Number of faces (the longer of the 3D and UV face lists).
    pub faces: usize,
    /// Faces with 3D and |UV| area above the threshold: the ones distortion is measured on.
    pub valid_faces: usize,
    /// Invalid faces, excluded from `E_conf`/`E_iso` (METRICS.md's count): `faces - valid_faces`, whatever the
    /// reason (degenerate UV, degenerate 3D, bad data).
    pub degenerate_uv: usize,
    /// Of the invalid faces, those whose 3D triangle is degenerate or unusable.
    pub degenerate_3d: usize,
    /// Faces with an index out of range, a non-finite coordinate, or no counterpart in the other face list.
    pub bad_faces: usize,
    /// Conformal distortion s1/s2: 3D-area-weighted mean over valid faces (ideal 1).
    #[serde(deserialize_with = "nan_if_null")]
    pub e_conf: f64,
    /// Conformal distortion: 3D-area-weighted median over valid faces.
    #[serde(deserialize_with = "nan_if_null")]
    pub e_conf_median: f64,
    /// Conformal distortion: maximum over valid faces.
    #[serde(deserialize_with = "nan_if_null")]
    pub e_conf_max: f64,
    /// Isometric distortion max(s1, 1/s2) after scaling total UV area to total 3D area: weighted mean (ideal 1).
    #[serde(deserialize_with = "nan_if_null")]
    pub e_iso: f64,
    /// Isometric distortion: 3D-area-weighted median over valid faces.
    #[serde(deserialize_with = "nan_if_null")]
    pub e_iso_median: f64,
    /// Isometric distortion: maximum over valid faces.
    #[serde(deserialize_with = "nan_if_null")]
    pub e_iso_max: f64,
    /// Exact overlap fraction `(sum |A| - A(union)) / sum |A|` (0 = no overlap; print it as %).
    #[serde(deserialize_with = "nan_if_null")]
    pub overlap: f64,
    /// Boundary straightness S_rect (0 = every chain between corners is straight).
    #[serde(deserialize_with = "nan_if_null")]
    pub s_rect: f64,
    /// Number of boundary chains S_rect averaged over.
    pub boundary_chains: usize,
    /// Number of islands (components of faces sharing a UV vertex).
    pub islands: usize,
    /// Packing efficiency: `sum |A_uv|` over the area of the bounding box of the UVs faces use (ideal 1).
    #[serde(deserialize_with = "nan_if_null")]
    pub pack: f64,
    /// Fraction of non-degenerate UV faces whose orientation is against their island's (area) majority.
    #[serde(deserialize_with = "nan_if_null")]
    pub flipped: f64,
    /// Number of such flipped faces.
    pub flipped_faces: usize,
    /// Islands whose total signed UV area is negative (laid out mirrored).
    pub mirrored_islands: usize,
    /// Share of islands laid out mirrored: `mirrored_islands / islands` (0 = every island's UV winding agrees
    /// with its faces' 3D winding; `NaN` without islands).
    #[serde(default = "crate::metrics::nan", deserialize_with = "nan_if_null")]
    pub mirrored: f64,
    /// Total 3D area of faces with usable 3D geometry (model units²).
    pub area_3d: f64,
    /// Total |UV area| of faces with usable UVs.
    pub area_uv: f64,
}

/// Per-face geometry after validation; shared by [`evaluate`] and [`face_distortion`].
struct Prepared {
    /// Number of faces reported (longer list).
    n: usize,
    /// 3D corners of paired faces whose 3D data is usable.
    p3: Vec<Option<[DVec3; 3]>>,
    /// UV corners of paired faces whose UV data is usable.
    t2: Vec<Option<[DVec2; 3]>>,
    /// 3D area (NaN where unusable).
    a3d: Vec<f64>,
    /// Signed UV area (NaN where unusable).
    auv: Vec<f64>,
    /// Validity thresholds, 3D and UV.
    thr3: f64,
    thruv: f64,
}

impl Prepared {
    fn new(positions: &[Vec3], faces: &[[u32; 3]], uv: &[Vec2], uv_faces: &[[u32; 3]]) -> Self {
        let m = faces.len().min(uv_faces.len());
        let p3: Vec<Option<[DVec3; 3]>> = faces[..m]
            .iter()
            .map(|f| {
                let c = [0, 1, 2].map(|k| positions.get(f[k] as usize).map(|p| p.as_dvec3()));
                match c {
                    [Some(a), Some(b), Some(c)]
                        if a.is_finite() && b.is_finite() && c.is_finite() =>
                    {
                        Some([a, b, c])
                    }
                    _ => None,
                }
            })
            .collect();
        let t2: Vec<Option<[DVec2; 3]>> = uv_faces[..m]
            .iter()
            .map(|f| {
                let c = [0, 1, 2].map(|k| uv.get(f[k] as usize).map(|p| p.as_dvec2()));
                match c {
                    [Some(a), Some(b), Some(c)]
                        if a.is_finite() && b.is_finite() && c.is_finite() =>
                    {
                        Some([a, b, c])
                    }
                    _ => None,
                }
            })
            .collect();
        let a3d: Vec<f64> = p3
            .iter()
            .map(|c| c.map_or(f64::NAN, |[a, b, c]| 0.5 * (b - a).cross(c - a).length()))
            .collect();
        let auv: Vec<f64> = t2
            .iter()
            .map(|c| c.map_or(f64::NAN, |[a, b, c]| 0.5 * (b - a).perp_dot(c - a)))
            .collect();
        let mean_abs = |v: &[f64]| {
            let (s, k) = v
                .iter()
                .filter(|x| x.is_finite())
                .fold((0.0, 0usize), |(s, k), x| (s + x.abs(), k + 1));
            if k == 0 {
                0.0
            } else {
                s / k as f64
            }
        };
        Prepared {
            n: faces.len().max(uv_faces.len()),
            thr3: VALID_AREA_FACTOR * mean_abs(&a3d),
            thruv: VALID_AREA_FACTOR * mean_abs(&auv),
            p3,
            t2,
            a3d,
            auv,
        }
    }

    /// Paired faces (both lists have them).
    fn paired(&self) -> usize {
        self.p3.len()
    }

    /// 3D area above threshold (false for NaN).
    fn ok_3d(&self, f: usize) -> bool {
        self.a3d[f] > self.thr3
    }

    /// |UV area| above threshold (false for NaN).
    fn ok_uv(&self, f: usize) -> bool {
        self.auv[f].abs() > self.thruv
    }

    fn valid(&self, f: usize) -> bool {
        self.ok_3d(f) && self.ok_uv(f)
    }

    /// UV scale factor `k = sqrt(sum A3D / sum |A_uv|)` over valid faces (NaN if undefined).
    fn iso_scale(&self) -> f64 {
        let (mut s3, mut s2) = (0.0, 0.0);
        for f in 0..self.paired() {
            if self.valid(f) {
                s3 += self.a3d[f];
                s2 += self.auv[f].abs();
            }
        }
        let k = (s3 / s2).sqrt();
        if k.is_finite() && k > 0.0 {
            k
        } else {
            f64::NAN
        }
    }

    /// `[E_conf, E_iso]` of every face (NaN for invalid ones), length `n`.
    /// E_conf and E_iso of the paired faces where both are finite, with their 3D areas as weights.
    /// UV area over the area of the UVs' bounding box, over the faces with usable UVs (`NaN` for an empty or
    /// degenerate box): [`Metrics::pack`].
    fn pack(&self) -> f64 {
        let mut area = 0.0;
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for (f, t) in self.t2.iter().enumerate() {
            let Some(t) = t else { continue };
            area += self.auv[f].abs();
            for p in t {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        let box_area = (hi - lo).x * (hi - lo).y;
        if box_area > 0.0 && box_area.is_finite() {
            area / box_area
        } else {
            f64::NAN
        }
    }

    fn distortion_samples(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut conf, mut iso, mut w) = (Vec::new(), Vec::new(), Vec::new());
        for (f, d) in self.distortion().iter().enumerate().take(self.paired()) {
            if d[0].is_finite() && d[1].is_finite() {
                conf.push(d[0]);
                iso.push(d[1]);
                w.push(self.a3d[f]);
            }
        }
        (conf, iso, w)
    }

    fn distortion(&self) -> Vec<[f64; 2]> {
        let k = self.iso_scale();
        let mut out = vec![[f64::NAN; 2]; self.n];
        for (f, o) in out.iter_mut().enumerate().take(self.paired()) {
            if let (true, Some(p), Some(t)) = (self.valid(f), self.p3[f], self.t2[f]) {
                if let Some(v) = distortion::face_values(p, t, k) {
                    *o = v;
                }
            }
        }
        out
    }
}

/// Per face `[s1/s2, max(s1, 1/s2)]` (E_conf and E_iso, the latter after the layout's area normalisation), as
/// [`evaluate`] measures them; `NaN` for invalid faces. Length: the longer of `faces` and `uv_faces`.
pub fn face_distortion(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
) -> Vec<[f64; 2]> {
    Prepared::new(positions, faces, uv, uv_faces).distortion()
}

/// `[E_conf, E_iso]` of a layout: the 3D-area-weighted means [`evaluate`] reports, without the rest of its
/// work; `NaN` without valid faces.
pub fn mean_distortion(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
) -> [f64; 2] {
    let (conf, iso, w) = Prepared::new(positions, faces, uv, uv_faces).distortion_samples();
    [mean_weighted(&conf, &w), mean_weighted(&iso, &w)]
}

/// `[E_conf, pack]` of a layout, the values [`evaluate`] reports, without the rest of its work (overlap,
/// islands, boundary chains): how the learned sampler scores each sample.
pub fn e_conf_and_pack(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
) -> [f64; 2] {
    let prep = Prepared::new(positions, faces, uv, uv_faces);
    let (conf, _, w) = prep.distortion_samples();
    [mean_weighted(&conf, &w), prep.pack()]
}

/// Island id of every UV face (`0..count`, in order of first face) and the number of islands.
///
/// Islands are connected components of faces sharing a UV vertex. Faces with an index out of range or a
/// non-finite UV corner get `u32::MAX` and belong to no island.
pub fn island_ids(uv: &[Vec2], uv_faces: &[[u32; 3]]) -> (Vec<u32>, usize) {
    islands::label(uv_faces, uv.len(), |f| {
        uv_faces[f]
            .iter()
            .all(|&i| uv.get(i as usize).is_some_and(|p| p.is_finite()))
    })
}

/// Exact overlap fraction of a UV layout (see the module docs); faces with bad indices or non-finite UVs are
/// skipped. `NaN` when the usable faces have no area.
pub fn overlap(uv: &[Vec2], uv_faces: &[[u32; 3]]) -> f64 {
    let tris: Vec<[DVec2; 3]> = uv_faces
        .iter()
        .filter_map(|f| {
            let c = f.map(|i| uv.get(i as usize).map(|p| p.as_dvec2()));
            match c {
                [Some(a), Some(b), Some(c)] if a.is_finite() && b.is_finite() && c.is_finite() => {
                    Some([a, b, c])
                }
                _ => None,
            }
        })
        .collect();
    overlap::overlap_of(&tris)
}

/// `S_rect` of a UV layout and the number of boundary chains it averaged over (see the module docs); faces
/// with bad indices or non-finite UVs are skipped. `NaN` (and 0 chains) when there is no boundary.
pub fn s_rect(uv: &[Vec2], uv_faces: &[[u32; 3]]) -> (f64, usize) {
    let uvd: Vec<DVec2> = uv.iter().map(|p| p.as_dvec2()).collect();
    let good: Vec<[u32; 3]> = uv_faces
        .iter()
        .filter(|f| {
            f.iter()
                .all(|&i| uvd.get(i as usize).is_some_and(|p| p.is_finite()))
        })
        .copied()
        .collect();
    let s = boundary::s_rect_of(&uvd, &good);
    (s.value, s.chains)
}

/// Score a layout: `positions`/`faces` in 3D, `uv`/`uv_faces` its UV (one UV face per 3D face, same order).
///
/// Never panics; see the module docs for how bad data is treated and for the exact definitions.
pub fn evaluate(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
) -> Metrics {
    let prep = Prepared::new(positions, faces, uv, uv_faces);
    let m = prep.paired();
    let mut out = Metrics {
        faces: prep.n,
        ..Metrics::default()
    };

    // Counts and areas.
    for f in 0..m {
        if prep.p3[f].is_none() || prep.t2[f].is_none() {
            out.bad_faces += 1;
        }
        if prep.valid(f) {
            out.valid_faces += 1;
        } else if !prep.ok_3d(f) {
            out.degenerate_3d += 1;
        }
        if prep.p3[f].is_some() {
            out.area_3d += prep.a3d[f];
        }
        if prep.t2[f].is_some() {
            out.area_uv += prep.auv[f].abs();
        }
    }
    out.bad_faces += prep.n - m;
    out.degenerate_3d += prep.n - m;
    out.degenerate_uv = prep.n - out.valid_faces;

    // Distortion.
    let (conf, iso, w) = prep.distortion_samples();
    let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
    out.e_conf = mean_weighted(&conf, &w);
    out.e_conf_median = median_weighted(&conf, &w);
    out.e_conf_max = max(&conf);
    out.e_iso = mean_weighted(&iso, &w);
    out.e_iso_median = median_weighted(&iso, &w);
    out.e_iso_max = max(&iso);

    // UV-only metrics over faces with usable UVs.
    let good: Vec<usize> = (0..m).filter(|&f| prep.t2[f].is_some()).collect();
    let tris: Vec<[DVec2; 3]> = good.iter().filter_map(|&f| prep.t2[f]).collect();
    out.overlap = overlap::overlap_of(&tris);

    out.pack = prep.pack();

    let uvd: Vec<DVec2> = uv.iter().map(|p| p.as_dvec2()).collect();
    let good_faces: Vec<[u32; 3]> = good.iter().map(|&f| uv_faces[f]).collect();
    let s = boundary::s_rect_of(&uvd, &good_faces);
    out.s_rect = s.value;
    out.boundary_chains = s.chains;

    // Islands and orientation.
    let (ids, count) = islands::label(&uv_faces[..m], uv.len(), |f| prep.t2[f].is_some());
    out.islands = count;
    let mut signed = vec![0.0f64; count];
    for f in 0..m {
        if ids[f] != u32::MAX {
            signed[ids[f] as usize] += prep.auv[f];
        }
    }
    out.mirrored_islands = signed.iter().filter(|&&s| s < 0.0).count();
    out.mirrored = if count > 0 {
        out.mirrored_islands as f64 / count as f64
    } else {
        f64::NAN
    };
    let mut nondegenerate = 0usize;
    for f in 0..m {
        if ids[f] != u32::MAX && prep.ok_uv(f) {
            nondegenerate += 1;
            let reference_negative = signed[ids[f] as usize] < 0.0;
            if (prep.auv[f] < 0.0) != reference_negative {
                out.flipped_faces += 1;
            }
        }
    }
    out.flipped = if nondegenerate > 0 {
        out.flipped_faces as f64 / nondegenerate as f64
    } else {
        f64::NAN
    };
    out
}

#[cfg(test)]
mod tests;
