//! `dreamuv train-seams`: train the seam model ([`dreamuv::seams::train`]) on a dataset's train split, select
//! on val, and write the f16 weights with their command, log and provenance beside them.

use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;

use dreamuv::seams::train::{self, TrainOptions};
use dreamuv::Result;

/// Arguments of `dreamuv train-seams`.
#[derive(clap::Args)]
pub struct TrainSeamsArgs {
    /// Dataset folder with manifest.jsonl (train split to fit, val split to select).
    #[arg(long, default_value = "../shared/datasets/oad")]
    data: PathBuf,
    /// The weights to write; `<stem>.log.jsonl` and `<stem>.json` (command, data, commit, scores) go beside.
    #[arg(long, default_value = "crate/weights/seams.safetensors")]
    out: PathBuf,
    /// Hidden width.
    #[arg(long, default_value_t = TrainOptions::default().hidden)]
    hidden: usize,
    /// Message-passing rounds (0: a per-edge network without context).
    #[arg(long, default_value_t = TrainOptions::default().rounds)]
    rounds: usize,
    /// Passes over the training meshes.
    #[arg(long, default_value_t = TrainOptions::default().epochs)]
    epochs: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    lr: f64,
    /// Edges per batch.
    #[arg(long, default_value_t = TrainOptions::default().batch_edges)]
    batch_edges: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads for loading the dataset.
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

impl TrainSeamsArgs {
    pub fn run(self) -> Result<()> {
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
        let edges: usize = train_set.iter().map(|s| s.graph.len()).sum();
        let seams: usize = train_set
            .iter()
            .map(|s| s.labels.iter().filter(|l| **l == Some(true)).count())
            .sum();
        eprintln!(
            "train: {} meshes ({} failed), {edges} edges, {seams} artist seams; val: {} meshes ({} failed); loaded in {:.1} s",
            train_set.len(),
            train_failed,
            val_set.len(),
            val_failed,
            t0.elapsed().as_secs_f64()
        );
        let command = crate::command_line();
        let commit = std::process::Command::new("git")
            .args(["rev-parse", "HEAD"])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default();
        let meta = HashMap::from([
            ("train_command".to_string(), command.clone()),
            ("git_commit".to_string(), commit),
            ("dataset".to_string(), self.data.display().to_string()),
            ("train_meshes".to_string(), train_set.len().to_string()),
            ("train_edges".to_string(), edges.to_string()),
            (
                "train_options".to_string(),
                serde_json::to_string(&opts).unwrap_or_default(),
            ),
        ]);
        let log_path = self.out.with_extension("log.jsonl");
        if let Some(dir) = self.out.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let mut log_file = std::fs::File::create(&log_path)?;
        let trained = train::train(&train_set, &val_set, &opts, &meta, &mut |line| {
            eprintln!("{line}");
            let _ = writeln!(log_file, "{line}");
        })?;
        std::fs::write(&self.out, &trained.weights)?;
        let net = dreamuv::seams::SeamNet::from_safetensors(&trained.weights)?;
        let sidecar = serde_json::json!({
            "command": command,
            "config": net.config(),
            "metadata": net.metadata(),
            "best_epoch": trained.best.0,
            "val_f1_median": trained.best.1,
            "seconds": t0.elapsed().as_secs_f64(),
        });
        std::fs::write(
            self.out.with_extension("json"),
            serde_json::to_string_pretty(&sidecar).unwrap_or_default(),
        )?;
        eprintln!(
            "wrote {} ({} bytes): epoch {}, val median edge F1 {:.4} at threshold {}",
            self.out.display(),
            trained.weights.len(),
            trained.best.0,
            trained.best.1,
            net.config().threshold
        );
        Ok(())
    }
}
