//! Training the proportions model (native, `train` feature): the artist charts of a dataset split → one
//! [`ChartSample`] per chart (the [`features`] of the base method's layout, and the artist_rmse that each
//! stretch of [`STRETCHES`] leaves) → an MLP in candle regressing the relative distances (mean squared
//! error) → f16 weights, the epoch and the margin selected on val through the shipped inference path.
//!
//! Samples are the charts protocol A scores (at least 4 triangles, flattenable, with UV area), folded or not:
//! the decision is made for every chart the product flattens.
//!
//! Selection on val: the median artist_rmse over all charts, over the artists' flip-free charts and over
//! those of at least 40 triangles, each relative to the base method's own, averaged (lower is better); every
//! epoch tries the margins of [`MARGINS`].
//!
//! | item | what |
//! |---|---|
//! | [`ChartSample`], [`load_split`] | a split's charts as samples (on threads) |
//! | [`score`] → [`Score`] | the medians a decision rule leaves on samples |
//! | [`train`] | the training run |

use std::collections::HashMap;
use std::path::Path;

use candle_core::{DType, Device, Tensor};
use candle_nn::{linear, Linear, Module, Optimizer, VarBuilder, VarMap};
use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::{
    features, stretch, Config, ProportionsNet, CONFIG_KEY, FEATURES, MARGIN_TENSOR, NO_STRETCH,
    STRETCHES,
};
use crate::charts::{self, Connectivity};
use crate::{Error, Method, Result};

/// Margins tried on val.
pub const MARGINS: [f32; 6] = [0.0, 0.02, 0.05, 0.1, 0.15, 0.25];

/// A relative distance above this is clipped in the targets (a stretch that far off is wrong whatever its
/// exact value).
const MAX_RELATIVE: f32 = 3.0;

/// One chart: its features on the base method's layout and the distance each stretch leaves.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartSample {
    /// [`features`] of the base layout.
    pub features: [f32; FEATURES],
    /// artist_rmse after each stretch of [`STRETCHES`].
    pub rmse: [f32; STRETCHES.len()],
    /// Triangles.
    pub triangles: usize,
    /// Whether the artist's chart has no mirror fold.
    pub flip_free: bool,
}

impl ChartSample {
    /// The regression targets: distances relative to that of no stretch, clipped to [`MAX_RELATIVE`].
    fn targets(&self) -> [f32; STRETCHES.len()] {
        let base = self.rmse[NO_STRETCH].max(1e-9);
        self.rmse.map(|r| (r / base).min(MAX_RELATIVE))
    }
}

/// The samples of one mesh (UV set 0 is the artist's), on the layouts of `base`.
pub fn of_mesh(mesh: &crate::Mesh, base: Method) -> Result<Vec<ChartSample>> {
    let layout = mesh.uv_layout(0)?;
    let mut out = Vec::new();
    for c in charts::from_layout(mesh, &layout, Connectivity::Edge) {
        if crate::eval::skip_reason(&c, 4).is_some() {
            continue;
        }
        let Ok(uv) = base.flatten_chart(&c) else {
            continue;
        };
        let mut rmse = [f32::NAN; STRETCHES.len()];
        let mut buf: Vec<Vec2> = uv.clone();
        for (r, &s) in rmse.iter_mut().zip(&STRETCHES) {
            buf.copy_from_slice(&uv);
            stretch(&mut buf, s);
            *r = crate::metrics::artist_rmse(&buf, &c.uv, &c.triangles) as f32;
        }
        if rmse.iter().any(|r| !r.is_finite()) {
            continue;
        }
        out.push(ChartSample {
            features: features(
                &c.positions,
                &c.triangles,
                c.boundary.iter().map(Vec::len).sum(),
                &uv,
            ),
            rmse,
            triangles: c.len(),
            flip_free: c.flipped_faces() == 0,
        });
    }
    Ok(out)
}

/// The charts of the manifest rows of `split` (every `every`th file), on the layouts of `base`; meshes that
/// fail to load or have no UVs are left out and counted in the second value.
pub fn load_split(
    dataset: &Path,
    split: &str,
    every: usize,
    base: Method,
    threads: usize,
) -> Result<(Vec<ChartSample>, usize)> {
    let files: Vec<String> = crate::learned::train::split_files(dataset, split)?
        .into_iter()
        .step_by(every.max(1))
        .collect();
    let parts = crate::learned::train::par_map(&files, threads, |f| {
        std::fs::read(dataset.join(f))
            .map_err(Error::from)
            .and_then(|b| crate::io::load(&b, &Default::default()))
            .and_then(|a| of_mesh(&a.mesh, base))
    })?;
    let failed = parts.iter().filter(|p| p.is_err()).count();
    Ok((
        parts.into_iter().filter_map(|p| p.ok()).flatten().collect(),
        failed,
    ))
}

