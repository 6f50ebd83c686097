//! `FlowNet`: the DreamUV velocity network (candle), the same code for training, the CLI and the browser.
//!
//! Per vertex: the chart-normalised position, real spherical harmonics of the normal, the boundary flag (and,
//! in the prior-conditioned variant, the LSCM prior) are embedded once per chart; the current UV `x_t` is
//! embedded per step and added. A sinusoidal time embedding drives adaptive normalisation (scale/shift from
//! `t`) in every block. Each residual pre-norm block combines EdgeConv-style local aggregation over mesh
//! neighbours, multi-head graph attention over the same neighbours, and an MLP. Attention pooling gives a
//! per-chart vector that is fused back into the nodes before the linear head, plus a time-scaled linear skip
//! from `x_t`; the 2D velocity is made zero-mean per chart. Read [`FlowNet::forward`] beside the paper's "Models" paragraph.
//!
//! Weights: [`to_safetensors`] writes f16 safetensors (half the bytes; converted to f32 at load) and
//! [`FlowNet::from_safetensors`] reads them from bytes (wasm) — with the [`Config`] in the metadata.

use std::collections::HashMap;

use candle_core::{DType, Device, Module, Tensor, D};
use candle_nn::{linear, linear_no_bias, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

use super::features::{feature_dim, ChartGraph, Frame};
use super::VelocityField;
use crate::{Error, Result};

/// What the flow starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Prior {
    /// Pure Gaussian noise, no classical input: the paper's formulation.
    Noise,
    /// The LSCM layout is an input feature and the flow starts at LSCM plus noise of `noise_std`.
    #[default]
    Lscm,
    /// The `lscm+straighten` layout (the boundary model's straight runs, solved exactly:
    /// [`crate::straighten`]) is the input feature and the start, so the flow learns the artist's remaining
    /// stretch; the runs are kept straight on the sampled layout ([`ChartGraph::keep_runs`]).
    Straight,
}

impl Prior {
    /// Whether the flow is conditioned on (and starts at) a classical layout.
    pub fn conditioned(self) -> bool {
        self != Prior::Noise
    }
}

/// Model hyper-parameters, saved beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Config {
    /// Hidden width. Default 64.
    pub width: usize,
    /// Residual graph blocks. Default 4.
    pub depth: usize,
    /// Attention heads (must divide `width`). Default 4.
    pub heads: usize,
    /// Neighbour slots per vertex, self included. Default 8.
    pub k: usize,
    /// Spherical-harmonic degree of the normal encoding (0..=3). Default 2.
    pub sh_degree: usize,
    /// Sinusoidal frequencies of the time embedding. Default 16.
    pub time_freqs: usize,
    /// Start distribution and conditioning. Default [`Prior::Lscm`].
    pub prior: Prior,
    /// Frame of the learned layout. Default [`Frame::Prior`].
    pub frame: Frame,
    /// Standard deviation of the start noise in normalised units (charts have unit area). Default 0.3.
    pub noise_std: f32,
}

impl Default for Config {
    fn default() -> Self {
        Config::SMALL
    }
}

impl Config {
    /// The `small` preset (the default): 4 blocks of width 64, prior-conditioned.
    pub const SMALL: Config = Config {
        width: 64,
        depth: 4,
        heads: 4,
        k: 8,
        sh_degree: 2,
        time_freqs: 16,
        prior: Prior::Lscm,
        frame: Frame::Prior,
        noise_std: 0.3,
    };

    /// Named presets: `tiny` (32×2), `small` (64×4, the default), `base` (128×6), `straight` (64×4 on the
    /// straightened layout, [`Prior::Straight`]) and `paper` (64×4, pure noise prior in the artist's frame, the
    /// paper's formulation at small scale).
    pub fn preset(name: &str) -> Result<Config> {
        let small = Config::SMALL;
        match name {
            "tiny" => Ok(Config {
                width: 32,
                depth: 2,
                heads: 2,
                ..small
            }),
            "small" => Ok(small),
            "base" => Ok(Config {
                width: 128,
                depth: 6,
                heads: 8,
                ..small
            }),
            "straight" => Ok(Config {
                prior: Prior::Straight,
                ..small
            }),
            "paper" => Ok(Config {
                prior: Prior::Noise,
                frame: Frame::Artist,
                noise_std: 1.0,
                ..small
            }),
            _ => Err(Error::InvalidOption {
                name: "config",
                reason: format!(
                    "unknown preset {name:?}; use tiny, small, base, straight or paper"
                ),
            }),
        }
    }

