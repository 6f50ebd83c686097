//! `dreamuv train-straighten`: train the boundary model ([`dreamuv::straighten::train`]) on a dataset's train
//! split, select on val, write the f16 weights with their command, log and provenance beside them; or, with
//! `--evaluate`, print the label scores of given weights on a split.

use std::collections::HashMap;
use std::path::PathBuf;

use dreamuv::straighten::train::{self, TrainOptions};
use dreamuv::straighten::{BoundaryNet, StraightenOptions};
use dreamuv::Result;

use crate::train_seams::{record, sidecar};

/// Arguments of `dreamuv train-straighten`.
#[derive(clap::Args)]
pub struct TrainStraightenArgs {
    /// Dataset folder with manifest.jsonl (train split to fit, val split to select).
    #[arg(long, default_value = "../shared/datasets/oad")]
    data: PathBuf,
    /// The weights to write; `<stem>.log.jsonl` and `<stem>.json` (command, data, commit, scores) go beside.
    #[arg(long, default_value = "crate/weights/boundary.safetensors")]
    out: PathBuf,
    /// Hidden width.
    #[arg(long, default_value_t = TrainOptions::default().hidden)]
    hidden: usize,
    /// Message-passing rounds (0: a per-edge network without context).
    #[arg(long, default_value_t = TrainOptions::default().rounds)]
    rounds: usize,
    /// Passes over the training meshes.
    #[arg(long, default_value_t = 8)]
    epochs: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    lr: f64,
    /// Boundary edges per batch.
    #[arg(long, default_value_t = TrainOptions::default().batch_edges)]
    batch_edges: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads for loading and scoring.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Do not train: print the label scores of these weights on --split (markdown; `--json` for JSON).
    #[arg(long)]
    evaluate: Option<PathBuf>,
    /// The split --evaluate scores.
    #[arg(long, default_value = "val")]
    split: String,
    /// --evaluate: the threshold (0: the weights' own).
    #[arg(long, default_value_t = 0.0)]
    threshold: f32,
    /// --evaluate: the executor's distortion bound.
    #[arg(long, default_value_t = StraightenOptions::default().max_distortion)]
    max_distortion: f64,
    /// --evaluate: print JSON instead of markdown.
    #[arg(long)]
    json: bool,
}

impl TrainStraightenArgs {
    pub fn run(self) -> Result<()> {
        if let Some(w) = &self.evaluate {
            let net = BoundaryNet::from_safetensors(&std::fs::read(w)?)?;
            let opts = StraightenOptions {
                threshold: self.threshold,
                max_distortion: self.max_distortion,
                ..Default::default()
            };
            let r = train::evaluate(&self.data, &self.split, &net, &opts, self.threads)?;
            if self.json {
                println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default());
            } else {
                println!(
                    "{} split, threshold {}, max distortion {}\n",
                    self.split,
                    if self.threshold > 0.0 { self.threshold } else { net.config().threshold },
                    self.max_distortion
                );
                print!("{}", r.markdown());
            }
            return Ok(());
        }
        let opts = TrainOptions {
            hidden: self.hidden,
            rounds: self.rounds,
            epochs: self.epochs,
            lr: self.lr,
            batch_edges: self.batch_edges,
            seed: self.seed,
        };
        let t0 = std::time::Instant::now();
        let (train_set, train_failed) = train::load_split(&self.data, "train", self.threads)?;
        let (val_set, val_failed) = train::load_split(&self.data, "val", self.threads)?;
        let count = |s: &[train::BoundarySample], want: Option<bool>| -> usize {
            s.iter().map(|x| x.labels.iter().filter(|l| want.is_none() || **l == want).count()).sum()
        };
        let (edges, straight) = (count(&train_set, None), count(&train_set, Some(true)));
        let charts: usize = train_set.iter().map(|s| s.triangles.len()).sum();
        eprintln!(
            "train: {} meshes ({train_failed} failed), {charts} charts, {edges} boundary edges, {straight} straight; val: {} meshes ({val_failed} failed); loaded in {:.1} s",
            train_set.len(),
            val_set.len(),
            t0.elapsed().as_secs_f64()
        );
        let command = crate::command_line();
        let meta = HashMap::from([
            ("train_command".to_string(), command.clone()),
            ("git_commit".to_string(), dreamuv::learned::train::git_commit()),
            ("dataset".to_string(), self.data.display().to_string()),
            ("train_meshes".to_string(), train_set.len().to_string()),
            ("train_charts".to_string(), charts.to_string()),
            ("train_edges".to_string(), edges.to_string()),
            ("train_options".to_string(), serde_json::to_string(&opts).unwrap_or_default()),
        ]);
        let trained = record(&self.out, |log, on_best| {
            train::train(&train_set, &val_set, &opts, &meta, log, on_best)
        })?;
        let net = BoundaryNet::from_safetensors(&trained.weights)?;
        sidecar(
            &self.out,
            serde_json::json!({
                "command": command,
                "config": net.config(),
                "metadata": net.metadata(),
                "best_epoch": trained.best.0,
                "val_f1_pooled": trained.best.1,
                "seconds": t0.elapsed().as_secs_f64(),
            }),
        )?;
        eprintln!(
            "wrote {} ({} bytes): epoch {}, val pooled F1 {:.4} at threshold {}",
            self.out.display(),
            trained.weights.len(),
            trained.best.0,
            trained.best.1,
            net.config().threshold
        );
        Ok(())
    }
}
