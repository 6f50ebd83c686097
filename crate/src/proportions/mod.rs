//! Learned proportions: how much an artist would stretch a chart along its own axes, decided by a small model
//! and applied exactly.
//!
//! Artists size a chart's two directions to the texture they paint into (its texel density differs along u
//! and v), and that is most of every flattener's distance to their layouts (README, "What the artists'
//! proportions explain"). Which charts they stretch, and how far, follows the chart in part (a long strip is
//! often shortened, a chart whose length runs up a wall is kept): a decision, learned from the train split's
//! artist layouts. Where it sits: after the boundary stage of an aligned method (`lscm+rectify+aspect+proportions`:
//! LSCM → 3D scale → align → rectify → proportions kept → **stretched**), per chart:
//! 1. **Features** ([`features`], [`FEATURES`] numbers): the layout's box (log aspect ratio, fill), the
//!    chart's size in triangles and boundary edges (counts, no units), the directions the layout's axes take on
//!    the surface (`∂P/∂u`, `∂P/∂v` by component, the world's up axis in the layout), the mean normal and the
//!    shape of the point cloud (ratios of its principal extents). Nothing depends on the model's units.
//! 2. **Score**: [`ProportionsNet`], an MLP (two hidden ReLU layers), predicts for each stretch `s` of
//!    [`STRETCHES`] (`u · e^s`, `v · e^-s`, area kept) the artist_rmse it would leave, relative to the
//!    layout's own (`s = 0`).
//! 3. **Decide**: the stretch with the lowest prediction, when it predicts a gain of more than the margin
//!    chosen on val (in the weights' config); else none.
//! 4. **Apply**: a positive scaling of the axes keeps every axis-parallel run on its axis, flips no triangle
//!    and crosses no boundary: a valid layout stays valid, only its conformal distortion grows by the stretch.
//!
//! | item | what |
//! |---|---|
//! | [`FEATURES`], [`features`] | the chart's numbers |
//! | [`STRETCHES`], [`stretch`] | the candidates and the exact operation |
//! | [`ProportionsNet`] | the weights (safetensors, built in, f16) and the decision ([`ProportionsNet::choose`]) |
//! | [`apply`] | features → decision → stretch, on one chart (what [`crate::Method`]'s `+proportions` runs) |
//! | `train` | the trainer behind `dreamuv train-proportions` (native, `train`) |

use std::collections::HashMap;
use std::sync::OnceLock;

use glam::{DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::dense::{read_tensor, relu, Dense};
use crate::{Error, Result};

#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

/// Numbers per chart ([`features`]).
pub const FEATURES: usize = 19;

/// Candidate stretches `s` (`u · e^s`, `v · e^-s`): -1.5 to 1.5 in steps of 0.15 (a factor of 4.5 each way at
/// the ends); index [`NO_STRETCH`] is none.
pub const STRETCHES: [f64; 21] = {
    let mut s = [0.0; 21];
    let mut i = 0;
    while i < 21 {
        s[i] = -1.5 + 0.15 * i as f64;
        i += 1;
    }
    s
};

/// The index of `s = 0` in [`STRETCHES`].
pub const NO_STRETCH: usize = 10;

/// The metadata key of the model's [`Config`] (JSON, for people: the reader takes the width from the
/// matrices and the margin from the tensor [`MARGIN_TENSOR`]).
pub const CONFIG_KEY: &str = "proportions_config";

/// The tensor (`[1]`) that holds the decision margin of [`Config`].
pub const MARGIN_TENSOR: &str = "decision.margin";

/// The shipped weights (`dreamuv train-proportions`; command and log in `crate/weights/`).
static BUILTIN: &[u8] = include_bytes!("../../weights/proportions.safetensors");

/// The network's shape and its decision rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Width of the two hidden layers.
    pub hidden: usize,
    /// A stretch is applied only when its predicted relative artist_rmse is below that of none by more than
    /// this (chosen on val).
    pub margin: f32,
}

/// `u · e^s`, `v · e^-s` in place: the area is kept, axis-parallel runs stay on their axes.
pub fn stretch(uv: &mut [Vec2], s: f64) {
    let (x, y) = (s.exp() as f32, (-s).exp() as f32);
    for p in uv.iter_mut() {
        *p = Vec2::new(p.x * x, p.y * y);
    }
}

