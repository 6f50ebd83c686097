//! Native training: charts from an artist-UV dataset, boundary-weighted flow matching, then Model-in-the-Loop
//! fine-tuning, with AdamW, warm-up + cosine schedule, gradient clipping, an EMA of the weights, checkpoints
//! and resume, validation, and a JSON log.
//!
//! Pipeline: [`load_charts`] (manifest split → charts → [`super::features::encode`] + targets, filtered and
//! counted) → [`Trainer::run`] (batches of many charts under a vertex budget → [`super::loss`] → AdamW +
//! EMA) → `runs/<name>/{checkpoint.safetensors, state.json, log.jsonl, model.safetensors}`.
//! `dreamuv train --config small --out runs/small` is the command line; `--resume` continues a run.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::features::{self, ChartGraph};
use super::loss::{self, LossWeights};
use super::model::{Config, Prior};
use super::net::{self, ce, FlowNet, GraphBatch};
use super::sampler::{self, Rng, SampleOptions};
use super::Fused;
use crate::charts::{self, Connectivity};
use crate::{classic, metrics, Error, Result};

/// Everything a training run needs; saved in the run folder and in the weights' metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// The model.
    pub model: Config,
    /// Stage 1 (flow matching) optimiser steps. Default 3000.
    pub steps: usize,
    /// Stage 2 (Model-in-the-Loop) steps after stage 1. Default 500.
    pub mitl_steps: usize,
    /// Vertex budget of one batch (many charts in one graph). Default 3000.
    pub batch_vertices: usize,
    /// Peak learning rate. Default 2e-3.
    pub lr: f64,
    /// Learning rate of stage 2. Default 3e-4.
    pub mitl_lr: f64,
    /// Linear warm-up steps. Default 100.
    pub warmup: usize,
    /// AdamW weight decay. Default 1e-4.
    pub weight_decay: f64,
    /// Global gradient-norm clip. Default 1.0.
    pub clip: f64,
    /// EMA decay per step. Default 0.995.
    pub ema_decay: f64,
    /// Loss weights (paper: boundary 1.0, interior 0.1; `interior = 1` is the uniform "base" variant).
    pub weights: LossWeights,
    /// Charts larger than this many vertices are left out of training. Default 1500.
    pub max_chart_vertices: usize,
    /// Smallest chart (triangles). Default 4.
    pub min_triangles: usize,
    /// Validate every N steps. Default 250.
    pub val_every: usize,
    /// Validation charts (the first N of the shuffled val split). Default 300.
    pub val_charts: usize,
    /// Checkpoint every N steps. Default 250.
    pub checkpoint_every: usize,
    /// Seed of shuffling, times and noise. Default 0.
    pub seed: u64,
    /// Compute device: "cpu" (the only one built by default).
    pub device: String,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            model: Config::default(),
            steps: 3000,
            mitl_steps: 500,
            batch_vertices: 3000,
            lr: 2e-3,
            mitl_lr: 3e-4,
            warmup: 100,
            weight_decay: 1e-4,
            clip: 1.0,
            ema_decay: 0.995,
            weights: LossWeights::default(),
            max_chart_vertices: 1500,
            min_triangles: 4,
            val_every: 250,
            val_charts: 300,
            checkpoint_every: 250,
            seed: 0,
            device: "cpu".into(),
        }
    }
}

/// One training or validation sample.
#[derive(Debug, Clone)]
pub struct TrainChart {
    /// Encoded chart.
    pub graph: ChartGraph,
    /// Target layout `x_1` (normalised units, in the model's frame).
    pub target: Vec<[f32; 2]>,
    /// Chart triangles.
    pub tris: Vec<[u32; 3]>,
    /// Chart positions (model units, for metrics).
    pub positions: Vec<Vec3>,
    /// The artist's UV (for artist_rmse).
    pub artist: Vec<Vec2>,
}

