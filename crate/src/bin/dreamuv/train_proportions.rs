//! `dreamuv train-proportions`: train the proportions model ([`dreamuv::proportions::train`]) on a dataset's
//! train split, select on val, write the f16 weights with their command, log and provenance beside them; or,
//! with `--evaluate`, print what given weights leave on a split.

use std::path::PathBuf;

use dreamuv::proportions::train::{self, TrainOptions};
use dreamuv::proportions::ProportionsNet;
use dreamuv::{Method, Result};

use crate::train_seams::{record, run_metadata};

/// Arguments of `dreamuv train-proportions`.
#[derive(clap::Args)]
pub struct TrainProportionsArgs {
    /// Dataset folder with manifest.jsonl (train split to fit, val split to select).
    #[arg(long, default_value = "../shared/datasets/oad")]
    data: PathBuf,
    /// The weights to write; `<stem>.log.jsonl` and `<stem>.json` (command, data, commit, scores) go beside.
    #[arg(long, default_value = "crate/weights/proportions.safetensors")]
    out: PathBuf,
    /// The method whose layouts the model learns to stretch (it must align).
    #[arg(long, default_value = "lscm+rectify+aspect")]
    base: Method,
    /// Passes over the training charts.
    #[arg(long, default_value_t = TrainOptions::default().epochs)]
    epochs: usize,
    /// Hidden width.
    #[arg(long, default_value_t = TrainOptions::default().hidden)]
    hidden: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    lr: f64,
    /// Charts per batch.
    #[arg(long, default_value_t = TrainOptions::default().batch)]
    batch: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads for loading the dataset.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Do not train: print what these weights leave on --split (markdown; `--json` for JSON).
    #[arg(long)]
    evaluate: Option<PathBuf>,
    /// The split --evaluate scores.
    #[arg(long, default_value = "val")]
    split: String,
    /// --evaluate: print JSON instead of markdown.
    #[arg(long)]
    json: bool,
}

impl TrainProportionsArgs {
    pub fn run(self) -> Result<()> {
        if !(self.base.align || self.base.rectify || self.base.straighten) || self.base.proportions
        {
            return Err(dreamuv::Error::InvalidOption {
                name: "base",
                reason: format!(
                    "{} does not align (or is stretched already)",
                    self.base.name()
                ),
            });
        }
        if let Some(w) = &self.evaluate {
            let net = ProportionsNet::from_safetensors(&std::fs::read(w)?)?;
            let (samples, failed) =
                train::load_split(&self.data, &self.split, 1, self.base, self.threads)?;
            let margin = net.config().margin;
            let sc = train::score(&samples, &train::decisions(&net, &samples, margin));
            if self.json {
                say!("{}", serde_json::to_string_pretty(&sc).unwrap_or_default());
            } else {
                say!(
                    "{} split, {} charts ({failed} meshes failed), {} layouts, margin {margin}: {:.1}% of the charts stretched\n\n| artist_rmse (median) | {} | {}+proportions |\n|---|---|---|\n| all charts | {:.4} | {:.4} |\n| flip-free | {:.4} | {:.4} |\n| flip-free >= 40 triangles | {:.4} | {:.4} |\n| mean, all charts | {:.4} | {:.4} |",
                    self.split,
                    samples.len(),
                    self.base.name(),
                    100.0 * sc.stretched,
                    self.base.name(),
                    self.base.name(),
                    sc.all[1],
                    sc.all[0],
                    sc.flip_free[1],
                    sc.flip_free[0],
                    sc.flip_free_40[1],
                    sc.flip_free_40[0],
                    sc.mean[1],
                    sc.mean[0],
                );
            }
            return Ok(());
        }
        let opts = TrainOptions {
            hidden: self.hidden,
            epochs: self.epochs,
            lr: self.lr,
            batch: self.batch,
            seed: self.seed,
        };
        let t0 = std::time::Instant::now();
        let (train_set, train_failed) =
            train::load_split(&self.data, "train", 1, self.base, self.threads)?;
        let (val_set, val_failed) =
            train::load_split(&self.data, "val", 1, self.base, self.threads)?;
        eprintln!(
            "train: {} charts ({train_failed} meshes failed); val: {} charts ({val_failed} failed); loaded in {:.1} s",
            train_set.len(),
            val_set.len(),
            t0.elapsed().as_secs_f64()
        );
        let mut meta = run_metadata(
            &self.data,
            &[
                ("train_charts", train_set.len()),
                ("val_charts", val_set.len()),
            ],
            &opts,
        );
        meta.insert("base_method".into(), self.base.name());
        let trained = record(&self.out, |log, on_best| {
            train::train(&train_set, &val_set, &opts, &meta, log, on_best)
        })?;
        let net = ProportionsNet::from_safetensors(&trained.weights)?;
        let provenance = serde_json::json!({
            "command": meta.get("train_command"),
            "config": net.config(),
            "metadata": ProportionsNet::metadata(&trained.weights),
            "best_epoch": trained.best.0,
            "val_relative": trained.best.1,
            "seconds": t0.elapsed().as_secs_f64(),
        });
        std::fs::write(
            self.out.with_extension("json"),
            serde_json::to_string_pretty(&provenance).unwrap_or_default(),
        )?;
        eprintln!(
            "wrote {} ({} bytes): epoch {}, val relative median {:.4} at margin {}",
            self.out.display(),
            trained.weights.len(),
            trained.best.0,
            trained.best.1,
            net.config().margin
        );
        Ok(())
    }
}