    /// Reject configurations the model cannot build.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| {
            Err(Error::InvalidOption {
                name: "config",
                reason,
            })
        };
        if self.width == 0 || self.depth == 0 || self.heads == 0 || self.width % self.heads != 0 {
            return bad(format!(
                "width {} must be a positive multiple of heads {}",
                self.width, self.heads
            ));
        }
        if self.k < 2 || self.sh_degree > 3 || self.time_freqs == 0 {
            return bad("k >= 2, sh_degree <= 3 and time_freqs >= 1 are required".into());
        }
        if !(self.noise_std > 0.0 && self.noise_std.is_finite()) {
            return bad(format!("noise_std {} must be positive", self.noise_std));
        }
        Ok(())
    }

    /// Encode a chart for this model: with its LSCM prior, or its straightened one for [`Prior::Straight`].
    pub fn encode(&self, chart: &crate::charts::Patch) -> Result<ChartGraph> {
        match self.prior {
            Prior::Straight => super::features::encode_straight(chart, self.k),
            Prior::Lscm | Prior::Noise => super::features::encode(chart, self.k),
        }
    }

    /// Width of the static input features.
    pub fn input_dim(&self) -> usize {
        feature_dim(self.sh_degree, self.prior.conditioned())
    }
}

/// Candle errors become solver errors with context.
pub(crate) fn ce(e: candle_core::Error) -> Error {
    Error::Solver(format!("model: {e}"))
}

/// Many charts as one disconnected graph: the tensors a forward pass needs.
#[derive(Debug, Clone)]
pub struct GraphBatch {
    /// Vertices in the batch.
    pub n: usize,
    /// Charts in the batch.
    pub charts: usize,
    /// Neighbour slots per vertex.
    pub k: usize,
    /// `[n, input_dim]` static features.
    pub features: Tensor,
    /// `[n * k]` u32 neighbour indices into the batch.
    pub nbr: Tensor,
    /// `[n, k, 1]` neighbour mask.
    pub mask: Tensor,
    /// `[n, 1]` 1 / (real neighbours).
    pub inv_count: Tensor,
    /// `[n]` u32 chart index per vertex.
    pub chart: Tensor,
    /// `[charts, 1]` 1 / vertices per chart.
    pub inv_chart_size: Tensor,
}

/// A batch's raw arrays (row-major), before they become tensors: what [`super::Fused`] reads directly.
#[derive(Debug, Clone, Default)]
pub struct BatchData {
    /// Vertices in the batch.
    pub n: usize,
    /// Charts in the batch.
    pub charts: usize,
    /// Neighbour slots per vertex.
    pub k: usize,
    /// `[n * input_dim]` static features.
    pub features: Vec<f32>,
    /// `[n * k]` neighbour indices into the batch (masked slots point at a real vertex and carry mask 0).
    pub nbr: Vec<u32>,
    /// `[n * k]` neighbour mask (1 real, 0 padding).
    pub mask: Vec<f32>,
    /// `[n]` 1 / (real neighbours).
    pub inv_count: Vec<f32>,
    /// `[n]` chart index per vertex.
    pub chart: Vec<u32>,
    /// `[charts]` 1 / vertices per chart.
    pub inv_chart_size: Vec<f32>,
}

impl BatchData {
    /// Stack encoded charts into one batch.
    pub fn new(graphs: &[&ChartGraph], cfg: &Config) -> Result<BatchData> {
        let k = cfg.k;
        let mut d = BatchData {
            charts: graphs.len(),
            k,
            ..Default::default()
        };
        let mut base = 0u32;
        for (c, g) in graphs.iter().enumerate() {
            if g.k != k {
                return Err(Error::InvalidOption {
                    name: "k",
                    reason: format!("chart encoded with k={} but the model uses k={k}", g.k),
                });
            }
            d.features
                .extend(g.static_features(cfg.sh_degree, cfg.prior.conditioned()));
            d.nbr.extend(g.nbr.iter().map(|&j| j + base));
            d.mask.extend_from_slice(&g.mask);
            for i in 0..g.n {
                let cnt: f32 = g.mask[i * k..(i + 1) * k].iter().sum();
                d.inv_count.push(1.0 / cnt.max(1.0));
            }
            d.chart.extend(std::iter::repeat_n(c as u32, g.n));
            d.inv_chart_size.push(1.0 / g.n.max(1) as f32);
            base += g.n as u32;
        }
        d.n = base as usize;
        Ok(d)
    }
}

