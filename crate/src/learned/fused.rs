//! Fused, forward-only inference of the flow network: the sampler's fast path, natively and in wasm, with no
//! candle.
//!
//! The candle network (`FlowNet`, feature `train`) is what trains: every op is differentiable, and each
//! elementwise step of a block allocates a `[n, K, width]` tensor. Sampling needs no gradient, so [`Fused`]
//! runs the same network on plain row-major `f32` slices, its weights read straight from the safetensors file
//! (the same tensor names): the linear layers go through [`Dense`] (`gemm`'s f32 kernels, simd128 in wasm),
//! and everything between them is one loop per stage — adaptive layer norm, EdgeConv's gather + add + ReLU +
//! masked mean, neighbour attention's logits + masked softmax + weighted sum, GELU, pooling — with no
//! intermediate per-neighbour tensor. The arithmetic is the candle model's, term for term (`tests/model.rs`
//! checks the two agree to float rounding); only the order of some sums differs.
//!
//! | item | what |
//! |---|---|
//! | [`Fused::from_safetensors`] | read f16/f32 weights and their [`Config`] (once per weights: [`super::Model`] holds one) |
//! | `Fused::new` | copy the weights out of a candle `FlowNet` (feature `train`) |
//! | [`VelocityField::embed`] | the static embedding, once per batch |
//! | [`VelocityField::velocity`] | `v_θ(x_t, t)` for a batch ([`BatchData`]), zero-mean per chart |

use super::model::{read_config, BatchData, Config};
use super::VelocityField;
use crate::dense::{max, read_tensor, relu, Dense};
use crate::{Error, Result};

/// One linear layer of the network.
type Lin = Dense;

struct Block {
    modulation: Lin,
    edge_a: Lin,
    edge_b: Lin,
    edge_out: Lin,
    qkv: Lin,
    attn_out: Lin,
    mlp_in: Lin,
    mlp_out: Lin,
}

/// The flow network's weights, laid out for the fused forward pass.
pub struct Fused {
    /// The configuration of the network.
    pub cfg: Config,
    embed_static: Lin,
    embed_x: Lin,
    time_in: Lin,
    time_out: Lin,
    blocks: Vec<Block>,
    pool_score: Lin,
    pool_fuse: Lin,
    head: Lin,
    skip: Lin,
}

fn silu(x: f32) -> f32 {
    x / (1.0 + exp(-x))
}

/// GELU with the error function, as candle's `gelu_erf` ([`erf`] in place of `libm::erff`: within 1e-6).
fn gelu_erf(x: f32) -> f32 {
    (erf(x * std::f32::consts::FRAC_1_SQRT_2) + 1.0) * 0.5 * x
}

/// `e^x` in f32 without branches, so that loops over activations vectorise: `2^k e^r` with
/// `k = round(x / ln 2)` and `r = x - k ln 2` (ln 2 in two parts, so `r` is exact to f32), `e^r` by its
/// Taylor series to degree 7 (`|r| <= ln 2 / 2`). Relative error within 3e-7 of `f32::exp`; `x` is clamped
/// to `[-87, 88]` (below, the result is the smallest normal value's order instead of a subnormal or zero,
/// which no use here can tell apart), NaN stays NaN.
#[inline]
pub(crate) fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // adding and subtracting 1.5 * 2^23 rounds to the nearest integer (ties to even) for |v| < 2^22
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    // `shifted` is 1.5 * 2^23 + k, so its bits are those of 1.5 * 2^23 plus k: the integer k without a
    // float-to-integer conversion (whose saturating semantics keep x86 loops scalar)
    let shifted = x * std::f32::consts::LOG2_E + ROUND;
    let k = shifted - ROUND;
    let r = x - k * LN2_HI - k * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r / 5040.0))))));
    let k_int = shifted.to_bits().wrapping_sub(ROUND.to_bits());
    p * f32::from_bits(k_int.wrapping_add(127) << 23)
}

/// The error function in f32 (Abramowitz and Stegun 7.1.26: `1 - poly(t) e^{-x^2}`, `t = 1 / (1 + p|x|)`,
/// odd in `x`), with [`exp`]: absolute error within 1e-6 of `libm::erff` (the formula's own 1.5e-7 and
/// f32 rounding).
#[inline]
pub(crate) fn erf(x: f32) -> f32 {
    let a = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * a);
    let poly = t
        * (0.254_829_6
            + t * (-0.284_496_74 + t * (1.421_413_8 + t * (-1.453_152 + t * 1.061_405_4))));
    let y = 1.0 - poly * exp(-a * a);
    y.copysign(x)
}

