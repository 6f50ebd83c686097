//! The small edge-graph network both learned decisions run on: the seam model ([`crate::seams`], one node per
//! mesh edge) and the boundary model ([`crate::straighten`], one node per chart boundary edge). Forward-only
//! inference on plain `f32` slices (native and wasm alike, no candle); the candle twin that trains it is
//! [`train`] (native, `train` feature).
//!
//! Per node `e` with features `x_e` (standardised with the training set's mean and deviation), neighbours
//! `N(e)` (up to four; a node listed as its own neighbour is padding) and group `g(e)`:
//!
//! ```text
//! h_e   = W₂ relu(W₁ x_e + b₁) + b₂                                   (encoder, width H)
//! for each round r:
//!   m_e = [h_e, mean_{n ∈ N(e)} h_n, max_{n ∈ N(e) ∪ e} h_n, mean_{g(n) = g(e)} h_n]
//!   h_e = h_e + B_r relu(A_r m_e + a_r) + b_r                         (residual message passing)
//! p_e   = σ(w_o · relu(O h_e + o) + c)                                 (head)
//! ```
//!
//! The group mean is what tells a node about its whole mesh (seams) or chart (boundary). Weights are f16 (or
//! f32, or int8 matrices with a scale per row: [`quantize`]) safetensors with the [`NetConfig`] as JSON under a model-specific metadata key.
//!
//! | item | what |
//! |---|---|
//! | [`NetConfig`] | width, rounds, the decision threshold chosen on val |
//! | [`EdgeNet::from_safetensors`] | read weights, checking every shape |
//! | [`EdgeNet::probabilities`] | features, neighbours, groups → per-node probability |
//! | [`train`] | the candle twin, batching, loss, export and the epoch loop with selection on val |

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::dense::{read_tensor, Dense};
use crate::{Error, Result};

#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

/// The shape of a network and how its scores are read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NetConfig {
    /// Hidden width H.
    pub hidden: usize,
    /// Message-passing rounds.
    pub rounds: usize,
    /// Probability at and above which a node is a positive (chosen on val).
    pub threshold: f32,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            hidden: 32,
            rounds: 3,
            threshold: 0.5,
        }
    }
}

/// `x` through `d` into `y`, optionally ReLU'd.
fn apply(d: &Dense, x: &[f32], rows: usize, relu: bool, y: &mut Vec<f32>) {
    d.apply_into(x, rows, y);
    if relu {
        y.iter_mut().for_each(|v| *v = crate::dense::relu(*v));
    }
}

/// The weights `bytes` (safetensors, as the trainers write them) with every matrix stored as int8, one f32
/// scale per row (`{name}.scale`), and the other tensors and the metadata kept, plus the entries of `meta`
/// (provenance): half the size of f16, how the built-in seam and boundary models ship (`dreamuv quantize`).
/// Every reader of weights ([`EdgeNet::from_safetensors`], the flow model's) reads them. Errors:
/// [`Error::Solver`] when `bytes` are not weights.
pub fn quantize(bytes: &[u8], meta: &HashMap<String, String>) -> Result<Vec<u8>> {
    crate::dense::quantize_safetensors(bytes, meta)
        .map_err(|e| Error::Solver(format!("quantize: {e}")))
}

/// Loaded weights of an edge-graph network.
#[derive(Debug, Clone)]
pub struct EdgeNet {
    config: NetConfig,
    features: usize,
    mean: Vec<f32>,
    std: Vec<f32>,
    enc: [Dense; 2],
    /// Per round: the message layer on `[own, mean, max]` (with its bias), its columns on the group mean
    /// (the same for every node of a group: applied once per group), and the update layer.
    rounds: Vec<[Dense; 3]>,
    head: [Dense; 2],
    metadata: HashMap<String, String>,
}