impl GraphBatch {
    /// Stack encoded charts into one batch on `dev`.
    pub fn new(graphs: &[&ChartGraph], cfg: &Config, dev: &Device) -> Result<GraphBatch> {
        GraphBatch::from_data(BatchData::new(graphs, cfg)?, cfg, dev)
    }

    /// The tensors of a [`BatchData`].
    pub fn from_data(d: BatchData, cfg: &Config, dev: &Device) -> Result<GraphBatch> {
        let (n, k, charts) = (d.n, d.k, d.charts);
        let t = || -> candle_core::Result<GraphBatch> {
            Ok(GraphBatch {
                n,
                charts,
                k,
                features: Tensor::from_vec(d.features, (n, cfg.input_dim()), dev)?,
                nbr: Tensor::from_vec(d.nbr, n * k, dev)?,
                mask: Tensor::from_vec(d.mask, (n, k, 1), dev)?,
                inv_count: Tensor::from_vec(d.inv_count, (n, 1), dev)?,
                chart: Tensor::from_vec(d.chart, n, dev)?,
                inv_chart_size: Tensor::from_vec(d.inv_chart_size, (charts, 1), dev)?,
            })
        };
        t().map_err(ce)
    }

    /// Per-chart mean of `x` (`[n, c]`), broadcast back to the vertices.
    pub fn chart_mean(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let c = x.dim(1)?;
        let sums =
            Tensor::zeros((self.charts, c), x.dtype(), x.device())?.index_add(&self.chart, x, 0)?;
        sums.broadcast_mul(&self.inv_chart_size)?
            .index_select(&self.chart, 0)
    }

    /// `x` minus its per-chart mean.
    pub fn zero_mean(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.sub(&self.chart_mean(x)?)
    }

    /// Gather neighbour rows: `[n, c]` → `[n, k, c]`.
    fn gather(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let c = x.dim(1)?;
        x.index_select(&self.nbr, 0)?.reshape((self.n, self.k, c))
    }
}

/// Layer norm over the last dimension without affine parameters (the affine part comes from adaptive
/// normalisation), written with differentiable primitives.
fn norm(x: &Tensor) -> candle_core::Result<Tensor> {
    let mean = x.mean_keepdim(D::Minus1)?;
    let xc = x.broadcast_sub(&mean)?;
    let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
    xc.broadcast_div(&(var + 1e-5)?.sqrt()?)
}

/// EdgeConv: `m_ij = relu(A x_i + B (x_j - x_i))`, masked mean over neighbours, then a projection.
pub(crate) struct EdgeConv {
    pub(crate) a: Linear,
    pub(crate) b: Linear,
    pub(crate) out: Linear,
}

impl EdgeConv {
    fn new(w: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(EdgeConv {
            a: linear(w, w, vb.pp("a"))?,
            b: linear_no_bias(w, w, vb.pp("b"))?,
            out: linear(w, w, vb.pp("out"))?,
        })
    }
    fn forward(&self, x: &Tensor, g: &GraphBatch) -> candle_core::Result<Tensor> {
        // A x_i + B (x_j - x_i) = (A - B) x_i + B x_j: one product per node, then gathered.
        let bx = self.b.forward(x)?;
        let p = self.a.forward(x)?.sub(&bx)?;
        let m = g.gather(&bx)?.broadcast_add(&p.unsqueeze(1)?)?.relu()?;
        let agg = m
            .broadcast_mul(&g.mask)?
            .sum(1)?
            .broadcast_mul(&g.inv_count)?;
        self.out.forward(&agg)
    }
}

/// Multi-head attention of each vertex over its neighbour slots (masked softmax).
pub(crate) struct GraphAttention {
    pub(crate) qkv: Linear,
    pub(crate) out: Linear,
    heads: usize,
}

