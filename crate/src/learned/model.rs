//! The flow model's configuration ([`Config`], [`Prior`]), a batch's raw arrays ([`BatchData`]) and the
//! metadata of its weight files: what inference and training share, without candle.
//!
//! Weights are f16 (or f32) safetensors with the [`Config`] as JSON under the `"config"` metadata key (written
//! by `net::to_safetensors` with the `train` feature; read by [`super::Fused::from_safetensors`]).

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::features::{feature_dim, ChartGraph, Frame};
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
