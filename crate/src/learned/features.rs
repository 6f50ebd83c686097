//! Model inputs for one chart: chart-normalised positions, spherical-harmonic normals, boundary flags, the
//! classical prior, and a padded neighbour table — and the training target built from an artist's layout.
//!
//! Place in the pipeline: [`crate::Chart`] → [`encode`] → [`ChartGraph`] → [`super::sample`] (with the
//! network of a [`super::Model`]) → [`ChartGraph::to_chart_uv`] → post-processing. The same code runs in training,
//! the CLI and the browser.
//!
//! Normalisation: positions are centred on their vertex mean and scaled by `1/sqrt(3D area)`, so every chart
//! has unit area; UVs live in the same normalised units (a layout at 3D scale has unit UV area). Neighbours:
//! slot 0 is the vertex itself, then up to `k - 1` mesh neighbours (1-ring, by increasing index), padded with
//! the vertex itself and mask 0 — never a repeated neighbour, which would bias max/softmax gradients.

use std::collections::BTreeSet;

use glam::{DVec2, DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::charts::Patch;
use crate::classic::StraightRun;
use crate::{classic, straighten, Error, Result};

/// The encoded chart the model reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChartGraph {
    /// Vertices.
    pub n: usize,
    /// Neighbour slots per vertex.
    pub k: usize,
    /// Normalised positions (centred, unit area).
    pub pos: Vec<[f32; 3]>,
    /// Unit vertex normals (area-weighted face normals of the chart).
    pub normal: Vec<[f32; 3]>,
    /// 1.0 for vertices on a boundary loop, else 0.0.
    pub boundary: Vec<f32>,
    /// `n * k` neighbour indices (row-major), slot 0 = self.
    pub nbr: Vec<u32>,
    /// `n * k` mask: 1.0 for a real neighbour (or self), 0.0 for padding.
    pub mask: Vec<f32>,
    /// The classical prior in normalised units: LSCM, centred, unit area, rotated to its minimum-area box.
    pub prior: Vec<[f32; 2]>,
    /// The factor that normalised the positions (`1/sqrt(area)`): UV at 3D scale = normalised UV / `scale`.
    pub scale: f32,
    /// The vertex mean that was subtracted.
    pub center: [f32; 3],
    /// The straight runs of the prior ([`encode_straight`]; empty for the LSCM prior): each run's vertices share
    /// one coordinate of the prior, and [`ChartGraph::keep_runs`] makes them share it on a sampled layout.
    #[serde(default)]
    pub runs: Vec<StraightRun>,
}

/// Real spherical harmonics of a unit vector up to `degree` (0..=3): `(degree + 1)²` values.
pub fn spherical_harmonics(n: Vec3, degree: usize) -> Vec<f32> {
    let (x, y, z) = (n.x, n.y, n.z);
    let mut out = vec![0.282_094_8];
    if degree >= 1 {
        out.extend([0.488_602_5 * y, 0.488_602_5 * z, 0.488_602_5 * x]);
    }
    if degree >= 2 {
        out.extend([
            1.092_548_4 * x * y,
            1.092_548_4 * y * z,
            0.315_391_57 * (3.0 * z * z - 1.0),
            1.092_548_4 * x * z,
            0.546_274_2 * (x * x - y * y),
        ]);
    }
    if degree >= 3 {
        out.extend([
            0.590_043_6 * y * (3.0 * x * x - y * y),
            2.890_611_4 * x * y * z,
            0.457_045_8 * y * (5.0 * z * z - 1.0),
            0.373_176_33 * z * (5.0 * z * z - 3.0),
            0.457_045_8 * x * (5.0 * z * z - 1.0),
            1.445_305_7 * z * (x * x - y * y),
            0.590_043_6 * x * (x * x - 3.0 * y * y),
        ]);
    }
    out
}

/// Centre `uv` on its vertex mean and scale it to unit total |area| over `tris`; returns false (and leaves
/// `uv` centred only) when the area is zero.
pub fn normalize_uv(uv: &mut [Vec2], tris: &[[u32; 3]]) -> bool {
    if uv.is_empty() {
        return false;
    }
    let mean = uv.iter().fold(DVec2::ZERO, |a, p| a + p.as_dvec2()) / uv.len() as f64;
    uv.iter_mut()
        .for_each(|p| *p = (p.as_dvec2() - mean).as_vec2());
    let area: f64 = tris
        .iter()
        .map(|t| crate::signed_area_2d(uv, t).abs())
        .sum();
    if !(area > 0.0 && area.is_finite()) {
        return false;
    }
    let s = (1.0 / area.sqrt()) as f32;
    uv.iter_mut().for_each(|p| *p *= s);
    true
}

