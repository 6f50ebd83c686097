//! The seam model: a small graph network over the [`EdgeGraph`] that gives every edge the probability that an
//! artist cuts it, and its forward-only inference on plain `f32` slices (native and wasm alike; no candle).
//!
//! The network, per edge `e` with features `x_e` ([`super::graph::FEATURES`] of them, standardised with the
//! training set's mean and deviation):
//!
//! ```text
//! h_e   = W₂ relu(W₁ x_e + b₁) + b₂                                   (encoder, width H)
//! for each round r:
//!   m_e = [h_e, mean_{n ∈ wings(e)} h_n, max_{n ∈ wings(e) ∪ e} h_n, mean_{mesh} h]
//!   h_e = h_e + B_r relu(A_r m_e + a_r) + b_r                         (residual message passing)
//! p_e   = σ(w_o · relu(O h_e + o) + c)                                 (head)
//! ```
//!
//! The wings of an edge are the other two edges of each of its faces; the mesh mean is what tells the
//! model how much this mesh is cut. Weights are f16 safetensors written by `dreamuv train-seams`
//! ([`super::train`]); the shipped ones are built in ([`SeamNet::builtin`]).
//!
//! | item | what |
//! |---|---|
//! | [`SeamConfig`] | width, rounds, the decision threshold chosen on val |
//! | [`SeamNet::from_safetensors`] | read weights (f16 or f32) |
//! | [`SeamNet::builtin`] | the shipped weights, `crate/weights/seams.safetensors` |
//! | [`SeamNet::probabilities`] | features → per-edge seam probability |

use std::collections::HashMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::graph::{EdgeGraph, FEATURES};
use crate::dense::Dense;
use crate::{Error, Result};

/// The shape of a seam network and how its scores are read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SeamConfig {
    /// Hidden width H.
    pub hidden: usize,
    /// Message-passing rounds.
    pub rounds: usize,
    /// Probability at and above which an edge is cut (chosen on val with the executor).
    pub threshold: f32,
}

impl Default for SeamConfig {
    fn default() -> Self {
        SeamConfig {
            hidden: 32,
            rounds: 3,
            threshold: 0.5,
        }
    }
}

/// `x` through `d`, optionally ReLU'd.
fn apply(d: &Dense, x: &[f32], rows: usize, relu: bool) -> Vec<f32> {
    let mut y = d.apply(x, rows);
    if relu {
        y.iter_mut().for_each(|v| *v = v.max(0.0));
    }
    y
}

/// Loaded seam-model weights.
#[derive(Debug, Clone)]
pub struct SeamNet {
    config: SeamConfig,
    mean: Vec<f32>,
    std: Vec<f32>,
    enc: [Dense; 2],
    rounds: Vec<[Dense; 2]>,
    head: [Dense; 2],
    metadata: HashMap<String, String>,
}

/// The shipped weights (`dreamuv train-seams`; command and log in `crate/weights/`).
static BUILTIN: &[u8] = include_bytes!("../../weights/seams.safetensors");

fn bad(what: impl std::fmt::Display) -> Error {
    Error::Solver(format!("seam weights: {what}"))
}