/// The [`FEATURES`] numbers of a chart (`positions`, `tris`, its `boundary_edges`: the length of its boundary
/// loops) with its aligned layout `uv`; zeros for a chart without area in 3D or in UV. Triangles with an index
/// past `uv` or `positions`, or a non-finite corner, are skipped.
pub fn features(
    positions: &[Vec3],
    tris: &[[u32; 3]],
    boundary_edges: usize,
    uv: &[Vec2],
) -> [f32; FEATURES] {
    let mut out = [0f32; FEATURES];
    let ok = |t: &[u32; 3]| {
        t.iter().all(|&i| {
            (i as usize) < uv.len()
                && (i as usize) < positions.len()
                && uv[i as usize].is_finite()
                && positions[i as usize].is_finite()
        })
    };
    // the triangles as given when all are good (the usual case: no copy)
    let good: std::borrow::Cow<[[u32; 3]]> = if tris.iter().all(ok) {
        tris.into()
    } else {
        tris.iter().filter(|t| ok(t)).copied().collect()
    };
    let good = &good[..];
    let Some((lo, hi)) = crate::mesh::uv_bounds(good, uv) else {
        return out;
    };
    let ext = (hi - lo).as_dvec2();
    if !(ext.x > 0.0 && ext.y > 0.0) {
        return out;
    }
    let (mut area_uv, mut area_3d) = (0.0f64, 0.0f64);
    let (mut du, mut dv, mut normal) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let (mut up_u, mut up_v) = (0.0f64, 0.0f64);
    for t in good {
        let [p0, p1, p2] = t.map(|i| uv[i as usize].as_dvec2());
        let [q0, q1, q2] = t.map(|i| positions[i as usize].as_dvec3());
        let (e1, e2) = (p1 - p0, p2 - p0);
        let (f1, f2) = (q1 - q0, q2 - q0);
        let det = e1.perp_dot(e2);
        let n = 0.5 * f1.cross(f2);
        let a = n.length();
        normal += n;
        area_3d += a;
        area_uv += 0.5 * det.abs();
        if !(det.abs() > 1e-300) {
            continue;
        }
        // the surface as a function of (u, v) on this triangle: dP/du, dP/dv
        let ju = (f1 * e2.y - f2 * e1.y) / det;
        let jv = (f2 * e1.x - f1 * e2.x) / det;
        du += ju.normalize_or_zero().abs() * a;
        dv += jv.normalize_or_zero().abs() * a;
        // the gradient of the world's height (y) in the layout
        let (y1, y2) = (f1.y, f2.y);
        let gu = (y1 * e2.y - y2 * e1.y) / det;
        let gv = (y2 * e1.x - y1 * e2.x) / det;
        up_u += gu * gu * a;
        up_v += gv * gv * a;
    }
    if !(area_3d > 0.0 && area_uv > 0.0) {
        return out;
    }
    let (du, dv, normal) = (du / area_3d, dv / area_3d, normal / area_3d);
    // principal extents of the chart's vertices (those the triangles use)
    let mut seen = vec![false; positions.len()];
    let mut used: Vec<u32> = Vec::with_capacity(positions.len().min(3 * good.len()));
    for &i in good.iter().flatten() {
        if !std::mem::replace(&mut seen[i as usize], true) {
            used.push(i);
        }
    }
    let mean = used
        .iter()
        .map(|&i| positions[i as usize].as_dvec3())
        .sum::<DVec3>()
        / used.len() as f64;
    let mut cov = [[0f64; 3]; 3];
    for &i in &used {
        let d = (positions[i as usize].as_dvec3() - mean).to_array();
        for (r, row) in cov.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += d[r] * d[c];
            }
        }
    }
    let ev = symmetric_eigenvalues(cov);
    let ratio = |a: f64, b: f64| (a.max(1e-300) / b.max(1e-300)).ln().clamp(-30.0, 30.0);
    let aspect = (ext.x / ext.y).ln();
    let v = [
        aspect,
        aspect.abs(),
        (good.len() as f64).ln(),
        (boundary_edges.max(1) as f64).ln(),
        area_uv / (ext.x * ext.y),
        du.x,
        du.y,
        du.z,
        dv.x,
        dv.y,
        dv.z,
        ratio(up_u + 1e-12 * area_3d, up_v + 1e-12 * area_3d),
        normal.x,
        normal.y,
        normal.z,
        normal.y.abs(),
        ratio(ev[0], ev[1]),
        ratio(ev[1], ev[2]),
        (normal.length()).min(1.0),
    ];
    for (o, x) in out.iter_mut().zip(v) {
        *o = if x.is_finite() { x as f32 } else { 0.0 };
    }
    out
}