/// Largest normalised coordinate [`encode`] accepts (positions and prior, in units of the chart's size).
pub const MAX_NORMALISED: f32 = 1e4;

/// Encode one chart (a disk or a disk with holes) with `k` neighbour slots. Computes the LSCM prior (at 3D
/// scale, aligned to the axes). Errors about the chart ([`Error::Chart`]) name it.
pub fn encode(chart: &Patch, k: usize) -> Result<ChartGraph> {
    check_k(k)?;
    encode_on(chart, k, aligned_lscm(chart)?, Vec::new())
}

/// [`encode`] with the `lscm+straighten` layout as the prior: the built-in boundary model's runs on the aligned
/// LSCM layout, solved exactly ([`straighten::straighten`] with its default options), and those runs in
/// [`ChartGraph::runs`]. Where straightening is refused the prior is the aligned LSCM layout, with no runs.
pub fn encode_straight(chart: &Patch, k: usize) -> Result<ChartGraph> {
    check_k(k)?;
    let lscm = aligned_lscm(chart)?;
    let net = straighten::BoundaryNet::builtin()?;
    match straighten::straighten(chart, &lscm, net, &Default::default()) {
        Ok(s) if s.applied => encode_on(chart, k, s.uv, s.runs),
        _ => encode_on(chart, k, lscm, Vec::new()),
    }
}

fn check_k(k: usize) -> Result<()> {
    if k < 2 {
        return Err(Error::InvalidOption {
            name: "k",
            reason: "at least 2 neighbour slots (self + one)".into(),
        });
    }
    Ok(())
}

fn aligned_lscm(chart: &Patch) -> Result<Vec<Vec2>> {
    let mut uv = classic::lscm(chart)?;
    classic::scale_to_area(&mut uv, chart.positions(), chart.triangles());
    classic::align_to_axes(&mut uv);
    Ok(uv)
}

/// The encoding around a prior layout at 3D scale.
fn encode_on(
    chart: &Patch,
    k: usize,
    mut prior: Vec<Vec2>,
    runs: Vec<StraightRun>,
) -> Result<ChartGraph> {
    let (positions, tris) = (chart.positions(), chart.triangles());
    let n = positions.len();
    if !normalize_uv(&mut prior, tris) {
        return Err(Error::Chart {
            chart: chart.id(),
            reason: "zero-area LSCM prior".into(),
        });
    }
    let area: f64 = tris.iter().map(|t| crate::tri_area_3d(positions, t)).sum();
    let scale = (1.0 / area.sqrt()) as f32;
    let center =
        (positions.iter().fold(DVec3::ZERO, |a, p| a + p.as_dvec3()) / n.max(1) as f64).as_vec3();
    let pos: Vec<[f32; 3]> = positions
        .iter()
        .map(|p| ((*p - center) * scale).to_array())
        .collect();
    // In unit-area units a real chart spans a few units (a 1000:1 strip about 30): far larger values mean
    // coordinates near f32's range or vertices far from the faces, which would overflow the network. Refuse.
    let bounded = |v: &[f32]| v.iter().all(|x| x.abs() <= MAX_NORMALISED);
    if !scale.is_finite()
        || !pos.iter().all(|p| bounded(p))
        || !prior.iter().all(|p| bounded(&p.to_array()))
    {
        return Err(Error::Chart {
            chart: chart.id(),
            reason: format!("the chart does not normalise (a coordinate is beyond {MAX_NORMALISED} times the chart's size)"),
        });
    }
    let mut acc = vec![Vec3::ZERO; n];
    let mut adj: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); n];
    for t in tris {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let fnormal = (b - a).cross(c - a);
        for j in 0..3 {
            acc[t[j] as usize] += fnormal;
            let (u, v) = (t[j], t[(j + 1) % 3]);
            if u != v {
                adj[u as usize].insert(v);
                adj[v as usize].insert(u);
            }
        }
    }
    let normal: Vec<[f32; 3]> = acc
        .iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Z).to_array())
        .collect();
    let mut boundary = vec![0.0f32; n];
    for &v in chart.loops().iter().flatten() {
        boundary[v as usize] = 1.0;
    }
    let mut nbr = Vec::with_capacity(n * k);
    let mut mask = Vec::with_capacity(n * k);
    for (i, ring) in adj.iter().enumerate() {
        nbr.push(i as u32);
        mask.push(1.0);
        let mut it = ring.iter();
        for _ in 1..k {
            match it.next() {
                Some(&j) => {
                    nbr.push(j);
                    mask.push(1.0);
                }
                None => {
                    nbr.push(i as u32);
                    mask.push(0.0);
                }
            }
        }
    }
    Ok(ChartGraph {
        n,
        k,
        pos,
        normal,
        boundary,
        nbr,
        mask,
        prior: prior.iter().map(|p| p.to_array()).collect(),
        scale,
        center: center.to_array(),
        runs,
    })
}