impl GraphAttention {
    fn new(w: usize, heads: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(GraphAttention {
            qkv: linear(w, 3 * w, vb.pp("qkv"))?,
            out: linear(w, w, vb.pp("out"))?,
            heads,
        })
    }
    fn forward(&self, x: &Tensor, g: &GraphBatch) -> candle_core::Result<Tensor> {
        let (n, w) = x.dims2()?;
        let (h, d) = (self.heads, w / self.heads);
        let qkv = self.qkv.forward(x)?;
        let q = qkv.narrow(1, 0, w)?.reshape((n, 1, h, d))?;
        let kn = g
            .gather(&qkv.narrow(1, w, w)?.contiguous()?)?
            .reshape((n, g.k, h, d))?;
        let vn = g
            .gather(&qkv.narrow(1, 2 * w, w)?.contiguous()?)?
            .reshape((n, g.k, h, d))?;
        let logits = kn
            .broadcast_mul(&q)?
            .sum(3)?
            .affine(1.0 / (d as f64).sqrt(), 0.0)?; // [n, k, h]
                                                    // masked softmax over the k slots; the max is a constant shift, so it carries no gradient
        let logits = logits.broadcast_add(&((&g.mask - 1.0)? * 1e4)?)?;
        let shift = logits.max_keepdim(1)?.detach();
        let e = logits
            .broadcast_sub(&shift)?
            .exp()?
            .broadcast_mul(&g.mask)?;
        let a = e.broadcast_div(&(e.sum_keepdim(1)? + 1e-9)?)?;
        let o = vn
            .broadcast_mul(&a.unsqueeze(3)?)?
            .sum(1)?
            .reshape((n, w))?;
        self.out.forward(&o)
    }
}

/// One residual pre-norm block with adaptive normalisation from the time embedding.
pub(crate) struct Block {
    pub(crate) modulation: Linear,
    pub(crate) edge: EdgeConv,
    pub(crate) attn: GraphAttention,
    pub(crate) mlp_in: Linear,
    pub(crate) mlp_out: Linear,
}

impl Block {
    fn new(cfg: &Config, vb: VarBuilder) -> candle_core::Result<Self> {
        let w = cfg.width;
        Ok(Block {
            modulation: linear(w, 6 * w, vb.pp("modulation"))?,
            edge: EdgeConv::new(w, vb.pp("edge"))?,
            attn: GraphAttention::new(w, cfg.heads, vb.pp("attn"))?,
            mlp_in: linear(w, 2 * w, vb.pp("mlp_in"))?,
            mlp_out: linear(2 * w, w, vb.pp("mlp_out"))?,
        })
    }

    /// `c`: `[charts, width]` time conditioning.
    fn forward(&self, h: &Tensor, c: &Tensor, g: &GraphBatch) -> candle_core::Result<Tensor> {
        let w = h.dim(1)?;
        let m = self.modulation.forward(c)?.index_select(&g.chart, 0)?; // [n, 6w]
        let ada = |x: &Tensor, i: usize| -> candle_core::Result<Tensor> {
            let scale = m.narrow(1, 2 * i * w, w)?;
            let shift = m.narrow(1, (2 * i + 1) * w, w)?;
            norm(x)?.mul(&(scale + 1.0)?)?.add(&shift)
        };
        let h = (h + self.edge.forward(&ada(h, 0)?, g)?)?;
        let h = (&h + self.attn.forward(&ada(&h, 1)?, g)?)?;
        let y = self
            .mlp_out
            .forward(&self.mlp_in.forward(&ada(&h, 2)?)?.gelu_erf()?)?;
        &h + y
    }
}

/// The velocity network `v_θ(x_t, t)`.
pub struct FlowNet {
    /// The configuration it was built with.
    pub cfg: Config,
    pub(crate) embed_static: Linear,
    pub(crate) embed_x: Linear,
    pub(crate) time_in: Linear,
    pub(crate) time_out: Linear,
    pub(crate) blocks: Vec<Block>,
    pub(crate) pool_score: Linear,
    pub(crate) pool_fuse: Linear,
    pub(crate) head: Linear,
    pub(crate) skip: Linear,
}