/// Eigenvalues of a symmetric 3x3 matrix, largest first (cyclic Jacobi rotations).
fn symmetric_eigenvalues(mut a: [[f64; 3]; 3]) -> [f64; 3] {
    for _ in 0..32 {
        let (mut p, mut q, mut big) = (0, 1, 0.0);
        for i in 0..3 {
            for j in i + 1..3 {
                if a[i][j].abs() > big {
                    (p, q, big) = (i, j, a[i][j].abs());
                }
            }
        }
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if !(big > 1e-15 * scale) {
            break;
        }
        let th = 0.5 * (2.0 * a[p][q]).atan2(a[q][q] - a[p][p]);
        let (c, s) = (th.cos(), th.sin());
        let b = a;
        for k in 0..3 {
            a[k][p] = c * b[k][p] - s * b[k][q];
            a[k][q] = s * b[k][p] + c * b[k][q];
        }
        let b = a;
        for k in 0..3 {
            a[p][k] = c * b[p][k] - s * b[q][k];
            a[q][k] = s * b[p][k] + c * b[q][k];
        }
    }
    // largest first (three compare-and-swaps)
    let mut e = [a[0][0], a[1][1], a[2][2]];
    for (i, j) in [(0, 1), (1, 2), (0, 1)] {
        if e[j] > e[i] {
            e.swap(i, j);
        }
    }
    e
}

/// Loaded proportions-model weights.
#[derive(Debug, Clone)]
pub struct ProportionsNet {
    config: Config,
    mean: Vec<f32>,
    std: Vec<f32>,
    layers: [Dense; 3],
}