/// Layer norm of one row without affine parameters, as `model::norm`.
fn norm_row(x: &[f32], out: &mut [f32]) {
    let w = x.len() as f32;
    let mean = x.iter().sum::<f32>() / w;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / w;
    let inv = 1.0 / (var + 1e-5).sqrt();
    out.iter_mut()
        .zip(x)
        .for_each(|(o, v)| *o = (v - mean) * inv);
}

/// Neighbour slots whose attention logits are summed side by side.
const SLOTS: usize = 8;

/// Rows side by side in [`norm_rows`].
const ROWS: usize = 8;

/// [`norm_row`] of every `w`-wide row of `x` into `out`, with the same arithmetic: each row's sums still run
/// in order (from -0.0, as `Iterator::sum`), but [`ROWS`] rows at a time, so that the additions form
/// independent chains the processor overlaps instead of one chain of `w` dependent additions.
fn norm_rows(x: &[f32], out: &mut [f32], w: usize) {
    let n = x.len() / w;
    let full = n / ROWS * ROWS;
    for v in (0..full).step_by(ROWS) {
        let x = &x[v * w..(v + ROWS) * w];
        let mut sum = [-0.0f32; ROWS];
        for j in 0..w {
            for (i, s) in sum.iter_mut().enumerate() {
                *s += x[i * w + j];
            }
        }
        let mean = sum.map(|s| s / w as f32);
        let mut var = [-0.0f32; ROWS];
        for j in 0..w {
            for (i, s) in var.iter_mut().enumerate() {
                let d = x[i * w + j] - mean[i];
                *s += d * d;
            }
        }
        let out = &mut out[v * w..(v + ROWS) * w];
        for i in 0..ROWS {
            let inv = 1.0 / (var[i] / w as f32 + 1e-5).sqrt();
            out[i * w..(i + 1) * w]
                .iter_mut()
                .zip(&x[i * w..(i + 1) * w])
                .for_each(|(o, v)| *o = (v - mean[i]) * inv);
        }
    }
    for v in full..n {
        norm_row(&x[v * w..(v + 1) * w], &mut out[v * w..(v + 1) * w]);
    }
}

