//! Training the seam model (native, `learned` feature): a dataset split → one [`SeamSample`] per mesh (its
//! [`EdgeGraph`], features, and the artist's seams as labels) → the candle twin of [`SeamNet`] trained with a
//! weighted binary cross-entropy and AdamW → f16 safetensors that [`SeamNet::from_safetensors`] reads.
//!
//! Labels are the seams of UV set 0 on the welded mesh (`docs/METRICS.md`). Every mesh weighs the same in the
//! loss whatever its size (its edges share a weight of 1), and seam edges are weighted up by the ratio of
//! non-seams to seams, so the model ranks edges the way the per-mesh F1 judges them. Selection: after each
//! epoch the weights are read back as a [`SeamNet`] (the inference path that ships) and scored on the
//! validation split: the median over meshes of the per-edge seam F1 at the best of a few thresholds. The best
//! epoch's weights are kept.
//!
//! | item | what |
//! |---|---|
//! | [`load_split`] | manifest split → samples (on threads) |
//! | [`TrainOptions`] | width, rounds, epochs, learning rate, batch size, seed |
//! | [`train`] | the training run, with a log line per epoch |
//! | [`edge_f1`], [`seam_scores`] | per-mesh precision, recall and F1 (and islands ratio) against the labels |
//! | [`load_split_meshes`] | [`load_split`] with the meshes kept (for scoring an executor) |

use std::collections::HashMap;
use std::path::Path;

use candle_core::{DType, Device, Tensor};
use candle_nn::{linear, Linear, Module, Optimizer, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use super::graph::{EdgeGraph, FEATURES};
use super::net::{SeamConfig, SeamNet};
use crate::{Error, Result};

/// One mesh's edges, features and labels.
#[derive(Debug, Clone)]
pub struct SeamSample {
    /// The file (relative to the dataset).
    pub name: String,
    /// The edge graph over all faces.
    pub graph: EdgeGraph,
    /// `[edges, FEATURES]`.
    pub features: Vec<f32>,
    /// The artist's seams, per edge (`None`: not interior).
    pub labels: Vec<Option<bool>>,
}

impl SeamSample {
    /// The sample of one mesh with UV set 0 (the artist's layout).
    pub fn of_mesh(name: String, mesh: &crate::Mesh) -> Result<SeamSample> {
        let layout = mesh.uv_layout(0)?;
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let graph = EdgeGraph::new(mesh, &all);
        let features = graph.features(mesh);
        let labels = graph.labels(mesh, &layout);
        Ok(SeamSample {
            name,
            graph,
            features,
            labels,
        })
    }
}

/// The manifest rows of `split` as samples (meshes that fail to load or have no UVs are left out and
/// counted in the second value).
pub fn load_split(dataset: &Path, split: &str, threads: usize) -> Result<(Vec<SeamSample>, usize)> {
    let (kept, failed) = load(dataset, split, threads, |f, m| SeamSample::of_mesh(f, &m))?;
    Ok((kept, failed))
}

/// [`load_split`] keeping each sample's mesh too (what scoring an executor needs).
pub fn load_split_meshes(
    dataset: &Path,
    split: &str,
    threads: usize,
) -> Result<(Vec<(SeamSample, crate::Mesh)>, usize)> {
    load(dataset, split, threads, |f, m| {
        Ok((SeamSample::of_mesh(f, &m)?, m))
    })
}

/// Every file of `split`, read and turned into `make(name, mesh)` on threads; the failures counted.
fn load<R: Send>(
    dataset: &Path,
    split: &str,
    threads: usize,
    make: impl Fn(String, crate::Mesh) -> Result<R> + Sync,
) -> Result<(Vec<R>, usize)> {
    let files = crate::learned::train::split_files(dataset, split)?;
    let parts = crate::learned::train::par_map(&files, threads, |f| {
        std::fs::read(dataset.join(f))
            .map_err(Error::from)
            .and_then(|b| crate::io::load(&b, &Default::default()))
            .and_then(|a| make(f.clone(), a.mesh))
    })?;
    let failed = parts.iter().filter(|p| p.is_err()).count();
    Ok((parts.into_iter().filter_map(|p| p.ok()).collect(), failed))
}

/// Options of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Hidden width. Default 32.
    pub hidden: usize,
    /// Message-passing rounds. Default 3.
    pub rounds: usize,
    /// Passes over the training meshes. Default 12.
    pub epochs: usize,
    /// Peak learning rate (AdamW, cosine decay to a tenth). Default 3e-3.
    pub lr: f64,
    /// Edges per batch (whole meshes). Default 8,000.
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
    Error::Solver(format!("seam training: {e}"))
}

