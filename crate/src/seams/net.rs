//! The seam model: the edge-graph network of [`crate::gnn`] over the [`EdgeGraph`], giving every edge the
//! probability that an artist cuts it (forward-only on plain `f32` slices, native and wasm alike).
//!
//! Its nodes are the mesh's edges with [`super::graph::FEATURES`] features each; the neighbours of an edge
//! are its wings (the other two edges of each of its faces); the group is the whole mesh, whose mean is what
//! tells the model how much this mesh is cut. Weights are f16 safetensors written by `dreamuv train-seams`
//! ([`super::train`]); the shipped ones are built in ([`SeamNet::builtin`]), their matrices int8
//! (`dreamuv quantize`, [`crate::gnn::quantize`]).
//!
//! | item | what |
//! |---|---|
//! | [`SeamConfig`] | width, rounds, the decision threshold chosen on val |
//! | [`SeamNet::from_safetensors`] | read weights (f16 or f32, int8 matrices) |
//! | [`SeamNet::builtin`] | the shipped weights, `crate/weights/seams.safetensors` |
//! | [`SeamNet::probabilities`] | features → per-edge seam probability |

use std::collections::HashMap;
use std::sync::OnceLock;

use super::graph::{EdgeGraph, FEATURES};
use crate::gnn::{EdgeNet, NetConfig};
use crate::Result;

/// The shape of a seam network and how its scores are read.
pub type SeamConfig = NetConfig;

/// The metadata key of the seam model's [`SeamConfig`].
pub const CONFIG_KEY: &str = "seam_config";

/// Loaded seam-model weights.
#[derive(Debug, Clone)]
pub struct SeamNet(EdgeNet);

/// The shipped weights (`dreamuv train-seams`; command and log in `crate/weights/`).
static BUILTIN: &[u8] = include_bytes!("../../weights/seams.safetensors");

impl SeamNet {
    /// Read weights written by `dreamuv train-seams` (tensors in f16 or f32, matrices also int8 as `dreamuv quantize`
    /// writes them; the config in the metadata).
    pub fn from_safetensors(bytes: &[u8]) -> Result<SeamNet> {
        EdgeNet::from_safetensors(bytes, CONFIG_KEY, FEATURES, "seam weights").map(SeamNet)
    }

    /// The shipped weights, read once.
    pub fn builtin() -> Result<&'static SeamNet> {
        static NET: OnceLock<std::result::Result<SeamNet, String>> = OnceLock::new();
        NET.get_or_init(|| SeamNet::from_safetensors(BUILTIN).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| crate::Error::Solver(e.clone()))
    }

    /// The configuration.
    pub fn config(&self) -> &SeamConfig {
        self.0.config()
    }

    /// What the training run recorded (command, data, commit, validation scores).
    pub fn metadata(&self) -> &HashMap<String, String> {
        self.0.metadata()
    }

    /// The network itself.
    pub fn net(&self) -> &EdgeNet {
        &self.0
    }

    /// Per edge of `graph`, the probability that it is a seam (`features` from [`EdgeGraph::features`]).
    /// Edges that are not interior get 1 (they are boundaries or cut anyway).
    pub fn probabilities(&self, graph: &EdgeGraph, features: &[f32]) -> Vec<f32> {
        let Some(p) = self.0.probabilities(features, &graph.nbrs, None) else {
            return vec![1.0; graph.len()];
        };
        p.into_iter()
            .zip(&graph.interior)
            .map(|(p, &i)| if i { p } else { 1.0 })
            .collect()
    }
}