/// Charts of a split with the counts of what was dropped and why.
#[derive(Debug, Default)]
pub struct ChartSet {
    /// Usable charts.
    pub charts: Vec<TrainChart>,
    /// Dropped charts by reason.
    pub dropped: BTreeMap<String, usize>,
    /// Meshes read.
    pub meshes: usize,
}

/// The `path` of every row of `split` in `dataset`'s manifest.jsonl (relative to `dataset`), sorted.
pub fn split_files(dataset: &Path, split: &str) -> Result<Vec<String>> {
    let manifest = dataset.join("manifest.jsonl");
    let text = std::fs::read_to_string(&manifest)
        .map_err(|e| Error::Io(format!("{}: {e}", manifest.display())))?;
    let mut files = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let row: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| Error::Io(format!("{}: {e}", manifest.display())))?;
        if row.get("split").and_then(|s| s.as_str()) == Some(split) {
            if let Some(p) = row.get("path").and_then(|p| p.as_str()) {
                files.push(p.to_string());
            }
        }
    }
    files.sort();
    Ok(files)
}

/// `f` of every item, on `threads` threads (each takes the next item as it finishes one), in input order.
pub fn par_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Result<Vec<R>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let parts = std::sync::Mutex::new(Vec::with_capacity(items.len()));
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                if let Ok(mut p) = parts.lock() {
                    p.push((i, r));
                }
            });
        }
    });
    let mut parts = parts
        .into_inner()
        .map_err(|_| Error::Internal("loader thread panicked".into()))?;
    parts.sort_by_key(|p| p.0);
    Ok(parts.into_iter().map(|p| p.1).collect())
}

/// The checkout's commit (`git rev-parse HEAD`), empty where there is none.
pub fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Read the manifest rows of `split` and turn every usable chart of their UV set 0 into a sample: at least
/// `min_triangles`, a disk (or with holes), no face flipped within the chart, non-zero area, at most
/// `max_chart_vertices`. Runs on `threads` threads.
pub fn load_charts(
    dataset: &Path,
    split: &str,
    cfg: &TrainConfig,
    threads: usize,
) -> Result<ChartSet> {
    let files: Vec<PathBuf> = split_files(dataset, split)?
        .iter()
        .map(|p| dataset.join(p))
        .collect();
    let parts = par_map(&files, threads, |f| charts_of_file(f, cfg))?;
    let mut set = ChartSet {
        meshes: files.len(),
        ..Default::default()
    };
    for (charts, dropped) in parts {
        set.charts.extend(charts);
        for (k, v) in dropped {
            *set.dropped.entry(k).or_default() += v;
        }
    }
    Ok(set)
}

/// Largest |coordinate| of a training layout (charts have unit area and zero mean) that is kept.
const MAX_EXTENT: f32 = 6.0;

fn extent(uv: &[[f32; 2]]) -> f32 {
    uv.iter()
        .flat_map(|p| [p[0].abs(), p[1].abs()])
        .fold(0.0, f32::max)
}