impl EdgeNet {
    /// Read weights (tensors in f16 or f32, matrices also int8: [`quantize`]) for `features` inputs; the [`NetConfig`] is the JSON under
    /// `config_key` in the metadata. `what` names the model in errors ("seam weights").
    pub fn from_safetensors(
        bytes: &[u8],
        config_key: &str,
        features: usize,
        what: &str,
    ) -> Result<EdgeNet> {
        let bad = |e: &dyn std::fmt::Display| Error::Solver(format!("{what}: {e}"));
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| bad(&e))?;
        let metadata: HashMap<String, String> = meta.metadata().clone().unwrap_or_default();
        let config: NetConfig = match metadata.get(config_key) {
            Some(s) => serde_json::from_str(s).map_err(|e| bad(&e))?,
            None => return Err(bad(&format!("no {config_key} in the metadata"))),
        };
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| bad(&e))?;
        let tensor = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            read_tensor(&st, name, shape).map_err(|e| bad(&e))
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
            return Err(bad(&format!("implausible config {config:?}")));
        }
        let std = tensor("input.std", &[features])?;
        if std.iter().any(|&s| s <= 0.0) {
            return Err(bad(&"input.std must be positive"));
        }
        Ok(EdgeNet {
            mean: tensor("input.mean", &[features])?,
            std,
            enc: [dense("enc.0", features, h)?, dense("enc.1", h, h)?],
            rounds: (0..config.rounds)
                .map(|r| {
                    let name = format!("round.{r}.a");
                    let w = tensor(&format!("{name}.weight"), &[h, 4 * h])?;
                    // the columns `cols` of every row: [own, mean, max] and the group mean apart
                    let columns = |cols: std::ops::Range<usize>| -> Vec<f32> {
                        w.chunks_exact(4 * h)
                            .flat_map(|row| &row[cols.clone()])
                            .copied()
                            .collect()
                    };
                    let bias = tensor(&format!("{name}.bias"), &[h])?;
                    Ok([
                        Dense::new(columns(0..3 * h), Some(bias), 3 * h, h),
                        Dense::new(columns(3 * h..4 * h), None, h, h),
                        dense(&format!("round.{r}.b"), h, h)?,
                    ])
                })
                .collect::<Result<_>>()?,
            head: [dense("head.0", h, h / 2)?, dense("head.1", h / 2, 1)?],
            features,
            config,
            metadata,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NetConfig {
        &self.config
    }

    /// Input features per node.
    pub fn features(&self) -> usize {
        self.features
    }

    /// What the training run recorded (command, data, commit, validation scores).
    pub fn metadata(&self) -> &HashMap<String, String> {
        &self.metadata
    }

    /// Per node, the probability of the positive class. `x` is `[nodes, features]`, `nbrs` the neighbours of
    /// each node (itself as padding), `groups` the group of each node (`None`: one group); a malformed input
    /// (lengths, a neighbour or group out of range) gives `None`.
    pub fn probabilities(
        &self,
        x: &[f32],
        nbrs: &[[u32; 4]],
        groups: Option<&[u32]>,
    ) -> Option<Vec<f32>> {
        let n = nbrs.len();
        let f = self.features;
        if x.len() != n * f || nbrs.iter().flatten().any(|&o| o as usize >= n) {
            return None;
        }
        if n == 0 {
            return Some(Vec::new());
        }
        let zeros;
        let group = match groups {
            Some(g) => g,
            None => {
                zeros = vec![0u32; n];
                &zeros
            }
        };
        if group.len() != n {
            return None;
        }
        let n_groups = group.iter().max().map_or(0, |&g| g as usize + 1);
        if n_groups > n {
            return None;
        }
        let mut x: Vec<f32> = x.to_vec();
        for r in x.chunks_exact_mut(f) {
            for (v, (m, s)) in r.iter_mut().zip(self.mean.iter().zip(&self.std)) {
                *v = (*v - m) / s;
            }
        }
        let h_w = self.config.hidden;
        // the layers write into buffers reused from layer to layer (`x` once the encoder has read it)
        let (mut h, mut tmp) = (Vec::new(), Vec::new());
        apply(&self.enc[0], &x, n, true, &mut tmp);
        apply(&self.enc[1], &tmp, n, false, &mut h);
        let mut m = vec![0f32; n * 3 * h_w];
        let mut size = vec![0f32; n_groups];
        for &g in group {
            size[g as usize] += 1.0;
        }
        let mut global = vec![0f32; n_groups * h_w];
        let mut by_group = Vec::new();
        for [a, a_group, b] in &self.rounds {
            global.fill(0.0);
            for (r, &g) in h.chunks_exact(h_w).zip(group) {
                let gl = &mut global[g as usize * h_w..(g as usize + 1) * h_w];
                for (s, v) in gl.iter_mut().zip(r) {
                    *s += v;
                }
            }
            for (gl, s) in global.chunks_exact_mut(h_w).zip(&size) {
                gl.iter_mut().for_each(|v| *v /= s.max(1.0));
            }
            for e in 0..n {
                let row = &mut m[e * 3 * h_w..(e + 1) * 3 * h_w];
                let (own, rest) = row.split_at_mut(h_w);
                let (mean, max) = rest.split_at_mut(h_w);
                own.copy_from_slice(&h[e * h_w..(e + 1) * h_w]);
                max.copy_from_slice(own);
                mean.iter_mut().for_each(|v| *v = 0.0);
                let mut k = 0;
                for &o in &nbrs[e] {
                    let hn = &h[o as usize * h_w..(o as usize + 1) * h_w];
                    for j in 0..h_w {
                        max[j] = crate::dense::max(max[j], hn[j]);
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
            }
            // the message layer: its columns on the group mean once per group, added to every node's
            a.apply_into(&m, n, &mut tmp);
            a_group.apply_into(&global, n_groups, &mut by_group);
            for (r, &g) in tmp.chunks_exact_mut(h_w).zip(group) {
                let add = &by_group[g as usize * h_w..(g as usize + 1) * h_w];
                for (v, a) in r.iter_mut().zip(add) {
                    *v = crate::dense::relu(*v + a);
                }
            }
            apply(b, &tmp, n, false, &mut x);
            for (v, dv) in h.iter_mut().zip(&x) {
                *v += dv;
            }
        }
        apply(&self.head[0], &h, n, true, &mut tmp);
        let mut logits = Vec::with_capacity(n);
        apply(&self.head[1], &tmp, n, false, &mut logits);
        logits
            .iter_mut()
            .for_each(|z| *z = 1.0 / (1.0 + (-*z).exp()));
        Some(logits)
    }
}
