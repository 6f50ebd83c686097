//! Flow matching: the seeded start distribution, the Euler sampler (inference, also in wasm), and — native
//! only — the boundary-weighted flow-matching loss (paper eq. 6) and the Model-in-the-Loop loss (eqs. 7-9).
//!
//! Conventions: a layout `x` is `[n, 2]` in chart-normalised units ([`crate::features`]); time runs from 0
//! (start) to 1 (layout); the OT path is `x_t = (1 - t) x_0 + t x_1` with target velocity `x_1 - x_0`. Every
//! chart's start is zero-mean (the network's output is), so the path stays zero-mean.
//!
//! ```text
//! dreamuv unwrap in.glb -o out.glb --method model --steps 8 --seed 1 --samples 4
//! ```

use serde::{Deserialize, Serialize};

use crate::features::ChartGraph;
use crate::infer::Fused;
use crate::model::{BatchData, FlowNet, Prior};
use crate::Result;

/// A small deterministic generator (SplitMix64 + Box-Muller): the same seed gives the same noise natively and
/// in the browser.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f32 {
        let u1 = ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let u2 = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
    }
}

/// Sampler settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SampleOptions {
    /// Euler steps. Default 4: the most that keeps a 10k-vertex mesh under 2 s in wasm; more steps are slightly
    /// closer to the artists (docs/results-steps.md). Valid: 1..=256.
    pub steps: usize,
    /// Seed of the start noise. Default 0.
    pub seed: u64,
    /// Scale of the start noise relative to the model's `noise_std`: 1 is the training distribution, 0 starts
    /// every chart at its prior (deterministic: the model's most likely layout). Default `None` = automatic:
    /// 0 for a prior-conditioned model, 1 for the noise prior (whose prior is a single point). Clamped to 0..=4.
    pub temperature: Option<f32>,
}

impl SampleOptions {
    /// The start-noise scale used for a model with this prior (see [`SampleOptions::temperature`]).
    pub fn temperature_for(&self, prior: Prior) -> f32 {
        match self.temperature {
            Some(t) if t.is_finite() => t.clamp(0.0, 4.0),
            _ => match prior {
                Prior::Lscm => 0.0,
                Prior::Noise => 1.0,
            },
        }
    }
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            steps: 4,
            seed: 0,
            temperature: None,
        }
    }
}

/// The start `x_0` for each chart: `noise_std · ε` (zero-mean per chart), plus the LSCM prior when the model
/// is prior-conditioned. Flat `[n_total, 2]` over the charts in order.
pub fn start(graphs: &[&ChartGraph], prior: Prior, noise_std: f32, rng: &mut Rng) -> Vec<[f32; 2]> {
    let mut out = Vec::with_capacity(graphs.iter().map(|g| g.n).sum());
    for g in graphs {
        let eps: Vec<[f32; 2]> = (0..g.n)
            .map(|_| [rng.normal() * noise_std, rng.normal() * noise_std])
            .collect();
        let mean = eps
            .iter()
            .fold([0.0f32; 2], |a, e| [a[0] + e[0], a[1] + e[1]]);
        let m = [mean[0] / g.n.max(1) as f32, mean[1] / g.n.max(1) as f32];
        for (i, e) in eps.iter().enumerate() {
            let base = if prior == Prior::Lscm {
                g.prior[i]
            } else {
                [0.0, 0.0]
            };
            out.push([base[0] + e[0] - m[0], base[1] + e[1] - m[1]]);
        }
    }
    out
}

/// Integrate `dx/dt = v_θ(x, t)` from the start to `t = 1` with `opts.steps` Euler steps for every chart in
/// `graphs` (one batch). `progress(step, steps)` is called after each step. Returns each chart's layout in
/// normalised units.
pub fn sample(
    model: &FlowNet,
    graphs: &[&ChartGraph],
    opts: &SampleOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Vec<[f32; 2]>>> {
    if graphs.is_empty() {
        return Ok(Vec::new());
    }
    let steps = opts.steps.clamp(1, 256);
    let net = Fused::new(model)?;
    let batch = BatchData::new(graphs, &model.cfg)?;
    let mut rng = Rng::new(opts.seed);
    let temperature = opts.temperature_for(model.cfg.prior);
    let x0 = start(
        graphs,
        model.cfg.prior,
        model.cfg.noise_std * temperature,
        &mut rng,
    );
    let e = net.embed(&batch);
    let mut flat: Vec<f32> = x0.concat();
    let dt = 1.0 / steps as f32;
    for s in 0..steps {
        let t = vec![s as f32 * dt; batch.charts];
        let v = net.velocity(&e, &batch, &flat, &t);
        flat.iter_mut().zip(&v).for_each(|(x, v)| *x += v * dt);
        progress(s + 1, steps);
    }
    let mut out = Vec::with_capacity(graphs.len());
    let mut at = 0;
    for g in graphs {
        out.push(
            (0..g.n)
                .map(|i| [flat[2 * (at + i)], flat[2 * (at + i) + 1]])
                .collect(),
        );
        at += g.n;
    }
    Ok(out)
}

/// Group items (in `order`) into batches whose sizes (`size(i)`, vertices) add up to at most `budget`; an
/// item larger than the budget forms a batch of its own. Used by sampling and training alike.
pub fn batches(order: &[usize], size: impl Fn(usize) -> usize, budget: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let (mut cur, mut n) = (Vec::new(), 0usize);
    for &i in order {
        let v = size(i);
        if !cur.is_empty() && n + v > budget {
            out.push(std::mem::take(&mut cur));
            n = 0;
        }
        cur.push(i);
        n += v;
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Boundary weights of the loss (paper: `w_b = 1.0`, `w_* = 0.1`).
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossWeights {
    /// Weight of boundary vertices.
    pub boundary: f32,
    /// Weight of interior vertices.
    pub interior: f32,
}

#[cfg(not(target_arch = "wasm32"))]
impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            boundary: 1.0,
            interior: 0.1,
        }
    }
}

