//! `dreamuv train`: train the flow model on a dataset ([`dreamuv::learned::train::Trainer`]) with a progress bar, then
//! write the weights and what the run records beside them ([`dreamuv::learned::train::run_metadata`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use dreamuv::learned::train::{self, TrainConfig, Trainer};
use dreamuv::learned::Rng;
use dreamuv::{Error, Result};

use crate::progress;

/// Arguments of `dreamuv train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// A preset (tiny, small, base, straight, paper) or a JSON file with a full training config.
    #[arg(long, default_value = "small")]
    config: String,
    /// Run folder (checkpoints, log.jsonl, model.safetensors).
    #[arg(long)]
    out: PathBuf,
    /// Continue the run saved in --out (its own config is used).
    #[arg(long)]
    resume: bool,
    /// Dataset folder with manifest.jsonl.
    #[arg(long, default_value = "../shared/datasets/oad")]
    data: PathBuf,
    /// Stage 1 (flow matching) steps.
    #[arg(long)]
    steps: Option<usize>,
    /// Stage 2 (Model-in-the-Loop) steps.
    #[arg(long)]
    mitl_steps: Option<usize>,
    /// Interior vertex weight of the loss (1.0 = uniform, the paper's base; 0.1 = boundary-weighted).
    #[arg(long)]
    interior_weight: Option<f32>,
    /// Vertex budget per batch.
    #[arg(long)]
    batch_vertices: Option<usize>,
    /// Peak learning rate.
    #[arg(long)]
    lr: Option<f64>,
    /// Validation charts.
    #[arg(long)]
    val_charts: Option<usize>,
    /// Seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads for loading the dataset.
    #[arg(long)]
    threads: Option<usize>,
}

impl TrainArgs {
    /// The training config: the preset or JSON file of `--config`, with the flags given applied over it.
    fn config(&self) -> Result<TrainConfig> {
        let config = &self.config;
        let mut cfg = if Path::new(config).is_file() {
            let text = std::fs::read_to_string(config)?;
            serde_json::from_str(&text).map_err(|e| Error::InvalidOption {
                name: "config",
                reason: format!("{config}: {e}"),
            })
        } else {
            dreamuv::learned::Config::preset(config).map(|model| TrainConfig {
                model,
                ..Default::default()
            })
        }?;
        if let Some(v) = self.steps {
            cfg.steps = v;
        }
        if let Some(v) = self.mitl_steps {
            cfg.mitl_steps = v;
        }
        if let Some(v) = self.interior_weight {
            cfg.weights.interior = v;
        }
        if let Some(v) = self.batch_vertices {
            cfg.batch_vertices = v;
        }
        if let Some(v) = self.lr {
            cfg.lr = v;
        }
        if let Some(v) = self.val_charts {
            cfg.val_charts = v;
        }
        if let Some(v) = self.seed {
            cfg.seed = v;
        }
        Ok(cfg)
    }

    /// Load the dataset, train (or resume) the run in `--out`, and write its weights.
    pub fn run(self) -> Result<()> {
        let cfg = self.config()?;
        let (out, data) = (self.out.as_path(), self.data.as_path());
        let threads = self
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let mut trainer = Trainer::new(cfg, out, self.resume)?;
        let cfg = trainer.cfg.clone();
        eprintln!("model: {}", train::describe(&cfg.model));
        let t0 = Instant::now();
        let train_set = train::load_charts(data, "train", &cfg, threads)?;
        let mut val_set = train::load_charts(data, "val", &cfg, threads)?;
        // a fixed, seeded subset of val charts
        let mut rng = Rng::new(cfg.seed ^ 0x5EED);
        for i in (1..val_set.charts.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            val_set.charts.swap(i, j);
        }
        val_set.charts.truncate(cfg.val_charts);
        eprintln!(
            "train: {} charts from {} meshes (dropped {:?}); val: {} charts; loaded in {:.0} s",
            train_set.charts.len(),
            train_set.meshes,
            train_set.dropped,
            val_set.charts.len(),
            t0.elapsed().as_secs_f64()
        );
        let pb = progress::steps(cfg.steps + cfg.mitl_steps);
        pb.set_position(trainer.step() as u64);
        let interactive = progress::interactive();
        trainer.run(&train_set.charts, &val_set.charts, 10, &mut |e| {
            pb.set_position(e.step as u64);
            pb.set_message(format!("{} loss {:.4} {:.2} steps/s", e.stage, e.loss, e.steps_per_s));
            if let Some(v) = &e.val {
                pb.println(format!(
                    "step {} val loss {:.4}: pack {:.3} (lscm+align {:.3}), artist_rmse {:.4} (lscm+align {:.4}), flipped charts {:.3}",
                    e.step,
                    e.val_loss.unwrap_or(f64::NAN),
                    v.pack,
                    v.lscm_pack,
                    v.artist_rmse,
                    v.lscm_artist_rmse,
                    v.share_flipped
                ));
            } else if !interactive && e.step % 100 == 0 {
                eprintln!("step {} {} loss {:.4} {:.2} steps/s", e.step, e.stage, e.loss, e.steps_per_s);
            }
        })?;
        pb.finish_and_clear();
        let meta = train::run_metadata(&trainer, &crate::command_line(), data)?;
        let bytes = train::save_model(&trainer, &meta)?;
        eprintln!(
            "wrote {} ({} KiB)",
            out.join("model.safetensors").display(),
            bytes / 1024
        );
        Ok(())
    }
}
