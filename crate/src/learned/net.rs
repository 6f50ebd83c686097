//! `FlowNet`: the DreamUV velocity network in candle (feature `train`): what trains, the losses run on and the
//! agreement tests compare the fused inference path ([`super::Fused`]) with.
//!
//! Per vertex: the chart-normalised position, real spherical harmonics of the normal, the boundary flag (and,
//! in the prior-conditioned variant, the LSCM prior) are embedded once per chart; the current UV `x_t` is
//! embedded per step and added. A sinusoidal time embedding drives adaptive normalisation (scale/shift from
//! `t`) in every block. Each residual pre-norm block combines EdgeConv-style local aggregation over mesh
//! neighbours, multi-head graph attention over the same neighbours, and an MLP. Attention pooling gives a
//! per-chart vector that is fused back into the nodes before the linear head, plus a time-scaled linear skip
//! from `x_t`; the 2D velocity is made zero-mean per chart. Read [`FlowNet::forward`] beside the paper's "Models" paragraph.
//!
//! Weights: [`to_safetensors`] writes f16 safetensors (half the bytes; converted to f32 at load) with the
//! [`Config`] in the metadata, and [`FlowNet::from_safetensors`] reads them. Inference reads the same files
//! without candle ([`super::Fused::from_safetensors`]).

use std::collections::HashMap;

use candle_core::{DType, Device, Module, Tensor, D};
use candle_nn::{linear, linear_no_bias, Linear, VarBuilder};

use super::features::ChartGraph;
use super::model::{read_config, BatchData, Config};
use super::VelocityField;
use crate::{Error, Result};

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