/// The candle twin of [`SeamNet`] (same names, same arithmetic).
struct Net {
    enc: [Linear; 2],
    rounds: Vec<[Linear; 2]>,
    head: [Linear; 2],
    hidden: usize,
}

impl Net {
    fn new(vb: VarBuilder, hidden: usize, rounds: usize) -> candle_core::Result<Net> {
        let h = hidden;
        Ok(Net {
            enc: [
                linear(FEATURES, h, vb.pp("enc.0"))?,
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

    /// Logits `[E]` of a batch.
    fn forward(&self, b: &Batch) -> candle_core::Result<Tensor> {
        let e = b.edges;
        let hw = self.hidden;
        let mut h = self.enc[1].forward(&self.enc[0].forward(&b.x)?.relu()?)?;
        for [a, bb] in &self.rounds {
            let hn = h.index_select(&b.nbr, 0)?.reshape((e, 4, hw))?;
            let mean = hn.broadcast_mul(&b.mask)?.sum(1)?.broadcast_div(&b.count)?;
            let max = hn.max(1)?.maximum(&h)?;
            let g = Tensor::zeros((b.graphs, hw), DType::F32, h.device())?
                .index_add(&b.gid, &h, 0)?
                .broadcast_div(&b.graph_count)?
                .index_select(&b.gid, 0)?;
            let m = Tensor::cat(&[&h, &mean, &max, &g], 1)?;
            h = (&h + bb.forward(&a.forward(&m)?.relu()?)?)?;
        }
        self.head[1]
            .forward(&self.head[0].forward(&h)?.relu()?)?
            .squeeze(1)
    }
}

/// Several meshes' edges as one graph.
struct Batch {
    edges: usize,
    graphs: usize,
    x: Tensor,
    nbr: Tensor,
    mask: Tensor,
    count: Tensor,
    gid: Tensor,
    graph_count: Tensor,
    y: Tensor,
    w: Tensor,
}

fn batch(
    samples: &[&SeamSample],
    mean: &[f32],
    std: &[f32],
    pos_weight: f32,
    dev: &Device,
) -> candle_core::Result<Batch> {
    let e: usize = samples.iter().map(|s| s.graph.len()).sum();
    let mut x = Vec::with_capacity(e * FEATURES);
    let mut nbr = Vec::with_capacity(e * 4);
    let mut mask = Vec::with_capacity(e * 4);
    let mut count = Vec::with_capacity(e);
    let mut gid = Vec::with_capacity(e);
    let mut gcount = Vec::with_capacity(samples.len());
    let mut y = Vec::with_capacity(e);
    let mut w = Vec::with_capacity(e);
    let mut base = 0u32;
    for (g, s) in samples.iter().enumerate() {
        let n = s.graph.len();
        for r in s.features.chunks_exact(FEATURES) {
            x.extend(
                r.iter()
                    .zip(mean.iter().zip(std))
                    .map(|(v, (m, d))| (v - m) / d),
            );
        }
        let labelled = s.labels.iter().filter(|l| l.is_some()).count().max(1) as f32;
        for i in 0..n {
            let mut k = 0f32;
            for &o in &s.graph.nbrs[i] {
                nbr.push(base + o);
                let real = o as usize != i;
                mask.push(real as u8 as f32);
                k += real as u8 as f32;
            }
            count.push(k.max(1.0));
            gid.push(g as u32);
            match s.labels[i] {
                Some(seam) => {
                    y.push(seam as u8 as f32);
                    w.push(if seam { pos_weight } else { 1.0 } / labelled);
                }
                None => {
                    y.push(0.0);
                    w.push(0.0);
                }
            }
        }
        gcount.push(n.max(1) as f32);
        base += n as u32;
    }
    Ok(Batch {
        edges: e,
        graphs: samples.len(),
        x: Tensor::from_vec(x, (e, FEATURES), dev)?,
        nbr: Tensor::from_vec(nbr, e * 4, dev)?,
        mask: Tensor::from_vec(mask, (e, 4, 1), dev)?,
        count: Tensor::from_vec(count, (e, 1), dev)?,
        gid: Tensor::from_vec(gid, e, dev)?,
        graph_count: Tensor::from_vec(gcount, (samples.len(), 1), dev)?,
        y: Tensor::from_vec(y, e, dev)?,
        w: Tensor::from_vec(w, e, dev)?,
    })
}

/// `log(1 + exp(z))`, stable.
fn softplus(z: &Tensor) -> candle_core::Result<Tensor> {
    z.relu()? + z.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?
}

/// Weighted binary cross-entropy, summed over edges and averaged over the batch's meshes.
fn loss(logits: &Tensor, b: &Batch) -> candle_core::Result<Tensor> {
    let pos = b.y.mul(&softplus(&logits.neg()?)?)?;
    let neg = b.y.affine(-1.0, 1.0)?.mul(&softplus(logits)?)?;
    (pos + neg)?.mul(&b.w)?.sum_all()? / b.graphs as f64
}

/// Per-mesh scores of thresholded seam probabilities against the labels (`docs/METRICS.md`: an empty set
/// counts 1 for its ratio): (precision, recall, F1).
pub fn edge_f1(prob: &[f32], labels: &[Option<bool>], threshold: f32) -> (f64, f64, f64) {
    let (mut tp, mut pred, mut art) = (0usize, 0usize, 0usize);
    for (p, l) in prob.iter().zip(labels) {
        let Some(l) = l else { continue };
        let cut = *p >= threshold;
        tp += (cut && *l) as usize;
        pred += cut as usize;
        art += *l as usize;
    }
    crate::metrics::precision_recall_f1(tp, pred, art)
}

/// Per edge of `graph`, whether `cut` makes it a seam (its faces in different charts, or a cut inside one).
pub fn cut_seams(graph: &EdgeGraph, cut: &super::Cut) -> Vec<bool> {
    let chart: HashMap<u32, usize> = cut
        .charts
        .iter()
        .enumerate()
        .flat_map(|(c, m)| m.iter().map(move |&f| (f, c)))
        .collect();
    let slits: std::collections::HashSet<[u32; 2]> = cut.slits.iter().copied().collect();
    (0..graph.len())
        .map(|e| {
            let [f, g] = graph.edge_faces[e];
            graph.interior[e]
                && (slits.contains(&graph.edges[e])
                    || chart.get(&graph.faces[f as usize]) != chart.get(&graph.faces[g as usize]))
        })
        .collect()
}

/// Islands of a seam set: faces connected across interior edges that are not seams.
pub fn islands(graph: &EdgeGraph, seam: &[bool]) -> usize {
    let mut uf = crate::mesh::UnionFind::new(graph.faces.len());
    for e in 0..graph.len() {
        if graph.interior[e] && !seam[e] {
            let [f, g] = graph.edge_faces[e];
            uf.union(f, g);
        }
    }
    (0..graph.faces.len() as u32)
        .filter(|&f| uf.find(f) == f)
        .count()
}

/// One mesh's scores of a seam set against the artist's: (precision, recall, F1, islands / artist islands).
pub fn seam_scores(graph: &EdgeGraph, seam: &[bool], labels: &[Option<bool>]) -> [f64; 4] {
    let (mut tp, mut pred, mut art) = (0, 0, 0);
    let artist: Vec<bool> = labels.iter().map(|l| *l == Some(true)).collect();
    for e in 0..graph.len() {
        if labels[e].is_some() {
            tp += (seam[e] && artist[e]) as usize;
            pred += seam[e] as usize;
            art += artist[e] as usize;
        }
    }
    let (p, r, f) = crate::metrics::precision_recall_f1(tp, pred, art);
    [
        p,
        r,
        f,
        islands(graph, seam) as f64 / islands(graph, &artist).max(1) as f64,
    ]
}

/// Thresholds tried on val.
pub const THRESHOLDS: [f32; 13] = [
    0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95,
];

/// The median per-mesh F1 of `net` on `samples` at each of [`THRESHOLDS`].
pub fn validate(net: &SeamNet, samples: &[SeamSample]) -> Vec<(f32, f64)> {
    let probs: Vec<Vec<f32>> = samples
        .iter()
        .map(|s| net.probabilities(&s.graph, &s.features))
        .collect();
    THRESHOLDS
        .iter()
        .map(|&t| {
            let f: Vec<f64> = samples
                .iter()
                .zip(&probs)
                .map(|(s, p)| edge_f1(p, &s.labels, t).2)
                .collect();
            (t, crate::metrics::median(&f))
        })
        .collect()
}

/// The weights of `varmap` with the feature statistics and metadata, f16 (`half = true`) or f32.
fn export(
    varmap: &VarMap,
    mean: &[f32],
    std: &[f32],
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
    for (name, v) in [("input.mean", mean), ("input.std", std)] {
        let t = Tensor::from_slice(v, FEATURES, &Device::Cpu)
            .and_then(|t| t.to_dtype(dt))
            .map_err(ce)?;
        tensors.insert(name.to_string(), t);
    }
    // candle's tensors are safetensors views: the file is written in name order
    safetensors::serialize(&tensors, Some(meta.clone()))
        .map_err(|e| Error::Internal(format!("seam weights: {e}")))
}

/// Deterministic initial weights from `rng` (uniform in ±1/√fan-in, as the usual linear init), in name order.
fn init(varmap: &VarMap, rng: &mut crate::learned::Rng) -> Result<()> {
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

/// What [`train`] returns: the best weights and what was measured.
#[derive(Debug, Clone)]
pub struct Trained {
    /// f16 safetensors of the best epoch (the threshold in its config is the best on val).
    pub weights: Vec<u8>,
    /// Its epoch (1-based) and val median F1.
    pub best: (usize, f64),
    /// One JSON line per epoch.
    pub log: Vec<String>,
}

/// Train on `train`, select on `val`; `log` receives each epoch's line, `best` the weights of each new best
/// epoch (to keep on disk as a checkpoint); `meta` goes into the weight file (with the config).
pub fn train(
    train: &[SeamSample],
    val: &[SeamSample],
    opts: &TrainOptions,
    meta: &HashMap<String, String>,
    log: &mut dyn FnMut(&str),
    on_best: &mut dyn FnMut(&[u8]),
) -> Result<Trained> {
    if train.is_empty() || val.is_empty() {
        return Err(Error::InvalidOption {
            name: "data",
            reason: "seam training needs train and val meshes".into(),
        });
    }
    // feature statistics and the class balance, over the training edges
    let mut mean = vec![0f64; FEATURES];
    let mut sq = vec![0f64; FEATURES];
    let mut n = 0f64;
    let (mut seams, mut labelled) = (0usize, 0usize);
    for s in train {
        for r in s.features.chunks_exact(FEATURES) {
            for j in 0..FEATURES {
                mean[j] += r[j] as f64;
                sq[j] += (r[j] as f64).powi(2);
            }
            n += 1.0;
        }
        seams += s.labels.iter().filter(|l| **l == Some(true)).count();
        labelled += s.labels.iter().filter(|l| l.is_some()).count();
    }
    let mean: Vec<f32> = mean.iter().map(|m| (m / n) as f32).collect();
    let std: Vec<f32> = sq
        .iter()
        .zip(&mean)
        .map(|(s, &m)| ((s / n - (m as f64).powi(2)).max(0.0).sqrt() as f32).max(1e-3))
        .collect();
    let pos_weight = ((labelled - seams) as f32 / seams.max(1) as f32).clamp(1.0, 20.0);
    let dev = Device::Cpu;
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &dev);
    let net = Net::new(vb, opts.hidden.max(2), opts.rounds).map_err(ce)?;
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
    // batches of whole meshes, shuffled each epoch
    let mut order: Vec<usize> = (0..train.len()).collect();
    let steps_per_epoch =
        train.iter().map(|s| s.graph.len()).sum::<usize>() / opts.batch_edges.max(1) + 1;
    let total = (steps_per_epoch * opts.epochs.max(1)) as f64;
    let mut step = 0usize;
    let mut best: Option<(usize, f64, Vec<u8>)> = None;
    let mut lines = Vec::new();
    for epoch in 1..=opts.epochs.max(1) {
        for i in (1..order.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        let mut group: Vec<&SeamSample> = Vec::new();
        let mut size = 0;
        let (mut sum, mut batches) = (0f64, 0usize);
        let t0 = std::time::Instant::now();
        for (k, &i) in order.iter().enumerate() {
            group.push(&train[i]);
            size += train[i].graph.len();
            if size < opts.batch_edges && k + 1 < order.len() {
                continue;
            }
            let lr = opts.lr
                * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * step as f64 / total).cos()));
            adam.set_learning_rate(lr);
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
        let cfg = SeamConfig {
            hidden: opts.hidden.max(2),
            rounds: opts.rounds,
            threshold: 0.5,
        };
        m.insert(
            "seam_config".into(),
            serde_json::to_string(&cfg).map_err(|e| Error::Internal(e.to_string()))?,
        );
        let bytes = export(&varmap, &mean, &std, &m, true)?;
        let fused = SeamNet::from_safetensors(&bytes)?;
        let scores = validate(&fused, val);
        let (t, f1) =
            scores.iter().copied().fold(
                (0.5, f64::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            );
        let line = serde_json::json!({
            "epoch": epoch,
            "loss": sum / batches.max(1) as f64,
            "secs": t0.elapsed().as_secs_f64(),
            "val_f1_median": f1,
            "val_threshold": t,
            "val_f1_by_threshold": scores.iter().map(|(t, f)| vec![*t as f64, *f]).collect::<Vec<_>>(),
        })
        .to_string();
        log(&line);
        lines.push(line);
        if best.as_ref().is_none_or(|b| f1 > b.1) {
            let cfg = SeamConfig {
                threshold: t,
                ..cfg
            };
            m.insert(
                "seam_config".into(),
                serde_json::to_string(&cfg).map_err(|e| Error::Internal(e.to_string()))?,
            );
            m.insert("val_f1_median".into(), format!("{f1:.4}"));
            m.insert("epoch".into(), epoch.to_string());
            let bytes = export(&varmap, &mean, &std, &m, true)?;
            on_best(&bytes);
            best = Some((epoch, f1, bytes));
        }
    }
    let (epoch, f1, weights) = best.ok_or_else(|| Error::Internal("no epoch ran".into()))?;
    Ok(Trained {
        weights,
        best: (epoch, f1),
        log: lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_candle_twin_and_the_shipped_inference_agree() {
        // a small real-ish mesh: a 6 x 6 grid folded along a crease
        let mut p = Vec::new();
        for j in 0..6 {
            for i in 0..6 {
                let x = i as f32;
                p.push(glam::Vec3::new(
                    x,
                    j as f32,
                    if i > 2 { (x - 2.0) * 0.8 } else { 0.0 },
                ));
            }
        }
        let mut t = Vec::new();
        for j in 0..5u32 {
            for i in 0..5u32 {
                let v = j * 6 + i;
                t.push([v, v + 1, v + 7]);
                t.push([v, v + 7, v + 6]);
            }
        }
        let uv: Vec<glam::Vec2> = p.iter().map(|q| glam::Vec2::new(q.x, q.y)).collect();
        let mesh = crate::Mesh::from_triangles(&p, &t, Some(&uv)).unwrap();
        let s = SeamSample::of_mesh("grid".into(), &mesh).unwrap();
        let dev = Device::Cpu;
        let varmap = VarMap::new();
        let net = Net::new(VarBuilder::from_varmap(&varmap, DType::F32, &dev), 8, 2).unwrap();
        let mean = vec![0.1f32; FEATURES];
        let std = vec![0.9f32; FEATURES];
        let b = batch(&[&s], &mean, &std, 1.0, &dev).unwrap();
        let logits = net.forward(&b).unwrap().to_vec1::<f32>().unwrap();
        let cfg = SeamConfig {
            hidden: 8,
            rounds: 2,
            threshold: 0.5,
        };
        let meta = HashMap::from([(
            "seam_config".to_string(),
            serde_json::to_string(&cfg).unwrap(),
        )]);
        let fused = SeamNet::from_safetensors(&export(&varmap, &mean, &std, &meta, false).unwrap())
            .unwrap();
        let p = fused.probabilities(&s.graph, &s.features);
        let mut checked = 0;
        for e in 0..s.graph.len() {
            if s.graph.interior[e] {
                let q = 1.0 / (1.0 + (-logits[e]).exp());
                assert!((p[e] - q).abs() < 1e-4, "edge {e}: {} vs {q}", p[e]);
                checked += 1;
            }
        }
        assert!(checked > 50);
        // and f16 weights stay within f16 rounding
        let f16 =
            SeamNet::from_safetensors(&export(&varmap, &mean, &std, &meta, true).unwrap()).unwrap();
        let q = f16.probabilities(&s.graph, &s.features);
        assert!(p.iter().zip(&q).all(|(a, b)| (a - b).abs() < 2e-2));
    }

    #[test]
    fn f1_counts_an_empty_set_as_one() {
        let labels = [Some(true), Some(false), None, Some(false)];
        assert_eq!(
            edge_f1(&[0.9, 0.1, 0.9, 0.2], &labels, 0.5),
            (1.0, 1.0, 1.0)
        );
        let (p, r, f) = edge_f1(&[0.9, 0.9, 0.0, 0.9], &labels, 0.5);
        assert_eq!((p, r), (1.0 / 3.0, 1.0));
        assert!((f - 0.5).abs() < 1e-12);
        assert_eq!(edge_f1(&[0.1; 4], &[Some(false); 4], 0.5).2, 1.0);
    }
}