fn charts_of_file(path: &Path, cfg: &TrainConfig) -> (Vec<TrainChart>, BTreeMap<String, usize>) {
    let mut dropped = BTreeMap::new();
    let mut out = Vec::new();
    let mut drop = |r: &str| *dropped.entry(r.to_string()).or_default() += 1;
    let asset = match std::fs::read(path)
        .map_err(Error::from)
        .and_then(|b| crate::io::load(&b, &Default::default()))
    {
        Ok(a) => a,
        Err(_) => {
            drop("file_failed");
            return (out, dropped);
        }
    };
    let Ok(layout) = asset.mesh.uv_layout(0) else {
        drop("no_uv");
        return (out, dropped);
    };
    for c in charts::from_layout(&asset.mesh, &layout, Connectivity::Edge) {
        if c.len() < cfg.min_triangles {
            drop("too_small");
        } else if !c.is_flattenable() {
            drop("not_a_disk");
        } else if c.positions.len() > cfg.max_chart_vertices {
            drop("too_large");
        } else if c.area_uv <= 0.0 || c.area_3d <= 0.0 {
            drop("no_area");
        } else if c.flipped_faces() > 0 {
            drop("flipped_inside");
        } else {
            match c.patch().and_then(|p| cfg.model.encode(&p)) {
                Err(_) => drop("lscm_failed"),
                Ok(g) => match features::target_uv(&g, &c.uv, &c.triangles, cfg.model.frame) {
                    None => drop("no_area"),
                    // a unit-area layout reaching this far is a near-collapsed artist chart (a sliver in UV):
                    // one such target dominates a batch's loss by orders of magnitude
                    Some(t) if extent(&t) > MAX_EXTENT || extent(&g.prior) > MAX_EXTENT => {
                        drop("degenerate_uv")
                    }
                    Some(target) => out.push(TrainChart {
                        graph: g,
                        target,
                        tris: c.triangles,
                        positions: c.positions,
                        artist: c.uv,
                    }),
                },
            }
        }
    }
    (out, dropped)
}

/// Group chart indices into batches of at most `budget` vertices (a chart larger than the budget is alone).
pub fn batches(order: &[usize], charts: &[TrainChart], budget: usize) -> Vec<Vec<usize>> {
    sampler::batches(order, |i| charts[i].graph.n, budget)
}

fn shuffled(n: usize, rng: &mut Rng) -> Vec<usize> {
    let mut v: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut v);
    v
}

/// AdamW with its moments exposed, so checkpoints resume exactly.
struct AdamW {
    vars: Vec<(String, Var, Tensor, Tensor)>,
    step: usize,
    beta1: f64,
    beta2: f64,
    eps: f64,
    weight_decay: f64,
}

impl AdamW {
    fn new(varmap: &VarMap, weight_decay: f64) -> candle_core::Result<AdamW> {
        let data = varmap
            .data()
            .lock()
            .map_err(|_| candle_core::Error::Msg("var map lock".into()))?;
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        let vars = names
            .into_iter()
            .map(|k| {
                let v = data[k].clone();
                let z = v.as_tensor().zeros_like()?;
                Ok((k.clone(), v, z.clone(), z))
            })
            .collect::<candle_core::Result<_>>()?;
        Ok(AdamW {
            vars,
            step: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
        })
    }

    /// One step with global-norm clipping; returns the gradient norm before clipping.
    fn step(
        &mut self,
        grads: &candle_core::backprop::GradStore,
        lr: f64,
        clip: f64,
    ) -> candle_core::Result<f64> {
        let mut sq = 0.0f64;
        for (_, v, _, _) in &self.vars {
            if let Some(g) = grads.get(v.as_tensor()) {
                sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
            }
        }
        let norm = sq.sqrt();
        let scale = if norm > clip && clip > 0.0 {
            clip / norm
        } else {
            1.0
        };
        self.step += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 / (1.0 - b1.powi(self.step as i32));
        let c2 = 1.0 / (1.0 - b2.powi(self.step as i32));
        for (_, v, m, s) in self.vars.iter_mut() {
            let Some(g) = grads.get(v.as_tensor()) else {
                continue;
            };
            let g = g.affine(scale, 0.0)?;
            *m = ((&*m * b1)? + (&g * (1.0 - b1))?)?;
            *s = ((&*s * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let upd = (&*m * c1)?.div(&((&*s * c2)?.sqrt()? + self.eps)?)?;
            let theta = ((v.as_tensor() * (1.0 - lr * self.weight_decay))? - (upd * lr)?)?;
            v.set(&theta)?;
        }
        Ok(norm)
    }
}

/// One line of `log.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct LogEntry {
    /// Global step (stage 1 then stage 2).
    pub step: usize,
    /// "fm" or "mitl".
    pub stage: String,
    /// Mean training loss since the last entry.
    pub loss: f64,
    /// Learning rate.
    pub lr: f64,
    /// Gradient norm (before clipping), last step.
    pub grad_norm: f64,
    /// Steps per second since the last entry.
    pub steps_per_s: f64,
    /// Validation loss (flow matching, EMA weights), when validated.
    pub val_loss: Option<f64>,
    /// Validation metrics of sampled layouts (EMA weights), when validated.
    pub val: Option<ValMetrics>,
}

/// Medians over validation charts of sampled layouts (aligned to the axes), beside LSCM + align.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct ValMetrics {
    /// Charts scored.
    pub charts: usize,
    /// Median pack.
    pub pack: f64,
    /// Median artist_rmse.
    pub artist_rmse: f64,
    /// Share of charts with a flipped face.
    pub share_flipped: f64,
    /// Median pack of LSCM + align on the same charts.
    pub lscm_pack: f64,
    /// Median artist_rmse of LSCM + align on the same charts.
    pub lscm_artist_rmse: f64,
}

