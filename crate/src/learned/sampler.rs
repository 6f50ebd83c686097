//! Sampling the flow: the seeded start distribution and the Euler sampler (inference, natively and in wasm),
//! generic over the network ([`VelocityField`]), and the vertex-budget batching that sampling and training share.
//!
//! Conventions: a layout `x` is `[n, 2]` in chart-normalised units ([`super::features`]); time runs from 0
//! (start) to 1 (layout); the OT path is `x_t = (1 - t) x_0 + t x_1` with target velocity `x_1 - x_0`. Every
//! chart's start is zero-mean (the network's output is), so the path stays zero-mean.
//!
//! | item | what |
//! |---|---|
//! | [`Rng`] | SplitMix64 + Box-Muller: the same noise natively and in the browser |
//! | [`SampleOptions`] | steps, seed, temperature |
//! | [`start`] | the start `x_0` of each chart (noise, plus the LSCM prior for a prior-conditioned model) |
//! | [`sample`] | Euler integration of `dx/dt = v_θ(x, t)` with any [`VelocityField`] |
//! | [`batches`] | many charts per batch under a vertex budget |
//!
//! ```text
//! dreamuv unwrap in.glb -o out.glb --method model --steps 8 --seed 1 --samples 4
//! ```

use serde::{Deserialize, Serialize};

#[cfg(feature = "learned")]
use super::features::ChartGraph;
#[cfg(feature = "learned")]
use super::model::{BatchData, Prior};
#[cfg(feature = "learned")]
use super::VelocityField;
#[cfg(feature = "learned")]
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
    /// Shuffle `v` in place (Fisher-Yates, from the last element down): the batch order of every trainer.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            v.swap(i, j);
        }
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
    /// Euler steps. Default 2: on val, `model+rectify` is closer to the artists at 2 steps than at 4 (and at
    /// half the cost); 8 and more are slightly closer still, at 4x the cost and more (docs/results-steps.md).
    /// Valid: 1..=256.
    pub steps: usize,
    /// Seed of the start noise. Default 0.
    pub seed: u64,
    /// Scale of the start noise relative to the model's `noise_std`: 1 is the training distribution, 0 starts
    /// every chart at its prior (deterministic: the model's most likely layout). Default `None` = automatic:
    /// 0 for a prior-conditioned model, 1 for the noise prior (whose prior is a single point). Clamped to 0..=4.
    pub temperature: Option<f32>,
}

#[cfg(feature = "learned")]
impl SampleOptions {
    /// The start-noise scale used for a model with this prior (see [`SampleOptions::temperature`]).
    pub fn temperature_for(&self, prior: Prior) -> f32 {
        match self.temperature {
            Some(t) if t.is_finite() => t.clamp(0.0, 4.0),
            _ => match prior {
                Prior::Lscm | Prior::Straight => 0.0,
                Prior::Noise => 1.0,
            },
        }
    }
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            steps: 2,
            seed: 0,
            temperature: None,
        }
    }
}

#[cfg(feature = "learned")]
/// The start `x_0` for each chart: `noise_std · ε` (zero-mean per chart), plus the classical prior when the model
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
            let base = if prior.conditioned() {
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
/// `graphs` (one batch), with the network `net` (the fused path, [`super::Fused`], or the candle graph,
/// `FlowNet` with the `train` feature). `progress(step, steps)` is called after each step. Returns each chart's layout in
/// normalised units.
#[cfg(feature = "learned")]
pub fn sample<V: VelocityField>(
    net: &V,
    graphs: &[&ChartGraph],
    opts: &SampleOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Vec<[f32; 2]>>> {
    if graphs.is_empty() {
        return Ok(Vec::new());
    }
    let steps = opts.steps.clamp(1, 256);
    let cfg = net.config();
    let batch = BatchData::new(graphs, cfg)?;
    let mut rng = Rng::new(opts.seed);
    let temperature = opts.temperature_for(cfg.prior);
    let x0 = start(graphs, cfg.prior, cfg.noise_std * temperature, &mut rng);
    let e = net.embed(&batch)?;
    let mut flat: Vec<f32> = x0.concat();
    let dt = 1.0 / steps as f32;
    for s in 0..steps {
        let t = vec![s as f32 * dt; batch.charts];
        let v = net.velocity(&e, &batch, &flat, &t)?;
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