impl ProportionsNet {
    /// Read weights written by `dreamuv train-proportions` (f16 or f32, matrices also int8 as `dreamuv
    /// quantize` writes them; the width from the matrices, the margin from [`MARGIN_TENSOR`]).
    pub fn from_safetensors(bytes: &[u8]) -> Result<ProportionsNet> {
        let bad = |e: String| Error::InvalidOption {
            name: "weights",
            reason: format!("proportions weights: {e}"),
        };
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| bad(e.to_string()))?;
        let h = st
            .tensor("l1.weight")
            .map_err(|e| bad(format!("l1.weight: {e}")))?
            .shape()
            .first()
            .copied()
            .unwrap_or(0);
        let [margin] = read_tensor(&st, MARGIN_TENSOR, &[1]).map_err(bad)?[..] else {
            return Err(bad(format!("{MARGIN_TENSOR} is not one number")));
        };
        if h == 0 || h > 4096 || !(margin >= 0.0) {
            return Err(bad(format!("width {h} or margin {margin} out of range")));
        }
        let config = Config { hidden: h, margin };
        let dense = |name: &str, inp: usize, out: usize| -> std::result::Result<Dense, String> {
            Ok(Dense::new(
                read_tensor(&st, &format!("{name}.weight"), &[out, inp])?,
                Some(read_tensor(&st, &format!("{name}.bias"), &[out])?),
                inp,
                out,
            ))
        };
        let layers = [
            dense("l1", FEATURES, h).map_err(bad)?,
            dense("l2", h, h).map_err(bad)?,
            dense("l3", h, STRETCHES.len()).map_err(bad)?,
        ];
        let mean = read_tensor(&st, "input.mean", &[FEATURES]).map_err(bad)?;
        let std = read_tensor(&st, "input.std", &[FEATURES]).map_err(bad)?;
        if std.iter().any(|&s| !(s > 0.0)) {
            return Err(bad("input.std has a value that is not positive".into()));
        }
        Ok(ProportionsNet {
            config,
            mean,
            std,
            layers,
        })
    }

    /// The shipped weights, read once.
    pub fn builtin() -> Result<&'static ProportionsNet> {
        static NET: OnceLock<std::result::Result<ProportionsNet, String>> = OnceLock::new();
        NET.get_or_init(|| ProportionsNet::from_safetensors(BUILTIN).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| Error::Solver(e.clone()))
    }

    /// The configuration (the margin is the one chosen on val).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// What the training run recorded in the weight file `bytes` (empty when it has no metadata); the loaded
    /// network keeps only what inference needs.
    pub fn metadata(bytes: &[u8]) -> HashMap<String, String> {
        safetensors::SafeTensors::read_metadata(bytes)
            .ok()
            .and_then(|(_, m)| m.metadata().clone())
            .unwrap_or_default()
    }

    /// The shipped weights' file (`crate/weights/proportions.safetensors`), for [`ProportionsNet::metadata`].
    pub fn builtin_bytes() -> &'static [u8] {
        BUILTIN
    }

    /// Per stretch of [`STRETCHES`], the predicted artist_rmse relative to that of no stretch, for the
    /// [`features`] of one chart.
    pub fn predict(&self, features: &[f32; FEATURES]) -> Vec<f32> {
        let mut x = [0f32; FEATURES];
        for (v, (f, (m, s))) in x
            .iter_mut()
            .zip(features.iter().zip(self.mean.iter().zip(&self.std)))
        {
            *v = (f - m) / s;
        }
        // one row: the small-product path (gemm's packing would cost more than the product)
        // (the first hidden layer's buffer, as wide as the output or wider, takes the output)
        let (mut h, mut g) = (Vec::new(), Vec::new());
        self.layers[0].apply_into(&x, 1, &mut h);
        h.iter_mut().for_each(|v| *v = relu(*v));
        self.layers[1].apply_into(&h, 1, &mut g);
        g.iter_mut().for_each(|v| *v = relu(*v));
        self.layers[2].apply_into(&g, 1, &mut h);
        h
    }

    /// The index into [`STRETCHES`] of the stretch to apply given the predictions `pred`
    /// ([`ProportionsNet::predict`]) and a `margin`: the lowest prediction's, when it is below that of none by
    /// more than `margin`; else [`NO_STRETCH`].
    pub fn choice(pred: &[f32], margin: f32) -> usize {
        let best = (0..pred.len().min(STRETCHES.len()))
            .filter(|&k| pred[k].is_finite())
            .min_by(|&a, &b| pred[a].total_cmp(&pred[b]));
        match best {
            Some(k) if pred[NO_STRETCH] - pred[k] > margin => k,
            _ => NO_STRETCH,
        }
    }

    /// The stretch of [`ProportionsNet::choice`] (0 for none).
    pub fn decide(pred: &[f32], margin: f32) -> f64 {
        STRETCHES[Self::choice(pred, margin)]
    }

    /// [`ProportionsNet::decide`] on the chart's predictions with the weights' own margin.
    pub fn choose(&self, features: &[f32; FEATURES]) -> f64 {
        Self::decide(&self.predict(features), self.config.margin)
    }
}