/// Training-only losses.
#[cfg(not(target_arch = "wasm32"))]
pub mod loss {
    use super::*;
    use crate::model::GraphBatch;
    use candle_core::{Device, Tensor};

    /// Per-vertex weights `[n]` from the charts' boundary flags.
    pub fn vertex_weights(
        graphs: &[&ChartGraph],
        w: LossWeights,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        let v: Vec<f32> = graphs
            .iter()
            .flat_map(|g| {
                g.boundary
                    .iter()
                    .map(move |&b| if b > 0.5 { w.boundary } else { w.interior })
            })
            .collect();
        let n = v.len();
        Tensor::from_vec(v, n, dev)
    }

    /// `Σ_i w_i |a_i - b_i|² / Σ_i w_i` (a normalised form of eq. 6's sum, so the scale does not depend on the
    /// batch size).
    pub fn weighted_mse(a: &Tensor, b: &Tensor, w: &Tensor) -> candle_core::Result<Tensor> {
        let err = a.sub(b)?.sqr()?.sum(1)?;
        err.mul(w)?.sum_all()?.broadcast_div(&w.sum_all()?)
    }

    fn lerp(g: &GraphBatch, x0: &Tensor, x1: &Tensor, t: &Tensor) -> candle_core::Result<Tensor> {
        let tv = t.index_select(&g.chart, 0)?.unsqueeze(1)?;
        x0.broadcast_mul(&(tv.ones_like()? - &tv)?)?
            .add(&x1.broadcast_mul(&tv)?)
    }

    /// Boundary-weighted flow matching (eq. 6): regress `v_θ(x_t, t)` onto `x_1 - x_0`.
    pub fn flow_matching(
        model: &FlowNet,
        g: &GraphBatch,
        x0: &Tensor,
        x1: &Tensor,
        t: &Tensor,
        w: &Tensor,
    ) -> candle_core::Result<Tensor> {
        let xt = lerp(g, x0, x1, t)?;
        let v = model.forward(g, &xt, t)?;
        weighted_mse(&v, &x1.sub(x0)?, w)
    }

    /// Model-in-the-Loop (eqs. 7-9): the EMA model steps from `t1` to `t2` (no gradient), the active model
    /// predicts to `t = 1` from there, and the boundary-weighted loss compares with `x_1`.
    #[allow(clippy::too_many_arguments)]
    pub fn model_in_the_loop(
        active: &FlowNet,
        ema: &FlowNet,
        g: &GraphBatch,
        x0: &Tensor,
        x1: &Tensor,
        t1: &Tensor,
        t2: &Tensor,
        w: &Tensor,
    ) -> candle_core::Result<Tensor> {
        let xt1 = lerp(g, x0, x1, t1)?;
        let dt = t2.sub(t1)?.index_select(&g.chart, 0)?.unsqueeze(1)?;
        let v_ema = ema.forward(g, &xt1, t1)?.detach();
        let xt2 = xt1.add(&v_ema.broadcast_mul(&dt)?)?.detach();
        let rest = (t2.ones_like()? - t2)?
            .index_select(&g.chart, 0)?
            .unsqueeze(1)?;
        let x1_hat = xt2.add(&active.forward(g, &xt2, t2)?.broadcast_mul(&rest)?)?;
        weighted_mse(&x1_hat, x1, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_roughly_standard_normal() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        let xs: Vec<f32> = (0..20000).map(|_| a.normal()).collect();
        assert!(xs
            .iter()
            .zip((0..20000).map(|_| b.normal()))
            .all(|(x, y)| *x == y));
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / xs.len() as f32;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "mean {mean} var {var}"
        );
        assert_ne!(Rng::new(1).next_u64(), Rng::new(2).next_u64());
    }
}