impl FlowNet {
    /// Build from a `VarBuilder` (a `VarMap` in training, weight bytes in the browser).
    pub fn new(cfg: &Config, vb: VarBuilder) -> Result<FlowNet> {
        cfg.validate()?;
        let w = cfg.width;
        let build = || -> candle_core::Result<FlowNet> {
            Ok(FlowNet {
                cfg: cfg.clone(),
                embed_static: linear(cfg.input_dim(), w, vb.pp("embed_static"))?,
                embed_x: linear_no_bias(2, w, vb.pp("embed_x"))?,
                time_in: linear(2 * cfg.time_freqs, w, vb.pp("time_in"))?,
                time_out: linear(w, w, vb.pp("time_out"))?,
                blocks: (0..cfg.depth)
                    .map(|i| Block::new(cfg, vb.pp(format!("block{i}"))))
                    .collect::<candle_core::Result<_>>()?,
                pool_score: linear(w, 1, vb.pp("pool_score"))?,
                pool_fuse: linear(w, w, vb.pp("pool_fuse"))?,
                head: linear(w, 2, vb.pp("head"))?,
                skip: linear(w, 1, vb.pp("skip"))?,
            })
        };
        build().map_err(ce)
    }

    /// The per-chart static embedding (computed once per chart batch; reused for every Euler step).
    pub fn embed(&self, g: &GraphBatch) -> candle_core::Result<Tensor> {
        self.embed_static.forward(&g.features)
    }

    /// Sinusoidal time embedding of `t` (`[charts]`) → `[charts, 2 * time_freqs]`.
    fn time_features(&self, t: &Tensor) -> candle_core::Result<Tensor> {
        let f = self.cfg.time_freqs;
        // geometric frequencies from pi to 64 pi
        let freqs: Vec<f32> = (0..f)
            .map(|i| std::f32::consts::PI * 2f32.powf(6.0 * i as f32 / f as f32))
            .collect();
        let freqs = Tensor::from_vec(freqs, (1, f), t.device())?;
        let arg = t.unsqueeze(1)?.broadcast_mul(&freqs)?;
        Tensor::cat(&[arg.sin()?, arg.cos()?], 1)
    }

    /// Velocity at `x_t` (`[n, 2]`) and per-chart times `t` (`[charts]`), given the static embedding from
    /// [`FlowNet::embed`]. Zero mean per chart.
    pub fn forward_embedded(
        &self,
        e: &Tensor,
        g: &GraphBatch,
        x_t: &Tensor,
        t: &Tensor,
    ) -> candle_core::Result<Tensor> {
        let c = self.time_out.forward(&candle_nn::ops::silu(
            &self.time_in.forward(&self.time_features(t)?)?,
        )?)?;
        let c = candle_nn::ops::silu(&c)?;
        let mut h = e.add(&self.embed_x.forward(x_t)?)?;
        for b in &self.blocks {
            h = b.forward(&h, &c, g)?;
        }
        // attention pooling per chart: softmax of a score over the chart's vertices (a global shift cancels)
        let s = self.pool_score.forward(&h)?;
        let shift = s.max_keepdim(0)?.detach();
        let a = s.broadcast_sub(&shift)?.exp()?;
        let zeros = |c: usize| Tensor::zeros((g.charts, c), h.dtype(), h.device());
        let den = zeros(1)?.index_add(&g.chart, &a, 0)?;
        let num = zeros(h.dim(1)?)?.index_add(&g.chart, &h.broadcast_mul(&a)?, 0)?;
        let pooled = num.broadcast_div(&(den + 1e-12)?)?;
        let h = (&h + self.pool_fuse.forward(&pooled)?.index_select(&g.chart, 0)?)?;
        // a time-dependent linear skip from x_t: the exact velocity towards one target, (x_1 - x_t) / (1 - t),
        // is linear in x_t with a coefficient that depends on t alone, which the normalised trunk cannot carry
        let skip = self.skip.forward(&c)?.index_select(&g.chart, 0)?;
        let v = self
            .head
            .forward(&norm(&h)?)?
            .add(&x_t.broadcast_mul(&skip)?)?;
        g.zero_mean(&v)
    }

    /// Velocity at `x_t` and `t` (embeds the static features first).
    pub fn forward(&self, g: &GraphBatch, x_t: &Tensor, t: &Tensor) -> candle_core::Result<Tensor> {
        self.forward_embedded(&self.embed(g)?, g, x_t, t)
    }