/// The medians a set of decisions leaves (artist_rmse), against those of no stretch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Median over all charts: with the decisions, and without.
    pub all: [f64; 2],
    /// Median over the artists' flip-free charts: with, without.
    pub flip_free: [f64; 2],
    /// Median over the flip-free charts of at least 40 triangles: with, without.
    pub flip_free_40: [f64; 2],
    /// Mean over all charts: with, without.
    pub mean: [f64; 2],
    /// Share of charts stretched.
    pub stretched: f64,
}

impl Score {
    /// The selection score (module docs): lower is better, 1 for no change.
    pub fn relative(&self) -> f64 {
        (self.all[0] / self.all[1]
            + self.flip_free[0] / self.flip_free[1]
            + self.flip_free_40[0] / self.flip_free_40[1])
            / 3.0
    }
}

/// What the decisions `choice` (an index into [`STRETCHES`] per sample) leave on `samples`.
pub fn score(samples: &[ChartSample], choice: &[usize]) -> Score {
    let pick = |keep: &dyn Fn(&ChartSample) -> bool, k: &dyn Fn(usize) -> usize| {
        let v: Vec<f64> = samples
            .iter()
            .enumerate()
            .filter(|(_, s)| keep(s))
            .map(|(i, s)| s.rmse[k(i)] as f64)
            .collect();
        crate::metrics::median(&v)
    };
    let chosen = |i: usize| choice[i];
    let none = |_: usize| NO_STRETCH;
    let all = |_: &ChartSample| true;
    let ff = |s: &ChartSample| s.flip_free;
    let ff40 = |s: &ChartSample| s.flip_free && s.triangles >= 40;
    let n = samples.len().max(1) as f64;
    Score {
        all: [pick(&all, &chosen), pick(&all, &none)],
        flip_free: [pick(&ff, &chosen), pick(&ff, &none)],
        flip_free_40: [pick(&ff40, &chosen), pick(&ff40, &none)],
        mean: [
            samples
                .iter()
                .zip(choice)
                .map(|(s, &k)| s.rmse[k] as f64)
                .sum::<f64>()
                / n,
            samples
                .iter()
                .map(|s| s.rmse[NO_STRETCH] as f64)
                .sum::<f64>()
                / n,
        ],
        stretched: choice.iter().filter(|&&k| k != NO_STRETCH).count() as f64 / n,
    }
}

/// The decisions of `net` on `samples` at `margin`, as indices into [`STRETCHES`].
pub fn decisions(net: &ProportionsNet, samples: &[ChartSample], margin: f32) -> Vec<usize> {
    samples
        .iter()
        .map(|s| ProportionsNet::choice(&net.predict(&s.features), margin))
        .collect()
}

/// Options of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Hidden width. Default 32.
    pub hidden: usize,
    /// Passes over the training charts. Default 40.
    pub epochs: usize,
    /// Peak learning rate (AdamW, cosine decay to a tenth). Default 2e-3.
    pub lr: f64,
    /// Charts per batch. Default 256.
    pub batch: usize,
    /// Seed of the initial weights and the batch order. Default 0.
    pub seed: u64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            hidden: 32,
            epochs: 40,
            lr: 2e-3,
            batch: 256,
            seed: 0,
        }
    }
}

pub use crate::gnn::train::Trained;

fn ce(e: candle_core::Error) -> Error {
    Error::Solver(format!("training: {e}"))
}

/// The MLP as candle trains it (the names are those [`ProportionsNet::from_safetensors`] reads).
struct Mlp {
    l1: Linear,
    l2: Linear,
    l3: Linear,
}

impl Mlp {
    fn new(vb: VarBuilder, hidden: usize) -> candle_core::Result<Mlp> {
        Ok(Mlp {
            l1: linear(FEATURES, hidden, vb.pp("l1"))?,
            l2: linear(hidden, hidden, vb.pp("l2"))?,
            l3: linear(hidden, STRETCHES.len(), vb.pp("l3"))?,
        })
    }
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.l3
            .forward(&self.l2.forward(&self.l1.forward(x)?.relu()?)?.relu()?)
    }
}

/// The weights of `varmap` with the feature statistics, the `margin` ([`MARGIN_TENSOR`]) and the metadata,
/// f16 (`half = true`) or f32.
fn export(
    varmap: &VarMap,
    mean: &[f32],
    std: &[f32],
    margin: f32,
    meta: &HashMap<String, String>,
    half: bool,
) -> Result<Vec<u8>> {
    crate::gnn::train::export_with(
        varmap,
        &[
            ("input.mean", mean),
            ("input.std", std),
            (MARGIN_TENSOR, &[margin]),
        ],
        meta,
        half,
    )
}

