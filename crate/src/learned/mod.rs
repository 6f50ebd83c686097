//! The learned flattener: chart encoding, the flow model's fused inference path, the Euler sampler, and (feature
//! `train`, native only) the candle network, the losses and training.
//!
//! A chart goes [`features::encode`] → [`ChartGraph`] → [`Model::sample`] (many charts per batch, see
//! [`batches`]) → [`ChartGraph::to_chart_uv`] → post-processing ([`crate::unwrap`]). "The network" is anything
//! that gives the velocity `v_θ(x_t, t)` for a batch: the [`VelocityField`] trait, implemented by the
//! forward-only fused path that samples ([`Fused`], plain `f32` slices, no candle) and, with the `train`
//! feature, by the candle graph that trains (`FlowNet`); the sampler ([`sample`]) works with either. A
//! [`Model`] is one set of weights, loaded once.
//!
//! Cargo features: `learned` is inference (what the browser engine builds: no candle), `train` adds the
//! candle network and what uses it (the `cli` feature enables it).
//!
//! | what | module | key items |
//! |---|---|---|
//! | loaded weights, built once | here | [`Model`], [`Model::from_safetensors`], [`Model::sample`] |
//! | the network's interface | here | [`VelocityField`] |
//! | chart → model inputs, artist layout → target | [`features`] | [`features::encode`], [`ChartGraph`], [`features::target_uv`], [`Frame`] |
//! | configs, batches, weight-file metadata | [`model`] | [`Config`], [`Prior`], [`BatchData`], [`model::read_config`], [`model::read_metadata`] |
//! | forward-only inference, weights read from safetensors | [`fused`] | [`Fused`], [`Fused::from_safetensors`] |
//! | start noise, Euler sampler, batching | [`sampler`] | [`Rng`], [`SampleOptions`], [`start`], [`sample`], [`batches`] |
//! | the network in candle, weight export (feature `train`) | `net` | `FlowNet`, `net::GraphBatch`, `net::to_safetensors` |
//! | flow-matching and Model-in-the-Loop losses (feature `train`, native only) | `loss` | `loss::LossWeights`, `loss::flow_matching`, `loss::model_in_the_loop` |
//! | training runs (feature `train`, native only) | `train` | `train::Trainer`, `train::load_charts`, `train::validate` |
//!
//! ```no_run
//! # fn main() -> dreamuv::Result<()> {
//! use dreamuv::learned::{features, Model, SampleOptions};
//! let model = Model::from_safetensors(&std::fs::read("crate/weights/default.safetensors")?, None)?;
//! # let (positions, triangles): (Vec<dreamuv::glam::Vec3>, Vec<[u32; 3]>) = (vec![], vec![]);
//! let chart = dreamuv::Patch::new(0, &positions, &triangles)?; // the checked chart
//! let graph = features::encode(&chart, model.config().k)?;
//! let layouts = model.sample(&[&graph], &SampleOptions::default(), &mut |_, _| {})?;
//! let uv = graph.to_chart_uv(&layouts[0]);
//! # let _ = uv;
//! # Ok(())
//! # }
//! ```

pub mod features;
#[cfg(feature = "learned")]
pub mod fused;
#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod loss;
#[cfg(feature = "learned")]
pub mod model;
#[cfg(feature = "train")]
pub mod net;
pub mod sampler;
#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

pub use features::{ChartGraph, Frame};
#[cfg(feature = "learned")]
pub use fused::Fused;
#[cfg(feature = "learned")]
pub use model::{BatchData, Config, Prior};
#[cfg(feature = "train")]
pub use net::FlowNet;
pub use sampler::{batches, Rng, SampleOptions};
#[cfg(feature = "learned")]
pub use sampler::{sample, start};

#[cfg(feature = "learned")]
use crate::Result;

/// Without the `learned` feature there is no model: this type has no values, so every `Option<&Model>` of
/// the pipeline is `None` and the learned methods answer that the build leaves them out.
#[cfg(not(feature = "learned"))]
#[derive(Debug)]
pub enum Model {}

#[cfg(feature = "learned")]
/// The network: the velocity `v_θ(x_t, t)` of every vertex of a batch of charts.
///
/// Layouts are flat row-major `[n, 2]` slices over the batch's vertices (chart-normalised units), `t` has one
/// time per chart, and the velocity is zero-mean per chart. [`VelocityField::embed`] computes what does not
/// depend on `x_t` or `t` once per batch; [`sample`] reuses it at every Euler step.
pub trait VelocityField {
    /// What [`VelocityField::embed`] computes once per batch.
    type Embedding;
    /// The network's configuration (prior, noise scale, neighbour slots, ...).
    fn config(&self) -> &Config;
    /// The static part of the network's input for `batch`.
    fn embed(&self, batch: &BatchData) -> Result<Self::Embedding>;
    /// Velocity `[n, 2]` at `x` (`[n, 2]`) and per-chart times `t` (`[charts]`), given `batch`'s embedding `e`.
    fn velocity(
        &self,
        e: &Self::Embedding,
        batch: &BatchData,
        x: &[f32],
        t: &[f32],
    ) -> Result<Vec<f32>>;
}

#[cfg(feature = "learned")]
/// One set of weights, loaded once: the fused inference path ([`Fused`]) that [`Model::sample`] uses without
/// rebuilding it.
pub struct Model {
    fused: Fused,
}

#[cfg(feature = "learned")]
impl Model {
    /// Wrap a candle network (feature `train`), copying its weights into the fused path.
    #[cfg(feature = "train")]
    pub fn new(net: &FlowNet) -> Result<Model> {
        Ok(Model {
            fused: Fused::new(net)?,
        })
    }

    /// Load f16/f32 safetensors bytes ([`Fused::from_safetensors`]); the config comes from the file's
    /// metadata, or `cfg` when given.
    pub fn from_safetensors(bytes: &[u8], cfg: Option<&Config>) -> Result<Model> {
        Ok(Model {
            fused: Fused::from_safetensors(bytes, cfg)?,
        })
    }

    /// The network's configuration.
    pub fn config(&self) -> &Config {
        &self.fused.cfg
    }

    /// The fused inference path.
    pub fn fused(&self) -> &Fused {
        &self.fused
    }

    /// [`sample`] with the fused path: `opts.steps` Euler steps for every chart in `graphs` (one batch),
    /// `progress(step, steps)` after each. Returns each chart's layout in normalised units.
    pub fn sample(
        &self,
        graphs: &[&ChartGraph],
        opts: &SampleOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Vec<Vec<[f32; 2]>>> {
        sample(&self.fused, graphs, opts, progress)
    }
}