/// Stretch the aligned layout `uv` of the chart `patch` as the model decides (module docs); the stretch
/// applied (0 for none, and when the built-in weights do not load).
pub fn apply(patch: &crate::Patch, uv: &mut [Vec2]) -> f64 {
    let Ok(net) = ProportionsNet::builtin() else {
        return 0.0;
    };
    let boundary = patch.loops().iter().map(Vec::len).sum();
    let s = net.choose(&features(
        patch.positions(),
        patch.triangles(),
        boundary,
        uv,
    ));
    if s != 0.0 {
        stretch(uv, s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w` by `h` grid of quads in the plane z = 0 (3D) with its layout `(x, y) · k` (u along x).
    fn strip(w: u32, h: u32) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Vec2>) {
        let mut p = Vec::new();
        for j in 0..=h {
            for i in 0..=w {
                p.push(Vec3::new(i as f32, j as f32 * 0.5, 0.0));
            }
        }
        let mut t = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let a = j * (w + 1) + i;
                t.push([a, a + 1, a + w + 2]);
                t.push([a, a + w + 2, a + w + 1]);
            }
        }
        let uv = p.iter().map(|q| Vec2::new(q.x, q.y)).collect();
        (p, t, uv)
    }

    #[test]
    fn features_read_the_layout_and_the_surface_without_units() {
        let (p, t, uv) = strip(8, 2);
        let f = features(&p, &t, 20, &uv);
        // box 8 x 1: ln 8, filled whole; 32 triangles, the 20 boundary edges given
        assert!(
            (f[0] - 8f32.ln()).abs() < 1e-5 && (f[1] - f[0]).abs() < 1e-6,
            "{f:?}"
        );
        assert!((f[2] - 32f32.ln()).abs() < 1e-5 && (f[3] - 20f32.ln()).abs() < 1e-5);
        assert!((f[4] - 1.0).abs() < 1e-5);
        // u runs along x, v along y; the normal is z
        assert!((f[5] - 1.0).abs() < 1e-5 && f[6].abs() < 1e-5 && (f[9] - 1.0).abs() < 1e-5);
        assert!((f[14] - 1.0).abs() < 1e-5 && (f[18] - 1.0).abs() < 1e-5);
        // height changes along v only: a large negative log ratio
        assert!(f[11] < -10.0);
        // the same chart in other units and turned in 3D about the up axis: the same numbers but for du/dv/normal
        let big: Vec<Vec3> = p.iter().map(|q| Vec3::new(0.0, q.y, q.x) * 100.0).collect();
        let uv100: Vec<Vec2> = uv.iter().map(|q| *q * 100.0).collect();
        let g = features(&big, &t, 20, &uv100);
        for k in [0, 1, 2, 3, 4, 11, 15, 16, 17, 18] {
            assert!(
                (f[k] - g[k]).abs() < 1e-3 * f[k].abs().max(1.0),
                "feature {k}: {} vs {}",
                f[k],
                g[k]
            );
        }
        // nothing usable: zeros, not NaN
        assert_eq!(features(&p, &[], 0, &uv), [0.0; FEATURES]);
        let mut nan = uv.clone();
        nan.iter_mut().for_each(|q| q.x = f32::NAN);
        assert_eq!(features(&p, &t, 20, &nan), [0.0; FEATURES]);
    }

    #[test]
    fn a_stretch_keeps_the_area_and_the_winding() {
        let (_, t, mut uv) = strip(5, 3);
        let area = |uv: &[Vec2]| -> Vec<f64> {
            t.iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| uv[i as usize].as_dvec2());
                    0.5 * (b - a).perp_dot(c - a)
                })
                .collect()
        };
        let before = area(&uv);
        stretch(&mut uv, 0.9);
        for (a, b) in before.iter().zip(area(&uv)) {
            assert!((a - b).abs() < 1e-5 * a.abs() && a.signum() == b.signum());
        }
        assert!((uv[5].x - 5.0 * 0.9f32.exp()).abs() < 1e-4);
    }

    #[test]
    fn the_decision_takes_the_lowest_prediction_beyond_the_margin() {
        let mut pred = vec![1.0f32; STRETCHES.len()];
        assert_eq!(ProportionsNet::decide(&pred, 0.0), 0.0);
        pred[3] = 0.9;
        pred[15] = 0.8;
        assert_eq!(ProportionsNet::decide(&pred, 0.1), STRETCHES[15]);
        assert_eq!(ProportionsNet::decide(&pred, 0.25), 0.0);
        pred[15] = f32::NAN;
        assert_eq!(ProportionsNet::decide(&pred, 0.05), STRETCHES[3]);
        assert!((STRETCHES[NO_STRETCH]).abs() < 1e-12 && (STRETCHES[20] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn the_builtin_weights_load_and_decide_within_the_candidates() {
        let net = ProportionsNet::builtin().unwrap();
        let meta = ProportionsNet::metadata(ProportionsNet::builtin_bytes());
        assert!(meta.contains_key("train_command") && meta.contains_key(CONFIG_KEY));
        let (p, t, uv) = strip(12, 1);
        let pred = net.predict(&features(&p, &t, 26, &uv));
        assert_eq!(pred.len(), STRETCHES.len());
        assert!(pred.iter().all(|x| x.is_finite()));
        let s = net.choose(&features(&p, &t, 26, &uv));
        assert!(STRETCHES.contains(&s));
    }
}