impl ChartGraph {
    /// Static per-vertex features for the model: position (3), SH of the normal (`(sh_degree+1)²`), boundary (1),
    /// and the prior (2) when `with_prior`. Row-major, `n × feature_dim`.
    pub fn static_features(&self, sh_degree: usize, with_prior: bool) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.n * feature_dim(sh_degree, with_prior));
        for i in 0..self.n {
            out.extend_from_slice(&self.pos[i]);
            out.extend(spherical_harmonics(
                Vec3::from_array(self.normal[i]),
                sh_degree,
            ));
            out.push(self.boundary[i]);
            if with_prior {
                out.extend_from_slice(&self.prior[i]);
            }
        }
        out
    }

    /// Put each of [`ChartGraph::runs`]' vertices of a layout (normalised units, like the prior) on its run's
    /// line: the shared coordinate becomes the run's mean. Nothing for a graph without runs.
    pub fn keep_runs(&self, uv: &mut [[f32; 2]]) {
        for run in &self.runs {
            let c = 1 - run.axis.min(1);
            let vs: Vec<usize> = run
                .vertices
                .iter()
                .map(|&v| v as usize)
                .filter(|&v| v < uv.len())
                .collect();
            if vs.is_empty() {
                continue;
            }
            let mean = vs.iter().map(|&v| uv[v][c] as f64).sum::<f64>() / vs.len() as f64;
            vs.iter().for_each(|&v| uv[v][c] = mean as f32);
        }
    }

    /// Normalised UV (model units) back to the chart's 3D scale (UV area = 3D area).
    pub fn to_chart_uv(&self, uv: &[[f32; 2]]) -> Vec<Vec2> {
        uv.iter()
            .map(|p| Vec2::from_array(*p) / self.scale)
            .collect()
    }
}

/// Width of [`ChartGraph::static_features`] rows.
pub fn feature_dim(sh_degree: usize, with_prior: bool) -> usize {
    3 + (sh_degree + 1) * (sh_degree + 1) + 1 + if with_prior { 2 } else { 0 }
}

/// In which frame the model learns the layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// The artist's own orientation (the 3D frame must tell the model where "up" is): the paper's setting.
    Artist,
    /// The artist's layout rotated (best rotation) onto the LSCM prior's minimum-area frame: orientation is
    /// left to a separate axis-alignment step.
    #[default]
    Prior,
}