/// Score sampled layouts on `charts` (median pack, artist_rmse, flip share), beside LSCM + align. Samples with
/// the fused path ([`Fused`], built once).
pub fn validate(
    model: &FlowNet,
    charts: &[TrainChart],
    steps: usize,
    seed: u64,
) -> Result<ValMetrics> {
    let net = Fused::new(model)?;
    let mut pack = Vec::new();
    let mut rmse = Vec::new();
    let mut flips = Vec::new();
    let mut lpack = Vec::new();
    let mut lrmse = Vec::new();
    for group in batches(&(0..charts.len()).collect::<Vec<_>>(), charts, 4000) {
        let graphs: Vec<&ChartGraph> = group.iter().map(|&i| &charts[i].graph).collect();
        let out = sampler::sample(
            &net,
            &graphs,
            &SampleOptions {
                steps,
                seed,
                ..Default::default()
            },
            &mut |_, _| {},
        )?;
        for (&i, uv) in group.iter().zip(out) {
            let c = &charts[i];
            let mut uv = c.graph.to_chart_uv(&uv);
            classic::align_to_axes(&mut uv);
            let m = metrics::evaluate(&c.positions, &c.tris, &uv, &c.tris);
            pack.push(m.pack);
            flips.push(m.flipped);
            rmse.push(metrics::artist_rmse(&uv, &c.artist, &c.tris));
            let mut l: Vec<Vec2> = c.graph.prior.iter().map(|p| Vec2::from_array(*p)).collect();
            classic::align_to_axes(&mut l);
            lpack.push(metrics::evaluate(&c.positions, &c.tris, &l, &c.tris).pack);
            lrmse.push(metrics::artist_rmse(&l, &c.artist, &c.tris));
        }
    }
    Ok(ValMetrics {
        charts: charts.len(),
        pack: metrics::median(&pack),
        artist_rmse: metrics::median(&rmse),
        share_flipped: metrics::share(&flips, |f| f > 0.0),
        lscm_pack: metrics::median(&lpack),
        lscm_artist_rmse: metrics::median(&lrmse),
    })
}

/// Saved between runs: where the run stands.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
struct State {
    step: usize,
    adam_step: usize,
    best_val_rmse: Option<f64>,
}

/// A training run in a folder.
pub struct Trainer {
    /// The run's configuration.
    pub cfg: TrainConfig,
    /// The run folder.
    pub dir: PathBuf,
    varmap: VarMap,
    model: FlowNet,
    ema: HashMap<String, Tensor>,
    opt: AdamW,
    state: State,
    dev: Device,
}

fn device(name: &str) -> Result<Device> {
    match name {
        "cpu" => Ok(Device::Cpu),
        other => Err(Error::InvalidOption {
            name: "device",
            reason: format!("{other:?} is not built into this binary (only \"cpu\"; CUDA needs candle's cuda feature)"),
        }),
    }
}

