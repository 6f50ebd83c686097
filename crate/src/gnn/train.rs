//! Training an [`EdgeNet`](super::EdgeNet) (native, `train` feature): samples of nodes, features, neighbours, groups and
//! binary labels → the candle twin of the network trained with a weighted binary cross-entropy and AdamW
//! (cosine decay to a tenth) → f16 safetensors that [`EdgeNet::from_safetensors`](super::EdgeNet::from_safetensors) reads.
//!
//! Every sample (a mesh) weighs the same in the loss whatever its size (its labelled nodes share a weight of
//! 1), and positives are weighted up by the ratio of negatives to positives over the training set. After each
//! epoch the weights are exported in f16, read back as an [`EdgeNet`](super::EdgeNet) (the inference path that ships) and
//! scored on the validation samples by the caller's rule; the best epoch is kept.
//!
//! | item | what |
//! |---|---|
//! | [`GraphRef`], [`GraphSample`] | what a training sample gives |
//! | [`TrainOptions`] | width, rounds, epochs, learning rate, batch size, seed |
//! | [`Selection`] | the caller's validation rule and how the log names its score |
//! | [`train`] → [`Trained`] | the run, with a log line per epoch |

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor};
use candle_nn::{linear, Linear, Module, Optimizer, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use super::NetConfig;
use crate::{Error, Result};

/// One sample's graph, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct GraphRef<'a> {
    /// `[nodes, features]`.
    pub x: &'a [f32],
    /// Up to four neighbours per node (the node itself as padding).
    pub nbrs: &'a [[u32; 4]],
    /// The group of each node (empty: one group).
    pub groups: &'a [u32],
    /// Per node: the label, `None` where there is none.
    pub labels: &'a [Option<bool>],
}

/// A training or validation sample.
pub trait GraphSample: Sync {
    /// Its graph.
    fn graph(&self) -> GraphRef<'_>;
}

/// Options of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Hidden width. Default 32.
    pub hidden: usize,
    /// Message-passing rounds. Default 3.
    pub rounds: usize,
    /// Passes over the training samples. Default 12.
    pub epochs: usize,
    /// Peak learning rate (AdamW, cosine decay to a tenth). Default 3e-3.
    pub lr: f64,
    /// Nodes per batch (whole samples). Default 8,000.
    pub batch_edges: usize,
    /// Seed of the initial weights and the batch order. Default 0.
    pub seed: u64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            hidden: 32,
            rounds: 3,
            epochs: 12,
            lr: 3e-3,
            batch_edges: 8_000,
            seed: 0,
        }
    }
}

fn ce(e: candle_core::Error) -> Error {
    Error::Solver(format!("training: {e}"))
}

/// The candle twin of [`EdgeNet`] (same names, same arithmetic).
pub(crate) struct Net {
    enc: [Linear; 2],
    rounds: Vec<[Linear; 2]>,
    head: [Linear; 2],
    hidden: usize,
}

impl Net {
    pub(crate) fn new(
        vb: VarBuilder,
        features: usize,
        hidden: usize,
        rounds: usize,
    ) -> candle_core::Result<Net> {
        let h = hidden;
        Ok(Net {
            enc: [
                linear(features, h, vb.pp("enc.0"))?,
                linear(h, h, vb.pp("enc.1"))?,
            ],
            rounds: (0..rounds)
                .map(|r| {
                    Ok([
                        linear(4 * h, h, vb.pp(format!("round.{r}.a")))?,
                        linear(h, h, vb.pp(format!("round.{r}.b")))?,
                    ])
                })
                .collect::<candle_core::Result<_>>()?,
            head: [
                linear(h, h / 2, vb.pp("head.0"))?,
                linear(h / 2, 1, vb.pp("head.1"))?,
            ],
            hidden,
        })
    }

    /// Logits `[nodes]` of a batch.
    pub(crate) fn forward(&self, b: &Batch) -> candle_core::Result<Tensor> {
        let e = b.nodes;
        let hw = self.hidden;
        let mut h = self.enc[1].forward(&self.enc[0].forward(&b.x)?.relu()?)?;
        for [a, bb] in &self.rounds {
            let hn = h.index_select(&b.nbr, 0)?.reshape((e, 4, hw))?;
            let mean = hn.broadcast_mul(&b.mask)?.sum(1)?.broadcast_div(&b.count)?;
            let max = hn.max(1)?.maximum(&h)?;
            let g = Tensor::zeros((b.groups, hw), DType::F32, h.device())?
                .index_add(&b.gid, &h, 0)?
                .broadcast_div(&b.group_count)?
                .index_select(&b.gid, 0)?;
            let m = Tensor::cat(&[&h, &mean, &max, &g], 1)?;
            h = (&h + bb.forward(&a.forward(&m)?.relu()?)?)?;
        }
        self.head[1]
            .forward(&self.head[0].forward(&h)?.relu()?)?
            .squeeze(1)
    }
}

