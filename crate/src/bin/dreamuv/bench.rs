//! `dreamuv bench`: time the unwrap methods on meshes and print a markdown table (best of several runs).

use std::path::PathBuf;
use std::time::Instant;

use dreamuv::io::LoadOptions;
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use dreamuv::Result;

use crate::args::ModelArgs;
use crate::files::{list_files, read_asset};

/// Arguments of `dreamuv bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Files or folders to time (default: tests/fixtures).
    #[arg(default_value = "tests/fixtures")]
    paths: Vec<PathBuf>,
    /// Repetitions per file.
    #[arg(long, default_value_t = 5)]
    reps: usize,
    #[command(flatten)]
    model: ModelArgs,
}

impl BenchArgs {
    /// Time every classical method (and the learned ones when their weights are there) on every file.
    pub fn run(self) -> Result<()> {
        let (reps, model) = (self.reps, &self.model);
        // the model is timed when its weights are there (the shipped default, or --weights)
        let net = if model.weights.is_file() {
            model.load(&[Method::MODEL])?
        } else {
            None
        };
        let mut methods = vec![
            Method::LSCM,
            Method::LSCM_ALIGN,
            Method::HARMONIC,
            Method::LSCM_RECTIFY,
            Method::LSCM_STRAIGHTEN,
        ];
        if net.is_some() {
            methods.extend(Method::LEARNED);
        }
        let mut files = Vec::new();
        for p in &self.paths {
            files.extend(list_files(p, None)?);
        }
        println!("Best of {reps} runs; the model samples with {} Euler steps (ms per step in the last column).", model.steps);
        println!();
        println!("| file | faces | charts | method | ms per mesh | ms per 1k vertices | ratio to lscm | model: whole unwrap ms / steps / 1k vertices |");
        println!("|---|---|---|---|---|---|---|---|");
        for f in &files {
            let asset = read_asset(f, &LoadOptions::default())?;
            let mut warnings = Vec::new();
            let charts = unwrap::mesh_charts(&asset.mesh, &UnwrapOptions::default(), &mut warnings);
            let verts: usize = charts.iter().map(|c| c.positions.len()).sum();
            let mut base = f64::NAN;
            for &method in &methods {
                let opts = UnwrapOptions {
                    method,
                    sample: model.sample_options(),
                    ..Default::default()
                };
                let mut best = f64::INFINITY;
                let net = net.as_ref().map(|n| &n.0);
                for _ in 0..reps.max(1) {
                    let t0 = Instant::now();
                    unwrap::unwrap_mesh_with(&asset.mesh, &opts, net, &mut unwrap::no_progress)?;
                    best = best.min(t0.elapsed().as_secs_f64() * 1e3);
                }
                let per_step = if method.is_learned() {
                    format!(
                        "{:.3}",
                        best / model.steps.max(1) as f64 / (verts.max(1) as f64 / 1000.0)
                    )
                } else {
                    "–".to_string()
                };
                if method == Method::LSCM {
                    base = best;
                }
                println!(
                    "| {} | {} | {} | {method} | {best:.2} | {:.3} | {:.2} | {per_step} |",
                    f.file_name()
                        .map(|n| n.to_string_lossy().to_string())
                        .unwrap_or_default(),
                    asset.mesh.faces.len(),
                    charts.len(),
                    best / (verts.max(1) as f64 / 1000.0),
                    best / base,
                );
            }
        }
        Ok(())
    }
}