/// The training target for a chart from the artist's UVs: centred, unit area, reflected when mirrored (so
/// every target has positive orientation), and in `frame`. Returns `None` when the artist UV has no area.
pub fn target_uv(
    g: &ChartGraph,
    artist_uv: &[Vec2],
    tris: &[[u32; 3]],
    frame: Frame,
) -> Option<Vec<[f32; 2]>> {
    let mut uv = artist_uv.to_vec();
    let signed: f64 = tris.iter().map(|t| crate::signed_area_2d(&uv, t)).sum();
    if signed < 0.0 {
        uv.iter_mut().for_each(|p| p.x = -p.x);
    }
    if !normalize_uv(&mut uv, tris) {
        return None;
    }
    if frame == Frame::Prior {
        // best rotation R minimising sum |R a_i - p_i|^2 (2D Procrustes, no reflection)
        let (mut sxx, mut sxy) = (0.0f64, 0.0f64);
        for (a, p) in uv.iter().zip(&g.prior) {
            let (a, p) = (a.as_dvec2(), DVec2::new(p[0] as f64, p[1] as f64));
            sxx += a.dot(p);
            sxy += a.perp_dot(p);
        }
        let th = sxy.atan2(sxx);
        let (s, c) = (th.sin() as f32, th.cos() as f32);
        uv.iter_mut()
            .for_each(|p| *p = Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y));
    }
    Some(uv.iter().map(|p| p.to_array()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for j in 0..n {
            for i in 0..n {
                p.push(Vec3::new(
                    i as f32,
                    j as f32,
                    0.1 * (i * j) as f32 / n as f32,
                ));
            }
        }
        let mut f = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let v = (j * n + i) as u32;
                let w = n as u32;
                f.push([v, v + 1, v + w + 1]);
                f.push([v, v + w + 1, v + w]);
            }
        }
        (p, f)
    }

    #[test]
    fn encoding_normalises_and_builds_a_masked_neighbour_table() {
        let (p, f) = grid(4);
        let g = encode(&Patch::new(0, &p, &f).unwrap(), 8).unwrap();
        assert_eq!(g.n, 16);
        let mean: Vec3 = g.pos.iter().map(|q| Vec3::from_array(*q)).sum::<Vec3>() / 16.0;
        assert!(mean.length() < 1e-5);
        let pn: Vec<Vec3> = g.pos.iter().map(|q| Vec3::from_array(*q)).collect();
        let area: f64 = f.iter().map(|t| crate::tri_area_3d(&pn, t)).sum();
        assert!((area - 1.0).abs() < 1e-4, "unit area, got {area}");
        // corner 0 has neighbours 1, 4, 5 -> 4 real slots (self + 3), 4 padded with self and mask 0
        assert_eq!(&g.nbr[0..4], &[0, 1, 4, 5]);
        assert_eq!(&g.mask[0..8], &[1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(g.nbr[4..8].iter().all(|&j| j == 0));
        // interior vertex 5 is not on the boundary, corner 0 is
        assert_eq!(g.boundary[0], 1.0);
        assert_eq!(g.boundary[5], 0.0);
        let prior_area: f64 = f
            .iter()
            .map(|t| {
                crate::signed_area_2d(
                    &g.prior
                        .iter()
                        .map(|q| Vec2::from_array(*q))
                        .collect::<Vec<_>>(),
                    t,
                )
            })
            .sum();
        assert!(
            (prior_area - 1.0).abs() < 1e-3,
            "prior has unit positive area: {prior_area}"
        );
        assert_eq!(g.static_features(2, true).len(), 16 * feature_dim(2, true));
        assert_eq!(feature_dim(2, true), 3 + 9 + 1 + 2);
    }

    #[test]
    fn spherical_harmonics_are_orthonormal_constants() {
        // Y00 is constant; degree-1 values are proportional to the coordinates.
        let a = spherical_harmonics(Vec3::X, 2);
        assert_eq!(a.len(), 9);
        assert!((a[0] - 0.2820948).abs() < 1e-6);
        assert!((a[3] - 0.4886025).abs() < 1e-6);
        assert_eq!(spherical_harmonics(Vec3::Z, 3).len(), 16);
    }

    #[test]
    fn target_is_reflected_when_mirrored_and_rotated_into_the_prior_frame() {
        let (p, f) = grid(4);
        let g = encode(&Patch::new(0, &p, &f).unwrap(), 8).unwrap();
        // artist UV = prior rotated by 30 degrees and mirrored, at another scale
        let th = 0.5f32;
        let artist: Vec<Vec2> = g
            .prior
            .iter()
            .map(|q| {
                let v = Vec2::from_array(*q);
                let r = Vec2::new(
                    th.cos() * v.x - th.sin() * v.y,
                    th.sin() * v.x + th.cos() * v.y,
                );
                Vec2::new(-r.x, r.y) * 3.0 + Vec2::new(5.0, 1.0)
            })
            .collect();
        let t = target_uv(&g, &artist, &f, Frame::Prior).unwrap();
        for (a, b) in t.iter().zip(&g.prior) {
            assert!(
                (Vec2::from_array(*a) - Vec2::from_array(*b)).length() < 1e-4,
                "{a:?} vs {b:?}"
            );
        }
        let t2 = target_uv(&g, &artist, &f, Frame::Artist).unwrap();
        let uv2: Vec<Vec2> = t2.iter().map(|q| Vec2::from_array(*q)).collect();
        let signed: f64 = f.iter().map(|tr| crate::signed_area_2d(&uv2, tr)).sum();
        assert!(
            (signed - 1.0).abs() < 1e-3,
            "positive unit area after reflection: {signed}"
        );
    }
}