impl Fused {
    /// Load f16/f32 safetensors bytes (the tensor names of the candle network's variables); the config comes
    /// from the file's metadata (`"config"`), or `cfg` when given. Every tensor's shape is checked against it.
    pub fn from_safetensors(bytes: &[u8], cfg: Option<&Config>) -> Result<Fused> {
        let cfg = match cfg {
            Some(c) => c.clone(),
            None => read_config(bytes)?,
        };
        cfg.validate()?;
        let st =
            safetensors::SafeTensors::deserialize(bytes).map_err(|e| Error::InvalidOption {
                name: "weights",
                reason: format!("not a safetensors file: {e}"),
            })?;
        let mismatch = |e: String| Error::InvalidOption {
            name: "weights",
            reason: format!("weights do not match the config: {e}"),
        };
        // `name.weight` `[out, in]` and, when `bias`, `name.bias` `[out]`
        let lin = |name: &str, inp: usize, out: usize, bias: bool| -> Result<Lin> {
            let w = read_tensor(&st, &format!("{name}.weight"), &[out, inp]).map_err(mismatch)?;
            let b = match bias {
                true => Some(read_tensor(&st, &format!("{name}.bias"), &[out]).map_err(mismatch)?),
                false => None,
            };
            Ok(Dense::new(w, b, inp, out))
        };
        let w = cfg.width;
        let blocks = (0..cfg.depth)
            .map(|i| {
                let p = |s: &str| format!("block{i}.{s}");
                Ok(Block {
                    modulation: lin(&p("modulation"), w, 6 * w, true)?,
                    edge_a: lin(&p("edge.a"), w, w, true)?,
                    edge_b: lin(&p("edge.b"), w, w, false)?,
                    edge_out: lin(&p("edge.out"), w, w, true)?,
                    qkv: lin(&p("attn.qkv"), w, 3 * w, true)?,
                    attn_out: lin(&p("attn.out"), w, w, true)?,
                    mlp_in: lin(&p("mlp_in"), w, 2 * w, true)?,
                    mlp_out: lin(&p("mlp_out"), 2 * w, w, true)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Fused {
            embed_static: lin("embed_static", cfg.input_dim(), w, true)?,
            embed_x: lin("embed_x", 2, w, false)?,
            time_in: lin("time_in", 2 * cfg.time_freqs, w, true)?,
            time_out: lin("time_out", w, w, true)?,
            blocks,
            pool_score: lin("pool_score", w, 1, true)?,
            pool_fuse: lin("pool_fuse", w, w, true)?,
            head: lin("head", w, 2, true)?,
            skip: lin("skip", w, 1, true)?,
            cfg,
        })
    }

    /// Copy the weights of a candle network.
    #[cfg(feature = "train")]
    pub fn new(net: &super::FlowNet) -> Result<Fused> {
        use candle_nn::Linear;
        fn lin(l: &Linear) -> candle_core::Result<Lin> {
            let (out, inp) = l.weight().dims2()?;
            Ok(Dense::new(
                l.weight().flatten_all()?.to_vec1::<f32>()?,
                l.bias()
                    .map(|b| b.flatten_all()?.to_vec1::<f32>())
                    .transpose()?,
                inp,
                out,
            ))
        }
        let build = || -> candle_core::Result<Fused> {
            Ok(Fused {
                cfg: net.cfg.clone(),
                embed_static: lin(&net.embed_static)?,
                embed_x: lin(&net.embed_x)?,
                time_in: lin(&net.time_in)?,
                time_out: lin(&net.time_out)?,
                blocks: net
                    .blocks
                    .iter()
                    .map(|b| {
                        Ok(Block {
                            modulation: lin(&b.modulation)?,
                            edge_a: lin(&b.edge.a)?,
                            edge_b: lin(&b.edge.b)?,
                            edge_out: lin(&b.edge.out)?,
                            qkv: lin(&b.attn.qkv)?,
                            attn_out: lin(&b.attn.out)?,
                            mlp_in: lin(&b.mlp_in)?,
                            mlp_out: lin(&b.mlp_out)?,
                        })
                    })
                    .collect::<candle_core::Result<_>>()?,
                pool_score: lin(&net.pool_score)?,
                pool_fuse: lin(&net.pool_fuse)?,
                head: lin(&net.head)?,
                skip: lin(&net.skip)?,
            })
        };
        build().map_err(super::net::ce)
    }

    /// Adaptive layer norm: `norm(h) * (1 + scale) + shift`, scale/shift pair `i` of the chart's modulation.
    fn ada(&self, h: &[f32], m: &[f32], d: &BatchData, i: usize) -> Vec<f32> {
        let w = self.cfg.width;
        let mut out = vec![0f32; h.len()];
        norm_rows(h, &mut out, w);
        for v in 0..d.n {
            let row = &mut out[v * w..(v + 1) * w];
            let mc = &m[d.chart[v] as usize * 6 * w..][..6 * w];
            let (scale, shift) = (&mc[2 * i * w..][..w], &mc[(2 * i + 1) * w..][..w]);
            for j in 0..w {
                row[j] = row[j] * (scale[j] + 1.0) + shift[j];
            }
        }
        out
    }

    /// EdgeConv: masked mean over neighbours of `relu((A - B) x_i + a + B x_j)`, then the projection. Never
    /// inlined (nor is [`Fused::attention`]): each runs once per block and step, and a browser's wasm engine
    /// uses the optimised code of a function from its next call on.
    #[inline(never)]
    fn edge(&self, b: &Block, x: &[f32], d: &BatchData) -> Vec<f32> {
        let (w, k) = (self.cfg.width, d.k);
        let bx = b.edge_b.apply(x, d.n);
        let ax = b.edge_a.apply(x, d.n);
        let mut agg = vec![0f32; d.n * w];
        let mut p = vec![0f32; w];
        for v in 0..d.n {
            for j in 0..w {
                p[j] = ax[v * w + j] - bx[v * w + j];
            }
            let row = &mut agg[v * w..(v + 1) * w];
            for s in 0..k {
                if d.mask[v * k + s] == 0.0 {
                    continue;
                }
                let nb = &bx[d.nbr[v * k + s] as usize * w..][..w];
                for j in 0..w {
                    row[j] += relu(nb[j] + p[j]);
                }
            }
            let c = d.inv_count[v];
            row.iter_mut().for_each(|r| *r *= c);
        }
        b.edge_out.apply(&agg, d.n)
    }

    /// Multi-head attention of each vertex over its neighbour slots (masked softmax), then the projection.
    #[inline(never)]
    fn attention(&self, b: &Block, x: &[f32], d: &BatchData) -> Vec<f32> {
        let (w, k, heads) = (self.cfg.width, d.k, self.cfg.heads);
        let dh = w / heads;
        let scale = 1.0 / (dh as f32).sqrt();
        let qkv = b.qkv.apply(x, d.n);
        let mut o = vec![0f32; d.n * w];
        let mut logit = vec![0f32; k];
        for v in 0..d.n {
            let q = &qkv[v * 3 * w..][..w];
            for h in 0..heads {
                let qh = &q[h * dh..(h + 1) * dh];
                // the slots' dot products [`SLOTS`] at a time, side by side, each summed in order (from
                // -0.0, as `Iterator::sum`): independent chains in registers instead of one
                for first in (0..k).step_by(SLOTS) {
                    let m = SLOTS.min(k - first);
                    let keys: [&[f32]; SLOTS] = std::array::from_fn(|i| {
                        let nb = d.nbr[v * k + first + i.min(m - 1)] as usize;
                        &qkv[nb * 3 * w + w + h * dh..][..dh]
                    });
                    let mut dot = [-0.0f32; SLOTS];
                    for (j, &qj) in qh.iter().enumerate() {
                        for i in 0..SLOTS {
                            dot[i] += keys[i][j] * qj;
                        }
                    }
                    logit[first..first + m].copy_from_slice(&dot[..m]);
                }
                for s in 0..k {
                    logit[s] = logit[s] * scale + (d.mask[v * k + s] - 1.0) * 1e4;
                }
                let shift = logit.iter().copied().fold(f32::NEG_INFINITY, max);
                let mut den = 0f32;
                for s in 0..k {
                    logit[s] = exp(logit[s] - shift) * d.mask[v * k + s];
                    den += logit[s];
                }
                let den = den + 1e-9;
                let oh = &mut o[v * w + h * dh..][..dh];
                for s in 0..k {
                    let a = logit[s] / den;
                    if a == 0.0 {
                        continue;
                    }
                    let nb = d.nbr[v * k + s] as usize;
                    let vh = &qkv[nb * 3 * w + 2 * w + h * dh..][..dh];
                    oh.iter_mut().zip(vh).for_each(|(o, v)| *o += a * v);
                }
            }
        }
        b.attn_out.apply(&o, d.n)
    }
}

impl VelocityField for Fused {
    /// The static embedding `[n, width]`, row-major.
    type Embedding = Vec<f32>;

    fn config(&self) -> &Config {
        &self.cfg
    }

    /// The static embedding `[n, width]` of a batch (reused for every Euler step).
    fn embed(&self, d: &BatchData) -> Result<Vec<f32>> {
        Ok(self.embed_static.apply(&d.features, d.n))
    }

    /// Velocity `[n, 2]` at `x` (`[n, 2]`) and per-chart times `t`, given the embedding `e`. Zero mean per
    /// chart. The same function as the candle network's `FlowNet::forward_embedded`.
    fn velocity(&self, e: &Vec<f32>, d: &BatchData, x: &[f32], t: &[f32]) -> Result<Vec<f32>> {
        let (w, n, charts) = (self.cfg.width, d.n, d.charts);
        let f = self.cfg.time_freqs;
        let freqs: Vec<f32> = (0..f)
            .map(|i| std::f32::consts::PI * 2f32.powf(6.0 * i as f32 / f as f32))
            .collect();
        let mut tf = vec![0f32; charts * 2 * f];
        for (c, &tc) in t.iter().enumerate().take(charts) {
            for (i, fr) in freqs.iter().enumerate() {
                tf[c * 2 * f + i] = (tc * fr).sin();
                tf[c * 2 * f + f + i] = (tc * fr).cos();
            }
        }
        let mut c = self.time_in.apply(&tf, charts);
        c.iter_mut().for_each(|v| *v = silu(*v));
        let mut c = self.time_out.apply(&c, charts);
        c.iter_mut().for_each(|v| *v = silu(*v));
        let mut h = self.embed_x.apply(x, n);
        h.iter_mut().zip(e).for_each(|(h, e)| *h += e);
        for b in &self.blocks {
            let m = b.modulation.apply(&c, charts);
            let y = self.edge(b, &self.ada(&h, &m, d, 0), d);
            h.iter_mut().zip(&y).for_each(|(h, y)| *h += y);
            let y = self.attention(b, &self.ada(&h, &m, d, 1), d);
            h.iter_mut().zip(&y).for_each(|(h, y)| *h += y);
            let mut z = b.mlp_in.apply(&self.ada(&h, &m, d, 2), n);
            z.iter_mut().for_each(|v| *v = gelu_erf(*v));
            let y = b.mlp_out.apply(&z, n);
            h.iter_mut().zip(&y).for_each(|(h, y)| *h += y);
        }
        // attention pooling per chart (one global shift, as in the candle model)
        let s = self.pool_score.apply(&h, n);
        let shift = s.iter().copied().fold(f32::NEG_INFINITY, max);
        let mut den = vec![0f32; charts];
        let mut num = vec![0f32; charts * w];
        for v in 0..n {
            let a = exp(s[v] - shift);
            let ch = d.chart[v] as usize;
            den[ch] += a;
            num[ch * w..(ch + 1) * w]
                .iter_mut()
                .zip(&h[v * w..(v + 1) * w])
                .for_each(|(p, h)| *p += h * a);
        }
        for ch in 0..charts {
            let dd = den[ch] + 1e-12;
            num[ch * w..(ch + 1) * w].iter_mut().for_each(|p| *p /= dd);
        }
        let fuse = self.pool_fuse.apply(&num, charts);
        for v in 0..n {
            let ch = d.chart[v] as usize;
            h[v * w..(v + 1) * w]
                .iter_mut()
                .zip(&fuse[ch * w..(ch + 1) * w])
                .for_each(|(h, f)| *h += f);
        }
        let mut hn = vec![0f32; n * w];
        norm_rows(&h, &mut hn, w);
        let skip = self.skip.apply(&c, charts);
        let mut vel = self.head.apply(&hn, n);
        let mut mean = vec![0f32; charts * 2];
        for v in 0..n {
            let ch = d.chart[v] as usize;
            for j in 0..2 {
                vel[2 * v + j] += x[2 * v + j] * skip[ch];
                mean[2 * ch + j] += vel[2 * v + j];
            }
        }
        for v in 0..n {
            let ch = d.chart[v] as usize;
            for j in 0..2 {
                vel[2 * v + j] -= mean[2 * ch + j] * d.inv_chart_size[ch];
            }
        }
        Ok(vel)
    }
}

#[cfg(test)]
mod tests {
    use super::{erf, exp, norm_row, norm_rows, ROWS};

    #[test]
    fn rows_normalised_side_by_side_are_bit_for_bit_those_normalised_one_by_one() {
        let w = 64;
        // 2 * ROWS + 3 rows: full groups and a tail; values of mixed sign and scale, a row of -0.0
        let n = 2 * ROWS + 3;
        let mut x: Vec<f32> = (0..n * w)
            .map(|i| ((i * 2_654_435_761) % 1_000_003) as f32 / 1_000_003.0 - 0.5)
            .map(|v| v * (1.0 + 100.0 * v * v))
            .collect();
        x[3 * w..4 * w].fill(-0.0);
        let mut side = vec![0f32; n * w];
        norm_rows(&x, &mut side, w);
        let mut one = vec![0f32; n * w];
        for v in 0..n {
            norm_row(&x[v * w..(v + 1) * w], &mut one[v * w..(v + 1) * w]);
        }
        let bits = |a: &[f32]| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&side), bits(&one));
    }

    #[test]
    fn exp_and_erf_follow_the_library_functions() {
        let (mut worst_exp, mut worst_erf) = (0f32, 0f32);
        for i in -200_000..=200_000 {
            let x = i as f32 * 4.35e-4; // -87 .. 87
            let want = x.exp();
            worst_exp = worst_exp.max(((exp(x) - want) / want).abs());
            let y = i as f32 * 3e-5; // -6 .. 6
            worst_erf = worst_erf.max((erf(y) - libm::erff(y)).abs());
        }
        assert!(worst_exp < 3e-7, "exp: relative error {worst_exp}");
        assert!(worst_erf < 1e-6, "erf: absolute error {worst_erf}");
        assert_eq!(erf(0.0), 0.0);
        assert_eq!(erf(-10.0), -1.0);
        assert!(exp(f32::NAN).is_nan() && erf(f32::NAN).is_nan());
        assert!(exp(-1000.0) < 1e-37 && exp(-1000.0) >= 0.0);
    }
}