/// Train on `train`, select on `val` ([`Score::relative`] at the best of [`MARGINS`], through the shipped f16
/// inference path); `log` receives each epoch's line, `on_best` each new best epoch's weights.
pub fn train(
    train: &[ChartSample],
    val: &[ChartSample],
    opts: &TrainOptions,
    meta: &HashMap<String, String>,
    log: &mut dyn FnMut(&str),
    on_best: &mut dyn FnMut(&[u8]),
) -> Result<Trained> {
    if train.is_empty() || val.is_empty() {
        return Err(Error::InvalidOption {
            name: "data",
            reason: "proportions training needs train and val charts".into(),
        });
    }
    let n = train.len() as f64;
    let mut mean = [0f64; FEATURES];
    let mut sq = [0f64; FEATURES];
    for s in train {
        for j in 0..FEATURES {
            mean[j] += s.features[j] as f64 / n;
            sq[j] += (s.features[j] as f64).powi(2) / n;
        }
    }
    let std: Vec<f32> = (0..FEATURES)
        .map(|j| ((sq[j] - mean[j].powi(2)).max(0.0).sqrt() as f32).max(1e-3))
        .collect();
    let mean: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
    let dev = Device::Cpu;
    let varmap = VarMap::new();
    let hidden = opts.hidden.max(2);
    let net = Mlp::new(VarBuilder::from_varmap(&varmap, DType::F32, &dev), hidden).map_err(ce)?;
    let mut rng = crate::learned::Rng::new(opts.seed);
    crate::gnn::train::init(&varmap, &mut rng)?;
    let mut adam = candle_nn::AdamW::new(
        varmap.all_vars(),
        candle_nn::ParamsAdamW {
            lr: opts.lr,
            weight_decay: 1e-4,
            ..Default::default()
        },
    )
    .map_err(ce)?;
    let x_all: Vec<f32> = train
        .iter()
        .flat_map(|s| {
            s.features
                .iter()
                .zip(mean.iter().zip(&std))
                .map(|(x, (m, d))| (x - m) / d)
        })
        .collect();
    let y_all: Vec<f32> = train.iter().flat_map(|s| s.targets()).collect();
    let k = STRETCHES.len();
    let batch = opts.batch.max(1);
    let mut order: Vec<usize> = (0..train.len()).collect();
    let steps_per_epoch = train.len().div_ceil(batch);
    let total = (steps_per_epoch * opts.epochs.max(1)) as f64;
    let mut step = 0usize;
    let mut best: Option<(usize, f64, Vec<u8>)> = None;
    let mut lines = Vec::new();
    for epoch in 1..=opts.epochs.max(1) {
        rng.shuffle(&mut order);
        let t0 = std::time::Instant::now();
        let (mut sum, mut batches) = (0f64, 0usize);
        for chunk in order.chunks(batch) {
            adam.set_learning_rate(crate::gnn::train::cosine_lr(opts.lr, step, total));
            let xs: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| x_all[i * FEATURES..(i + 1) * FEATURES].iter().copied())
                .collect();
            let ys: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| y_all[i * k..(i + 1) * k].iter().copied())
                .collect();
            let x = Tensor::from_vec(xs, (chunk.len(), FEATURES), &dev).map_err(ce)?;
            let y = Tensor::from_vec(ys, (chunk.len(), k), &dev).map_err(ce)?;
            let l = net
                .forward(&x)
                .and_then(|p| (p - y)?.sqr()?.mean_all())
                .map_err(ce)?;
            adam.backward_step(&l).map_err(ce)?;
            sum += l.to_scalar::<f32>().map_err(ce)? as f64;
            batches += 1;
            step += 1;
        }
        // validate through the shipped inference path, from the f16 weights, at every margin
        let export = |margin: f32, extra: &[(&str, String)]| -> Result<Vec<u8>> {
            let mut m = meta.clone();
            let cfg = Config { hidden, margin };
            m.insert(
                CONFIG_KEY.into(),
                serde_json::to_string(&cfg).map_err(|e| Error::Internal(e.to_string()))?,
            );
            m.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
            export(&varmap, &mean, &std, margin, &m, true)
        };
        let shipped = ProportionsNet::from_safetensors(&export(0.0, &[])?)?;
        let by_margin: Vec<(f32, Score)> = MARGINS
            .iter()
            .map(|&mg| (mg, score(val, &decisions(&shipped, val, mg))))
            .collect();
        let (margin, sc) = by_margin
            .iter()
            .copied()
            .min_by(|a, b| a.1.relative().total_cmp(&b.1.relative()))
            .unwrap_or((0.0, Score::default()));
        let line = serde_json::json!({
            "epoch": epoch,
            "loss": sum / batches.max(1) as f64,
            "secs": t0.elapsed().as_secs_f64(),
            "val_relative": sc.relative(),
            "val_margin": margin,
            "val": sc,
            "val_relative_by_margin": by_margin.iter().map(|(m, s)| vec![*m as f64, s.relative()]).collect::<Vec<_>>(),
        })
        .to_string();
        log(&line);
        lines.push(line);
        let rel = sc.relative();
        if best.as_ref().is_none_or(|b| rel < b.1) {
            let bytes = export(
                margin,
                &[
                    ("val_relative", format!("{rel:.4}")),
                    ("epoch", epoch.to_string()),
                    ("val_score", serde_json::to_string(&sc).unwrap_or_default()),
                ],
            )?;
            on_best(&bytes);
            best = Some((epoch, rel, bytes));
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

    #[test]
    fn the_candle_twin_and_the_shipped_inference_agree() {
        let dev = Device::Cpu;
        let varmap = VarMap::new();
        let net = Mlp::new(VarBuilder::from_varmap(&varmap, DType::F32, &dev), 8).unwrap();
        crate::gnn::train::init(&varmap, &mut crate::learned::Rng::new(3)).unwrap();
        let mean: Vec<f32> = (0..FEATURES).map(|i| i as f32 * 0.1).collect();
        let std: Vec<f32> = (0..FEATURES).map(|i| 0.5 + i as f32 * 0.05).collect();
        let cfg = Config {
            hidden: 8,
            margin: 0.05,
        };
        let meta = HashMap::from([(CONFIG_KEY.to_string(), serde_json::to_string(&cfg).unwrap())]);
        let f: [f32; FEATURES] = std::array::from_fn(|i| ((i * 7 % 5) as f32) - 1.5);
        let x: Vec<f32> = f
            .iter()
            .zip(mean.iter().zip(&std))
            .map(|(x, (m, s))| (x - m) / s)
            .collect();
        let want = net
            .forward(&Tensor::from_vec(x, (1, FEATURES), &dev).unwrap())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        for half in [false, true] {
            let bytes = export(&varmap, &mean, &std, 0.05, &meta, half).unwrap();
            let shipped = ProportionsNet::from_safetensors(&bytes).unwrap();
            // the margin is a tensor of the file, f16 in a half file
            let c = shipped.config();
            assert!(
                c.hidden == cfg.hidden && (c.margin - cfg.margin).abs() < 1e-4,
                "{c:?}"
            );
            let got = shipped.predict(&f);
            let tol = if half { 2e-2 } else { 1e-5 };
            for (a, b) in got.iter().zip(&want) {
                assert!((a - b).abs() < tol, "{got:?} vs {want:?}");
            }
        }
        // a file without the margin, with a negative one, or with statistics of the wrong size is refused
        let bare = crate::gnn::train::export(&varmap, &mean, &std, &meta, true).unwrap();
        assert!(ProportionsNet::from_safetensors(&bare).is_err());
        let negative = export(&varmap, &mean, &std, -1.0, &meta, true).unwrap();
        assert!(ProportionsNet::from_safetensors(&negative).is_err());
        let short = export(&varmap, &mean[1..], &std, 0.0, &meta, true).unwrap();
        assert!(ProportionsNet::from_safetensors(&short).is_err());
        assert!(ProportionsNet::from_safetensors(b"not weights").is_err());
    }

    #[test]
    fn scores_are_the_medians_of_the_chosen_distances() {
        let s = |r0: f32, r1: f32, tri: usize, ff: bool| {
            let mut rmse = [1.0f32; STRETCHES.len()];
            rmse[NO_STRETCH] = r0;
            rmse[0] = r1;
            ChartSample {
                features: [0.0; FEATURES],
                rmse,
                triangles: tri,
                flip_free: ff,
            }
        };
        let samples = [
            s(0.4, 0.1, 50, true),
            s(0.2, 0.3, 10, true),
            s(0.3, 0.05, 10, false),
        ];
        let sc = score(&samples, &[0, NO_STRETCH, 0]);
        let near = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(near(sc.all[0], 0.1) && near(sc.all[1], 0.3), "{sc:?}");
        assert!(near(sc.flip_free[0], 0.15) && near(sc.flip_free[1], 0.3));
        assert!(near(sc.flip_free_40[0], 0.1) && near(sc.flip_free_40[1], 0.4));
        assert!((sc.stretched - 2.0 / 3.0).abs() < 1e-12);
        assert!(sc.relative() < 1.0);
        assert_eq!(score(&samples, &[NO_STRETCH; 3]).relative(), 1.0);
    }
}