impl Trainer {
    /// A fresh run in `dir`, or (with `resume`) the one saved there.
    pub fn new(cfg: TrainConfig, dir: &Path, resume: bool) -> Result<Trainer> {
        let dev = device(&cfg.device)?;
        std::fs::create_dir_all(dir)?;
        let cfg = if resume {
            let text = std::fs::read_to_string(dir.join("train.json")).map_err(|e| {
                Error::Io(format!("--resume needs {}/train.json: {e}", dir.display()))
            })?;
            serde_json::from_str(&text).map_err(|e| Error::Io(format!("train.json: {e}")))?
        } else {
            cfg
        };
        let varmap = VarMap::new();
        let model = FlowNet::new(
            &cfg.model,
            VarBuilder::from_varmap(&varmap, DType::F32, &dev),
        )?;
        let mut opt = AdamW::new(&varmap, cfg.weight_decay).map_err(ce)?;
        let mut state = State::default();
        let ema = if resume {
            let ck = candle_core::safetensors::load(dir.join("checkpoint.safetensors"), &dev)
                .map_err(ce)?;
            let get = |k: String| {
                ck.get(&k)
                    .cloned()
                    .ok_or_else(|| Error::Io(format!("checkpoint lacks {k}")))
            };
            let mut ema = HashMap::new();
            for (name, v, m, s) in opt.vars.iter_mut() {
                v.set(&get(format!("param.{name}"))?).map_err(ce)?;
                *m = get(format!("adam_m.{name}"))?;
                *s = get(format!("adam_v.{name}"))?;
                let e = ck.get(&format!("ema.{name}")).cloned();
                ema.insert(name.clone(), e.unwrap_or_else(|| v.as_tensor().clone()));
            }
            let text = std::fs::read_to_string(dir.join("state.json"))?;
            state =
                serde_json::from_str(&text).map_err(|e| Error::Io(format!("state.json: {e}")))?;
            opt.step = state.adam_step;
            ema
        } else {
            std::fs::write(
                dir.join("train.json"),
                serde_json::to_string_pretty(&cfg).map_err(|e| Error::Internal(e.to_string()))?,
            )?;
            let _ = std::fs::remove_file(dir.join("log.jsonl"));
            opt.vars
                .iter()
                .map(|(n, v, _, _)| Ok((n.clone(), v.as_tensor().copy()?)))
                .collect::<candle_core::Result<_>>()
                .map_err(ce)?
        };
        Ok(Trainer {
            cfg,
            dir: dir.to_path_buf(),
            varmap,
            model,
            ema,
            opt,
            state,
            dev,
        })
    }

    /// Steps done so far.
    pub fn step(&self) -> usize {
        self.state.step
    }

    /// The model with the EMA weights.
    pub fn ema_model(&self) -> Result<FlowNet> {
        FlowNet::new(
            &self.cfg.model,
            VarBuilder::from_tensors(self.ema.clone(), DType::F32, &self.dev),
        )
    }