/// Several samples' graphs as one.
pub(crate) struct Batch {
    nodes: usize,
    samples: usize,
    groups: usize,
    x: Tensor,
    nbr: Tensor,
    mask: Tensor,
    count: Tensor,
    gid: Tensor,
    group_count: Tensor,
    y: Tensor,
    w: Tensor,
}

pub(crate) fn batch(
    samples: &[GraphRef],
    mean: &[f32],
    std: &[f32],
    pos_weight: f32,
    dev: &Device,
) -> candle_core::Result<Batch> {
    let f = mean.len();
    let e: usize = samples.iter().map(|s| s.nbrs.len()).sum();
    let mut x = Vec::with_capacity(e * f);
    let mut nbr = Vec::with_capacity(e * 4);
    let mut mask = Vec::with_capacity(e * 4);
    let mut count = Vec::with_capacity(e);
    let mut gid = Vec::with_capacity(e);
    let mut gcount: Vec<f32> = Vec::new();
    let mut y = Vec::with_capacity(e);
    let mut w = Vec::with_capacity(e);
    let mut base = 0u32;
    for s in samples {
        let n = s.nbrs.len();
        for r in s.x.chunks_exact(f) {
            x.extend(
                r.iter()
                    .zip(mean.iter().zip(std))
                    .map(|(v, (m, d))| (v - m) / d),
            );
        }
        let gbase = gcount.len() as u32;
        let local = |i: usize| s.groups.get(i).copied().unwrap_or(0);
        let n_groups = (0..n).map(|i| local(i) + 1).max().unwrap_or(1) as usize;
        gcount.extend(std::iter::repeat_n(0f32, n_groups));
        let labelled = s.labels.iter().filter(|l| l.is_some()).count().max(1) as f32;
        for i in 0..n {
            let mut k = 0f32;
            for &o in &s.nbrs[i] {
                nbr.push(base + o);
                let real = o as usize != i;
                mask.push(real as u8 as f32);
                k += real as u8 as f32;
            }
            count.push(k.max(1.0));
            let g = gbase + local(i);
            gid.push(g);
            gcount[g as usize] += 1.0;
            match s.labels[i] {
                Some(pos) => {
                    y.push(pos as u8 as f32);
                    w.push(if pos { pos_weight } else { 1.0 } / labelled);
                }
                None => {
                    y.push(0.0);
                    w.push(0.0);
                }
            }
        }
        base += n as u32;
    }
    let groups = gcount.len();
    gcount.iter_mut().for_each(|c| *c = c.max(1.0));
    Ok(Batch {
        nodes: e,
        samples: samples.len(),
        groups,
        x: Tensor::from_vec(x, (e, f), dev)?,
        nbr: Tensor::from_vec(nbr, e * 4, dev)?,
        mask: Tensor::from_vec(mask, (e, 4, 1), dev)?,
        count: Tensor::from_vec(count, (e, 1), dev)?,
        gid: Tensor::from_vec(gid, e, dev)?,
        group_count: Tensor::from_vec(gcount, (groups, 1), dev)?,
        y: Tensor::from_vec(y, e, dev)?,
        w: Tensor::from_vec(w, e, dev)?,
    })
}

/// `log(1 + exp(z))`, stable.
fn softplus(z: &Tensor) -> candle_core::Result<Tensor> {
    z.relu()? + z.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?
}

/// Weighted binary cross-entropy, summed over nodes and averaged over the batch's samples.
fn loss(logits: &Tensor, b: &Batch) -> candle_core::Result<Tensor> {
    let pos = b.y.mul(&softplus(&logits.neg()?)?)?;
    let neg = b.y.affine(-1.0, 1.0)?.mul(&softplus(logits)?)?;
    (pos + neg)?.mul(&b.w)?.sum_all()? / b.samples as f64
}