    /// Load f16/f32 safetensors bytes written by [`to_safetensors`]; the config comes from the file's
    /// metadata (`"config"`), or `cfg` when given.
    pub fn from_safetensors(bytes: &[u8], cfg: Option<&Config>) -> Result<FlowNet> {
        let cfg = match cfg {
            Some(c) => c.clone(),
            None => read_config(bytes)?,
        };
        let dev = Device::Cpu;
        let tensors = candle_core::safetensors::load_buffer(bytes, &dev).map_err(|e| {
            Error::InvalidOption {
                name: "weights",
                reason: format!("not a safetensors file: {e}"),
            }
        })?;
        let tensors = tensors
            .into_iter()
            .map(|(k, t)| Ok((k, t.to_dtype(DType::F32)?)))
            .collect::<candle_core::Result<HashMap<_, _>>>()
            .map_err(ce)?;
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &dev);
        FlowNet::new(&cfg, vb).map_err(|e| Error::InvalidOption {
            name: "weights",
            reason: format!("weights do not match the config: {e}"),
        })
    }
}

/// The candle graph as a [`VelocityField`]: the same network as [`super::Fused`] through differentiable ops
/// (slower; what training and the agreement tests use). Tensors live on the device of the weights.
impl VelocityField for FlowNet {
    /// The batch's tensors and its static embedding ([`FlowNet::embed`]).
    type Embedding = (GraphBatch, Tensor);

    fn config(&self) -> &Config {
        &self.cfg
    }

    fn embed(&self, batch: &BatchData) -> Result<(GraphBatch, Tensor)> {
        let dev = self.embed_static.weight().device().clone();
        let g = GraphBatch::from_data(batch.clone(), &self.cfg, &dev)?;
        let e = FlowNet::embed(self, &g).map_err(ce)?;
        Ok((g, e))
    }

    fn velocity(
        &self,
        e: &(GraphBatch, Tensor),
        batch: &BatchData,
        x: &[f32],
        t: &[f32],
    ) -> Result<Vec<f32>> {
        let (g, e) = e;
        let v = || -> candle_core::Result<Vec<f32>> {
            let x = Tensor::from_slice(x, (batch.n, 2), e.device())?;
            let t = Tensor::from_slice(t, batch.charts, e.device())?;
            self.forward_embedded(e, g, &x, &t)?
                .flatten_all()?
                .to_vec1::<f32>()
        };
        v().map_err(ce)
    }
}

/// Serialise named tensors as safetensors in `dtype` (F16 for shipping), with the config and `meta` entries
/// in the header metadata.
pub fn to_safetensors(
    tensors: &HashMap<String, Tensor>,
    cfg: &Config,
    meta: &HashMap<String, String>,
    dtype: DType,
) -> Result<Vec<u8>> {
    let mut md = meta.clone();
    md.insert(
        "config".into(),
        serde_json::to_string(cfg).map_err(|e| Error::Internal(e.to_string()))?,
    );
    let conv: HashMap<String, Tensor> = tensors
        .iter()
        .map(|(k, t)| Ok((k.clone(), t.to_dtype(dtype)?)))
        .collect::<candle_core::Result<_>>()
        .map_err(ce)?;
    safetensors::serialize(&conv, Some(md))
        .map_err(|e| Error::Internal(format!("safetensors: {e}")))
}

/// The `"config"` metadata entry of safetensors bytes.
pub fn read_config(bytes: &[u8]) -> Result<Config> {
    let bad = |reason: String| Error::InvalidOption {
        name: "weights",
        reason,
    };
    let (_, meta) = safetensors::SafeTensors::read_metadata(bytes)
        .map_err(|e| bad(format!("not a safetensors file: {e}")))?;
    let cfg = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get("config"))
        .ok_or_else(|| bad("the weights carry no \"config\" metadata".into()))?;
    serde_json::from_str(cfg).map_err(|e| bad(format!("config metadata: {e}")))
}

/// Metadata entries of safetensors bytes (train command, commit, dataset, steps, val metrics, ...).
pub fn read_metadata(bytes: &[u8]) -> Result<HashMap<String, String>> {
    let (_, meta) =
        safetensors::SafeTensors::read_metadata(bytes).map_err(|e| Error::InvalidOption {
            name: "weights",
            reason: format!("not a safetensors file: {e}"),
        })?;
    Ok(meta.metadata().clone().unwrap_or_default())
}