impl SeamNet {
    /// Read weights written by `dreamuv train-seams` (tensors in f16 or f32; the config in the metadata).
    pub fn from_safetensors(bytes: &[u8]) -> Result<SeamNet> {
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(bad)?;
        let metadata: HashMap<String, String> = meta.metadata().clone().unwrap_or_default();
        let config: SeamConfig = match metadata.get("seam_config") {
            Some(s) => serde_json::from_str(s).map_err(bad)?,
            None => return Err(bad("no seam_config in the metadata")),
        };
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(bad)?;
        let tensor = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            let t = st.tensor(name).map_err(|e| bad(format!("{name}: {e}")))?;
            if t.shape() != shape {
                return Err(bad(format!(
                    "{name} has shape {:?}, not {shape:?}",
                    t.shape()
                )));
            }
            let d = t.data();
            let v: Vec<f32> = match t.dtype() {
                safetensors::Dtype::F16 => d
                    .chunks_exact(2)
                    .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                    .collect(),
                safetensors::Dtype::F32 => d
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
                other => return Err(bad(format!("{name} is {other:?}"))),
            };
            if v.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!("{name} holds a non-finite value")));
            }
            Ok(v)
        };
        let dense = |name: &str, inp: usize, out: usize| -> Result<Dense> {
            Ok(Dense::new(
                tensor(&format!("{name}.weight"), &[out, inp])?,
                Some(tensor(&format!("{name}.bias"), &[out])?),
                inp,
                out,
            ))
        };
        let h = config.hidden;
        if h < 2 || h > 1024 || config.rounds > 16 {
            return Err(bad(format!("implausible config {config:?}")));
        }
        let std = tensor("input.std", &[FEATURES])?;
        if std.iter().any(|&s| s <= 0.0) {
            return Err(bad("input.std must be positive"));
        }
        Ok(SeamNet {
            mean: tensor("input.mean", &[FEATURES])?,
            std,
            enc: [dense("enc.0", FEATURES, h)?, dense("enc.1", h, h)?],
            rounds: (0..config.rounds)
                .map(|r| {
                    Ok([
                        dense(&format!("round.{r}.a"), 4 * h, h)?,
                        dense(&format!("round.{r}.b"), h, h)?,
                    ])
                })
                .collect::<Result<_>>()?,
            head: [dense("head.0", h, h / 2)?, dense("head.1", h / 2, 1)?],
            config,
            metadata,
        })
    }

    /// The shipped weights, read once.
    pub fn builtin() -> Result<&'static SeamNet> {
        static NET: OnceLock<std::result::Result<SeamNet, String>> = OnceLock::new();
        NET.get_or_init(|| SeamNet::from_safetensors(BUILTIN).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| Error::Solver(e.clone()))
    }

    /// The configuration.
    pub fn config(&self) -> &SeamConfig {
        &self.config
    }

    /// What the training run recorded (command, data, commit, validation scores).
    pub fn metadata(&self) -> &HashMap<String, String> {
        &self.metadata
    }

    /// Per edge of `graph`, the probability that it is a seam (`features` from [`EdgeGraph::features`]).
    /// Edges that are not interior get 1 (they are boundaries or cut anyway).
    pub fn probabilities(&self, graph: &EdgeGraph, features: &[f32]) -> Vec<f32> {
        let n = graph.len();
        if n == 0 || features.len() != n * FEATURES {
            return vec![1.0; n];
        }
        let x: Vec<f32> = features
            .chunks_exact(FEATURES)
            .flat_map(|r| {
                r.iter()
                    .zip(self.mean.iter().zip(&self.std))
                    .map(|(v, (m, s))| (v - m) / s)
            })
            .collect();
        let h_w = self.config.hidden;
        let mut h = apply(&self.enc[1], &apply(&self.enc[0], &x, n, true), n, false);
        let mut m = vec![0f32; n * 4 * h_w];
        for [a, b] in &self.rounds {
            let mut global = vec![0f32; h_w];
            for r in h.chunks_exact(h_w) {
                for (g, v) in global.iter_mut().zip(r) {
                    *g += v;
                }
            }
            global.iter_mut().for_each(|g| *g /= n as f32);
            for e in 0..n {
                let row = &mut m[e * 4 * h_w..(e + 1) * 4 * h_w];
                let (own, rest) = row.split_at_mut(h_w);
                let (mean, rest) = rest.split_at_mut(h_w);
                let (max, glob) = rest.split_at_mut(h_w);
                own.copy_from_slice(&h[e * h_w..(e + 1) * h_w]);
                max.copy_from_slice(own);
                mean.iter_mut().for_each(|v| *v = 0.0);
                let mut k = 0;
                for &o in &graph.nbrs[e] {
                    let hn = &h[o as usize * h_w..(o as usize + 1) * h_w];
                    for j in 0..h_w {
                        max[j] = max[j].max(hn[j]);
                    }
                    if o as usize != e {
                        for j in 0..h_w {
                            mean[j] += hn[j];
                        }
                        k += 1;
                    }
                }
                if k > 0 {
                    mean.iter_mut().for_each(|v| *v /= k as f32);
                }
                glob.copy_from_slice(&global);
            }
            let d = apply(b, &apply(a, &m, n, true), n, false);
            for (v, dv) in h.iter_mut().zip(d) {
                *v += dv;
            }
        }
        let logits = apply(&self.head[1], &apply(&self.head[0], &h, n, true), n, false);
        logits
            .into_iter()
            .zip(&graph.interior)
            .map(|(z, &i)| if i { 1.0 / (1.0 + (-z).exp()) } else { 1.0 })
            .collect()
    }
}