/// The weights of `varmap` with the feature statistics and metadata, f16 (`half = true`) or f32.
pub(crate) fn export(
    varmap: &VarMap,
    mean: &[f32],
    std: &[f32],
    meta: &HashMap<String, String>,
    half: bool,
) -> Result<Vec<u8>> {
    export_with(
        varmap,
        &[("input.mean", mean), ("input.std", std)],
        meta,
        half,
    )
}

/// [`export`] with any named vectors beside the weights of `varmap` (the feature statistics, and what else a
/// reader needs as numbers).
pub(crate) fn export_with(
    varmap: &VarMap,
    vectors: &[(&str, &[f32])],
    meta: &HashMap<String, String>,
    half: bool,
) -> Result<Vec<u8>> {
    let dt = if half { DType::F16 } else { DType::F32 };
    let data = varmap
        .data()
        .lock()
        .map_err(|_| Error::Internal("var map lock".into()))?;
    let mut tensors: HashMap<String, Tensor> = data
        .iter()
        .map(|(k, v)| Ok((k.clone(), v.as_tensor().to_dtype(dt).map_err(ce)?)))
        .collect::<Result<_>>()?;
    drop(data);
    for &(name, v) in vectors {
        let t = Tensor::from_slice(v, v.len(), &Device::Cpu)
            .and_then(|t| t.to_dtype(dt))
            .map_err(ce)?;
        tensors.insert(name.to_string(), t);
    }
    // candle's tensors are safetensors views: the file is written in name order
    safetensors::serialize(&tensors, Some(meta.clone()))
        .map_err(|e| Error::Internal(format!("weights: {e}")))
}

/// Deterministic initial weights from `rng` (uniform in ±1/√fan-in, as the usual linear init), in name order.
pub(crate) fn init(varmap: &VarMap, rng: &mut crate::learned::Rng) -> Result<()> {
    let data = varmap
        .data()
        .lock()
        .map_err(|_| Error::Internal("var map lock".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let var = &data[name];
        let dims = var.dims().to_vec();
        // weights are [out, in]; a bias takes the fan-in of its layer's weight
        let fan_in = if dims.len() == 2 {
            dims[1]
        } else {
            let w = name.trim_end_matches("bias").to_string() + "weight";
            data.get(&w)
                .map_or(1, |w| w.dims().get(1).copied().unwrap_or(1))
        };
        let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
        let n: usize = dims.iter().product();
        let v: Vec<f32> = (0..n)
            .map(|_| (2.0 * rng.uniform() - 1.0) * bound)
            .collect();
        var.set(&Tensor::from_vec(v, dims, &Device::Cpu).map_err(ce)?)
            .map_err(ce)?;
    }
    Ok(())
}

/// The learning rate at `step` of `total`: `peak` decayed along a half cosine to a tenth of it (the seam,
/// boundary and proportions trainers).
pub(crate) fn cosine_lr(peak: f64, step: usize, total: f64) -> f64 {
    peak * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * step as f64 / total).cos()))
}

/// How [`train`] selects: the metadata key of the config, the log's name of the score, and the rule that
/// scores f16 weights on val, returning (the best threshold, its score, more to log).
pub struct Selection<'a> {
    /// Where the [`NetConfig`] goes in the metadata (`seam_config`).
    pub config_key: &'a str,
    /// The log's and metadata's name of the score (`val_f1_median`); higher is better.
    pub score_name: &'a str,
    /// f16 weights → (threshold, score, extra JSON fields for the log line).
    pub score: &'a dyn Fn(&[u8]) -> Result<(f32, f64, serde_json::Value)>,
}