    fn lr(&self, step: usize) -> f64 {
        let c = &self.cfg;
        if step < c.steps {
            if step < c.warmup {
                return c.lr * (step + 1) as f64 / c.warmup.max(1) as f64;
            }
            let p = (step - c.warmup) as f64 / (c.steps - c.warmup).max(1) as f64;
            c.lr * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * p).cos()))
        } else {
            let p = (step - c.steps) as f64 / c.mitl_steps.max(1) as f64;
            c.mitl_lr * 0.5 * (1.0 + (std::f64::consts::PI * p).cos())
        }
    }

    fn update_ema(&mut self) -> candle_core::Result<()> {
        let d = self.cfg.ema_decay;
        for (n, v, _, _) in &self.opt.vars {
            if let Some(e) = self.ema.get_mut(n) {
                *e = ((&*e * d)? + (v.as_tensor() * (1.0 - d))?)?;
            }
        }
        Ok(())
    }

    /// Save the checkpoint (parameters, AdamW moments, EMA) and the state.
    pub fn checkpoint(&self) -> Result<()> {
        let mut all: HashMap<String, Tensor> = HashMap::new();
        for (n, v, m, s) in &self.opt.vars {
            all.insert(format!("param.{n}"), v.as_tensor().clone());
            all.insert(format!("adam_m.{n}"), m.clone());
            all.insert(format!("adam_v.{n}"), s.clone());
        }
        for (n, e) in &self.ema {
            all.insert(format!("ema.{n}"), e.clone());
        }
        let tmp = self.dir.join("checkpoint.safetensors.tmp");
        candle_core::safetensors::save(&all, &tmp).map_err(ce)?;
        std::fs::rename(&tmp, self.dir.join("checkpoint.safetensors"))?;
        let state = State {
            adam_step: self.opt.step,
            ..self.state.clone()
        };
        std::fs::write(
            self.dir.join("state.json"),
            serde_json::to_string(&state).map_err(|e| Error::Internal(e.to_string()))?,
        )?;
        Ok(())
    }

    /// The EMA weights as compact f16 safetensors with the config and `meta` in the header.
    pub fn export_weights(&self, meta: &HashMap<String, String>) -> Result<Vec<u8>> {
        net::to_safetensors(&self.ema, &self.cfg.model, meta, DType::F16)
    }

    /// One optimiser step on `batch` (stage chosen by the step number); returns (loss, grad norm).
    pub fn train_step(&mut self, charts: &[&TrainChart], rng: &mut Rng) -> Result<(f64, f64)> {
        let step = self.state.step;
        let mitl = step >= self.cfg.steps;
        let graphs: Vec<&ChartGraph> = charts.iter().map(|c| &c.graph).collect();
        let g = GraphBatch::new(&graphs, &self.cfg.model, &self.dev)?;
        let x0 = sampler::start(&graphs, self.cfg.model.prior, self.cfg.model.noise_std, rng);
        let x1: Vec<f32> = charts
            .iter()
            .flat_map(|c| c.target.iter().flat_map(|p| *p))
            .collect();
        let lr = self.lr(step);
        let run = |this: &mut Trainer, rng: &mut Rng| -> candle_core::Result<(f64, f64)> {
            let dev = &this.dev;
            let x0 = Tensor::from_vec(x0.concat(), (g.n, 2), dev)?;
            let x1 = Tensor::from_vec(x1, (g.n, 2), dev)?;
            let w = loss::vertex_weights(&graphs, this.cfg.weights, dev)?;
            let l = if mitl {
                let mut t1 = Vec::new();
                let mut t2 = Vec::new();
                for _ in 0..g.charts {
                    let (a, b) = (rng.uniform(), rng.uniform());
                    let (a, b) = if a < b { (a, b) } else { (b, a) };
                    t1.push(a * 0.98);
                    t2.push((b * 0.98).max(a * 0.98 + 0.01));
                }
                let t1 = Tensor::from_vec(t1, g.charts, dev)?;
                let t2 = Tensor::from_vec(t2, g.charts, dev)?;
                let ema = FlowNet::new(
                    &this.cfg.model,
                    VarBuilder::from_tensors(this.ema.clone(), DType::F32, dev),
                )
                .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
                loss::model_in_the_loop(&this.model, &ema, &g, &x0, &x1, &t1, &t2, &w)?
            } else {
                let t: Vec<f32> = (0..g.charts).map(|_| rng.uniform()).collect();
                let t = Tensor::from_vec(t, g.charts, dev)?;
                loss::flow_matching(&this.model, &g, &x0, &x1, &t, &w)?
            };
            let grads = l.backward()?;
            let norm = this.opt.step(&grads, lr, this.cfg.clip)?;
            this.update_ema()?;
            Ok((l.to_scalar::<f32>()? as f64, norm))
        };
        let r = run(self, rng).map_err(ce)?;
        self.state.step += 1;
        Ok(r)
    }

    /// Flow-matching loss of the EMA model on `charts` (fixed seed), for validation.
    pub fn val_loss(&self, charts: &[TrainChart]) -> Result<f64> {
        let ema = self.ema_model()?;
        let mut rng = Rng::new(12345);
        let (mut total, mut count) = (0.0, 0usize);
        for group in batches(
            &(0..charts.len()).collect::<Vec<_>>(),
            charts,
            self.cfg.batch_vertices,
        ) {
            let graphs: Vec<&ChartGraph> = group.iter().map(|&i| &charts[i].graph).collect();
            let g = GraphBatch::new(&graphs, &self.cfg.model, &self.dev)?;
            let x0 = sampler::start(
                &graphs,
                self.cfg.model.prior,
                self.cfg.model.noise_std,
                &mut rng,
            );
            let x1: Vec<f32> = group
                .iter()
                .flat_map(|&i| charts[i].target.iter().flat_map(|p| *p))
                .collect();
            let t: Vec<f32> = (0..g.charts).map(|_| rng.uniform()).collect();
            let l = (|| -> candle_core::Result<f64> {
                let x0 = Tensor::from_vec(x0.concat(), (g.n, 2), &self.dev)?;
                let x1 = Tensor::from_vec(x1, (g.n, 2), &self.dev)?;
                let w = loss::vertex_weights(&graphs, self.cfg.weights, &self.dev)?;
                let t = Tensor::from_vec(t, g.charts, &self.dev)?;
                Ok(loss::flow_matching(&ema, &g, &x0, &x1, &t, &w)?.to_scalar::<f32>()? as f64)
            })()
            .map_err(ce)?;
            total += l;
            count += 1;
        }
        Ok(total / count.max(1) as f64)
    }

    /// Run to `steps + mitl_steps`, logging every `log_every` steps through `on_log` and to `log.jsonl`,
    /// validating and checkpointing on schedule.
    pub fn run(
        &mut self,
        train: &[TrainChart],
        val: &[TrainChart],
        log_every: usize,
        on_log: &mut dyn FnMut(&LogEntry),
    ) -> Result<()> {
        if train.is_empty() {
            return Err(Error::NoGeometry("no training charts".into()));
        }
        let total = self.cfg.steps + self.cfg.mitl_steps;
        let mut epoch = (self.state.step as u64).wrapping_mul(31);
        let mut rng =
            Rng::new(self.cfg.seed ^ (self.state.step as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        let mut queue: Vec<Vec<usize>> = Vec::new();
        let (mut acc, mut n_acc) = (0.0, 0usize);
        let mut t0 = Instant::now();
        while self.state.step < total {
            if queue.is_empty() {
                let mut r = Rng::new(self.cfg.seed.wrapping_add(epoch));
                queue = batches(
                    &shuffled(train.len(), &mut r),
                    train,
                    self.cfg.batch_vertices,
                );
                queue.reverse();
                epoch += 1;
            }
            let Some(b) = queue.pop() else { continue };
            let charts: Vec<&TrainChart> = b.iter().map(|&i| &train[i]).collect();
            let (l, norm) = self.train_step(&charts, &mut rng)?;
            if !l.is_finite() {
                return Err(Error::Solver(format!(
                    "training diverged at step {} (loss {l})",
                    self.state.step
                )));
            }
            acc += l;
            n_acc += 1;
            let step = self.state.step;
            let validate_now =
                !val.is_empty() && (step % self.cfg.val_every.max(1) == 0 || step == total);
            if step % log_every.max(1) == 0 || validate_now {
                let mut e = LogEntry {
                    step,
                    stage: if step > self.cfg.steps {
                        "mitl".into()
                    } else {
                        "fm".into()
                    },
                    loss: acc / n_acc.max(1) as f64,
                    lr: self.lr(step.saturating_sub(1)),
                    grad_norm: norm,
                    steps_per_s: n_acc as f64 / t0.elapsed().as_secs_f64().max(1e-9),
                    ..Default::default()
                };
                if validate_now {
                    e.val_loss = Some(self.val_loss(val)?);
                    e.val = Some(validate(&self.ema_model()?, val, 8, 0)?);
                }
                let line = serde_json::to_string(&e).map_err(|e| Error::Internal(e.to_string()))?;
                use std::io::Write;
                let mut f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(self.dir.join("log.jsonl"))?;
                writeln!(f, "{line}")?;
                on_log(&e);
                acc = 0.0;
                n_acc = 0;
                t0 = Instant::now();
            }
            if step % self.cfg.checkpoint_every.max(1) == 0 || step == total {
                self.checkpoint()?;
            }
        }
        Ok(())
    }

    /// The trainable model (for tests and diagnostics).
    pub fn model(&self) -> &FlowNet {
        &self.model
    }

    /// The parameters by name.
    pub fn params(&self) -> Vec<(String, Tensor)> {
        self.opt
            .vars
            .iter()
            .map(|(n, v, _, _)| (n.clone(), v.as_tensor().clone()))
            .collect()
    }

    /// The variable map (all trainable variables).
    pub fn varmap(&self) -> &VarMap {
        &self.varmap
    }
}

/// Prior kind for log messages.
pub fn describe(cfg: &Config) -> String {
    format!(
        "{}x{} heads {} k {} sh {} prior {:?} frame {:?} noise {}",
        cfg.depth, cfg.width, cfg.heads, cfg.k, cfg.sh_degree, cfg.prior, cfg.frame, cfg.noise_std
    ) + if cfg.prior == Prior::Noise {
        " (paper)"
    } else {
        " (prior-conditioned)"
    }
}

/// What a finished run records beside its weights (the safetensors metadata and `model.json`):
/// `train_command` (`command`, the command line that trained it), `git_commit` (of the working directory, empty
/// outside a git checkout), `dataset`, `steps`, `train_config` (JSON) and `last_validation` (the last line of
/// the run folder's `log.jsonl` with validation metrics).
pub fn run_metadata(
    trainer: &Trainer,
    command: &str,
    dataset: &Path,
) -> Result<HashMap<String, String>> {
    let commit = git_commit();
    let last_val = std::fs::read_to_string(trainer.dir.join("log.jsonl"))?
        .lines()
        .rev()
        .find(|l| l.contains("\"val\":{"))
        .unwrap_or("")
        .to_string();
    Ok(HashMap::from([
        ("train_command".to_string(), command.to_string()),
        ("git_commit".to_string(), commit),
        ("dataset".to_string(), dataset.display().to_string()),
        ("steps".to_string(), trainer.step().to_string()),
        (
            "train_config".to_string(),
            serde_json::to_string(&trainer.cfg).map_err(|e| Error::Internal(e.to_string()))?,
        ),
        ("last_validation".to_string(), last_val),
    ]))
}

/// Write a run's EMA weights with `meta` ([`run_metadata`]) into its folder: `model.safetensors` (f16, what
/// `--weights` reads) and `model.json` (the model config and the metadata); returns the weights file's size
/// in bytes.
pub fn save_model(trainer: &Trainer, meta: &HashMap<String, String>) -> Result<usize> {
    let bytes = trainer.export_weights(meta)?;
    std::fs::write(trainer.dir.join("model.safetensors"), &bytes)?;
    let sidecar = serde_json::json!({ "config": trainer.cfg.model, "metadata": meta });
    std::fs::write(
        trainer.dir.join("model.json"),
        serde_json::to_string_pretty(&sidecar).map_err(|e| Error::Internal(e.to_string()))?,
    )?;
    Ok(bytes.len())
}