/// The best of `scores` ((threshold, score) pairs; 0.5 and -inf when empty) and the list for the log
/// (`val_f1_by_threshold`): what a [`Selection::score`] that tries several thresholds returns.
pub fn best_threshold(scores: &[(f32, f64)]) -> (f32, f64, serde_json::Value) {
    let (t, f) =
        scores.iter().copied().fold(
            (0.5, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let by: Vec<Vec<f64>> = scores.iter().map(|(t, f)| vec![*t as f64, *f]).collect();
    (t, f, serde_json::json!({ "val_f1_by_threshold": by }))
}

/// What [`train`] returns: the best weights and what was measured.
#[derive(Debug, Clone)]
pub struct Trained {
    /// f16 safetensors of the best epoch (the threshold in its config is its best on val).
    pub weights: Vec<u8>,
    /// Its epoch (1-based) and val score.
    pub best: (usize, f64),
    /// One JSON line per epoch.
    pub log: Vec<String>,
}

/// Train on `train` (nodes with `features` features), select on val by `select`; `log` receives each
/// epoch's line, `on_best` the weights of each new best epoch (to keep on disk as a checkpoint); `meta` goes
/// into the weight file (with the config).
pub fn train<S: GraphSample>(
    train: &[S],
    features: usize,
    opts: &TrainOptions,
    select: &Selection,
    meta: &HashMap<String, String>,
    log: &mut dyn FnMut(&str),
    on_best: &mut dyn FnMut(&[u8]),
) -> Result<Trained> {
    if train.is_empty() {
        return Err(Error::InvalidOption {
            name: "data",
            reason: "training needs training samples".into(),
        });
    }
    // feature statistics and the class balance, over the training nodes
    let mut mean = vec![0f64; features];
    let mut sq = vec![0f64; features];
    let mut n = 0f64;
    let (mut pos, mut labelled) = (0usize, 0usize);
    for s in train {
        let g = s.graph();
        if g.x.len() != g.nbrs.len() * features || g.labels.len() != g.nbrs.len() {
            return Err(Error::Internal(
                "training sample of inconsistent size".into(),
            ));
        }
        for r in g.x.chunks_exact(features) {
            for j in 0..features {
                mean[j] += r[j] as f64;
                sq[j] += (r[j] as f64).powi(2);
            }
            n += 1.0;
        }
        pos += g.labels.iter().filter(|l| **l == Some(true)).count();
        labelled += g.labels.iter().filter(|l| l.is_some()).count();
    }
    let n = n.max(1.0);
    let mean: Vec<f32> = mean.iter().map(|m| (m / n) as f32).collect();
    let std: Vec<f32> = sq
        .iter()
        .zip(&mean)
        .map(|(s, &m)| ((s / n - (m as f64).powi(2)).max(0.0).sqrt() as f32).max(1e-3))
        .collect();
    let pos_weight = ((labelled - pos) as f32 / pos.max(1) as f32).clamp(1.0, 20.0);
    let dev = Device::Cpu;
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &dev);
    let hidden = opts.hidden.max(2);
    let net = Net::new(vb, features, hidden, opts.rounds).map_err(ce)?;
    let mut rng = crate::learned::Rng::new(opts.seed);
    init(&varmap, &mut rng)?;
    let mut adam = candle_nn::AdamW::new(
        varmap.all_vars(),
        candle_nn::ParamsAdamW {
            lr: opts.lr,
            weight_decay: 1e-4,
            ..Default::default()
        },
    )
    .map_err(ce)?;
    let config_json =
        |c: &NetConfig| serde_json::to_string(c).map_err(|e| Error::Internal(e.to_string()));
    // batches of whole samples, shuffled each epoch
    let mut order: Vec<usize> = (0..train.len()).collect();
    let steps_per_epoch =
        train.iter().map(|s| s.graph().nbrs.len()).sum::<usize>() / opts.batch_edges.max(1) + 1;
    let total = (steps_per_epoch * opts.epochs.max(1)) as f64;
    let mut step = 0usize;
    let mut best: Option<(usize, f64, Vec<u8>)> = None;
    let mut lines = Vec::new();
    for epoch in 1..=opts.epochs.max(1) {
        rng.shuffle(&mut order);
        let mut group: Vec<GraphRef> = Vec::new();
        let mut size = 0;
        let (mut sum, mut batches) = (0f64, 0usize);
        let t0 = std::time::Instant::now();
        for (k, &i) in order.iter().enumerate() {
            let g = train[i].graph();
            size += g.nbrs.len();
            group.push(g);
            if size < opts.batch_edges && k + 1 < order.len() {
                continue;
            }
            adam.set_learning_rate(cosine_lr(opts.lr, step, total));
            let b = batch(&group, &mean, &std, pos_weight, &dev).map_err(ce)?;
            let l = loss(&net.forward(&b).map_err(ce)?, &b).map_err(ce)?;
            adam.backward_step(&l).map_err(ce)?;
            sum += l.to_scalar::<f32>().map_err(ce)? as f64;
            batches += 1;
            step += 1;
            group.clear();
            size = 0;
        }
        // validate through the shipped inference path, from the f16 weights
        let mut m = meta.clone();
        let cfg = NetConfig {
            hidden,
            rounds: opts.rounds,
            threshold: 0.5,
        };
        m.insert(select.config_key.into(), config_json(&cfg)?);
        let bytes = export(&varmap, &mean, &std, &m, true)?;
        let (t, score, extra) = (select.score)(&bytes)?;
        let mut line = serde_json::json!({
            "epoch": epoch,
            "loss": sum / batches.max(1) as f64,
            "secs": t0.elapsed().as_secs_f64(),
            select.score_name: score,
            "val_threshold": t,
        });
        if let (Some(l), serde_json::Value::Object(x)) = (line.as_object_mut(), extra) {
            l.extend(x);
        }
        let line = line.to_string();
        log(&line);
        lines.push(line);
        if best.as_ref().is_none_or(|b| score > b.1) {
            let cfg = NetConfig {
                threshold: t,
                ..cfg
            };
            m.insert(select.config_key.into(), config_json(&cfg)?);
            m.insert(select.score_name.into(), format!("{score:.4}"));
            m.insert("epoch".into(), epoch.to_string());
            let bytes = export(&varmap, &mean, &std, &m, true)?;
            on_best(&bytes);
            best = Some((epoch, score, bytes));
        }
    }
    let (epoch, score, weights) = best.ok_or_else(|| Error::Internal("no epoch ran".into()))?;
    Ok(Trained {
        weights,
        best: (epoch, score),
        log: lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gnn::EdgeNet;

    #[test]
    fn the_candle_twin_and_the_shipped_inference_agree() {
        // a ring of 40 nodes in two groups (the second one's features shifted), neighbours at distance 1 and 2, one missing (padding)
        let n = 40usize;
        let f = 5usize;
        let x: Vec<f32> = (0..n * f)
            .map(|i| ((i * 37 % 11) as f32) / 7.0 - 0.5 + if i / f >= 25 { 2.0 } else { 0.0 })
            .collect();
        let nbrs: Vec<[u32; 4]> = (0..n)
            .map(|i| {
                let r = |d: isize| ((i as isize + d).rem_euclid(n as isize)) as u32;
                [r(-1), r(1), r(2), if i % 3 == 0 { i as u32 } else { r(-2) }]
            })
            .collect();
        let groups: Vec<u32> = (0..n as u32).map(|i| (i >= 25) as u32).collect();
        let labels = vec![Some(false); n];
        let g = GraphRef {
            x: &x,
            nbrs: &nbrs,
            groups: &groups,
            labels: &labels,
        };
        let dev = Device::Cpu;
        let varmap = VarMap::new();
        let net = Net::new(VarBuilder::from_varmap(&varmap, DType::F32, &dev), f, 8, 2).unwrap();
        // seeded weights: the checks below hold for this net, not for whatever candle's own init draws
        init(&varmap, &mut crate::learned::Rng::new(7)).unwrap();
        let mean = vec![0.1f32; f];
        let std = vec![0.9f32; f];
        let b = batch(&[g], &mean, &std, 1.0, &dev).unwrap();
        let logits = net.forward(&b).unwrap().to_vec1::<f32>().unwrap();
        let cfg = NetConfig {
            hidden: 8,
            rounds: 2,
            threshold: 0.5,
        };
        let meta = HashMap::from([("cfg".to_string(), serde_json::to_string(&cfg).unwrap())]);
        let shipped = |half| {
            EdgeNet::from_safetensors(
                &export(&varmap, &mean, &std, &meta, half).unwrap(),
                "cfg",
                f,
                "test",
            )
            .unwrap()
        };
        let p = shipped(false)
            .probabilities(&x, &nbrs, Some(&groups))
            .unwrap();
        for e in 0..n {
            let q = 1.0 / (1.0 + (-logits[e]).exp());
            assert!((p[e] - q).abs() < 1e-4, "node {e}: {} vs {q}", p[e]);
        }
        // the groups matter: one group gives other numbers
        let one = shipped(false).probabilities(&x, &nbrs, None).unwrap();
        assert!(p.iter().zip(&one).any(|(a, b)| (a - b).abs() > 1e-3));
        // f16 weights stay within f16 rounding
        let q = shipped(true)
            .probabilities(&x, &nbrs, Some(&groups))
            .unwrap();
        assert!(p.iter().zip(&q).all(|(a, b)| (a - b).abs() < 2e-2));
        // malformed input is refused, not a panic
        assert!(shipped(true).probabilities(&x[1..], &nbrs, None).is_none());
        let mut far = nbrs.clone();
        far[0][0] = n as u32;
        assert!(shipped(true).probabilities(&x, &far, None).is_none());
    }
}
