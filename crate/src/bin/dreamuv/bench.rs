//! `dreamuv bench`: time the unwrap methods on meshes and print a markdown table (best of several runs);
//! `--pack`: time the packing stage alone, by boxes and by shapes, on the same flattened islands;
//! `--charts`: time the flattening of single charts, each method against `lscm+align` on the same chart;
//! `--stages`: where the default unwrap of a mesh with new seams spends its time.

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
    /// Time packing alone: each mesh flattened once (lscm+rectify, new seams), then packed by boxes only and
    /// by shapes (the default); per mesh and in total, with the pack of each.
    #[arg(long)]
    pack: bool,
    /// Time flattening alone, chart by chart: every chart of the files' own layouts that protocol A takes
    /// (edge-connected, at least 4 triangles, a disk or a disk with holes, with UV area) flattened by
    /// lscm+align, lscm+rectify, lscm+rectify+aspect, lscm+rectify+aspect+proportions (the default) and
    /// lscm+straighten (best of --reps
    /// each); per chart the ratio to lscm+align on the same chart, by size.
    #[arg(long, conflicts_with = "pack")]
    charts: bool,
    /// Time the stages of the default unwrap with new seams, the page's and `unwrapArrays`' path: reading
    /// the file, cutting the seams (the charts known), flattening (with the boundary stage), packing (from the
    /// last chart flattened to the packed layout) and writing the GLB; best of --reps per stage.
    #[arg(long, conflicts_with_all = ["pack", "charts"])]
    stages: bool,
    /// Dataset split when a folder has a manifest.jsonl (train, val, test).
    #[arg(long)]
    split: Option<String>,
    /// Only every Nth file (the 1st, the N+1th, ...).
    #[arg(long, value_name = "N", default_value_t = 1)]
    every: usize,
    /// `--pack`: padding between islands in texels.
    #[arg(long, default_value_t = 4.0)]
    padding: f32,
    /// `--pack`: texture resolution the padding refers to.
    #[arg(long, default_value_t = 1024)]
    resolution: u32,
}

impl BenchArgs {
    /// Time every classical method (and the learned ones when their weights are there) on every file.
    pub fn run(self) -> Result<()> {
        if self.pack {
            return self.run_pack();
        }
        if self.charts {
            return self.run_charts();
        }
        if self.stages {
            return self.run_stages();
        }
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
        let files = self.files()?;
        say!("Best of {reps} runs; the model samples with {} Euler steps (ms per step in the last column).", model.steps);
        say!();
        say!("| file | faces | charts | method | ms per mesh | ms per 1k vertices | ratio to lscm | model: whole unwrap ms / steps / 1k vertices |");
        say!("|---|---|---|---|---|---|---|---|");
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
                say!(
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

    /// `--stages`: the default unwrap with new seams, stage by stage (best of `reps` runs per stage).
    fn run_stages(&self) -> Result<()> {
        let opts = UnwrapOptions {
            method: Method::RECOMMENDED,
            reseam: true,
            ..Default::default()
        };
        say!(
            "The default ({}) with new seams, ms per stage, best of {} runs each:",
            opts.method,
            self.reps
        );
        say!();
        say!("| file | faces | charts | read | seams | flatten | pack | GLB | total (sum) |");
        say!("|---|---|---|---|---|---|---|---|---|");
        for f in &self.files()? {
            let mut best = [f64::INFINITY; 5];
            let (mut faces, mut charts) = (0, 0);
            for _ in 0..self.reps.max(1) {
                let t0 = Instant::now();
                let asset = read_asset(f, &LoadOptions::default())?;
                let read = t0.elapsed().as_secs_f64();
                let (mut seams, mut flat) = (read, read);
                let mut progress = |stage: unwrap::Stage, done: usize, total: usize| {
                    let now = t0.elapsed().as_secs_f64();
                    match stage {
                        unwrap::Stage::Charts => seams = now,
                        unwrap::Stage::Flatten if done == total => flat = now,
                        _ => {}
                    }
                    unwrap::Control::Continue
                };
                let r = unwrap::unwrap_mesh_with(&asset.mesh, &opts, None, &mut progress)?;
                let packed = t0.elapsed().as_secs_f64();
                std::hint::black_box(dreamuv::io::export_glb(
                    &asset,
                    &r.layout,
                    &Default::default(),
                )?);
                let all = t0.elapsed().as_secs_f64();
                let times = [
                    read,
                    seams - read,
                    flat - seams,
                    packed - flat,
                    all - packed,
                ];
                for (b, t) in best.iter_mut().zip(times) {
                    *b = b.min(t * 1e3);
                }
                (faces, charts) = (asset.mesh.faces.len(), r.charts.len());
            }
            say!(
                "| {} | {faces} | {charts} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                f.file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_default(),
                best[0],
                best[1],
                best[2],
                best[3],
                best[4],
                best.iter().sum::<f64>(),
            );
        }
        Ok(())
    }

    /// The files of `paths` (of `--split` where a folder has a manifest), every `--every`th.
    fn files(&self) -> Result<Vec<PathBuf>> {
        let mut files = Vec::new();
        for p in &self.paths {
            files.extend(list_files(p, self.split.as_deref())?);
        }
        Ok(files.into_iter().step_by(self.every.max(1)).collect())
    }

    /// `--pack`: packing by boxes and by shapes on the same flattened islands (best of `reps` runs each).
    fn run_pack(&self) -> Result<()> {
        let files = self.files()?;
        say!(
            "Packing alone, best of {} runs, on islands flattened once (lscm+rectify, new seams); padding {} texels at {}.",
            self.reps, self.padding, self.resolution
        );
        say!();
        say!("| file | islands | boxes ms | shapes ms | ratio | pack, boxes | pack, shapes |");
        say!("|---|---|---|---|---|---|---|");
        let (mut total_box, mut total_shape) = (0.0, 0.0);
        let mut ratios = Vec::new();
        let (mut packs_box, mut packs_shape) = (Vec::new(), Vec::new());
        for f in &files {
            let asset = read_asset(f, &LoadOptions::default())?;
            let opts = UnwrapOptions {
                method: Method::LSCM_RECTIFY,
                reseam: true,
                ..Default::default()
            };
            let flat = unwrap::flatten(&asset.mesh, &opts, None, &mut unwrap::no_progress)?;
            let mut row = Vec::new();
            for shapes in [false, true] {
                let pack = dreamuv::pack::PackOptions {
                    shapes,
                    padding: self.padding,
                    resolution: self.resolution,
                    ..Default::default()
                };
                let mut best = f64::INFINITY;
                let mut out = None;
                for _ in 0..self.reps.max(1) {
                    let t0 = Instant::now();
                    out = Some(flat.pack(&pack));
                    best = best.min(t0.elapsed().as_secs_f64() * 1e3);
                }
                let layout = out.expect("reps >= 1").layout;
                let m = dreamuv::metrics::evaluate(
                    &asset.mesh.positions,
                    &asset.mesh.faces,
                    &layout.uv,
                    &layout.faces,
                );
                row.push((best, m.pack, m.islands));
            }
            ratios.push(row[1].0 / row[0].0);
            total_box += row[0].0;
            total_shape += row[1].0;
            packs_box.push(row[0].1);
            packs_shape.push(row[1].1);
            say!(
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.4} | {:.4} |",
                f.file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_default(),
                row[1].2,
                row[0].0,
                row[1].0,
                row[1].0 / row[0].0,
                row[0].1,
                row[1].1
            );
        }
        use dreamuv::metrics::median;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        say!();
        say!(
            "{} meshes: packing took {total_box:.0} ms by boxes, {total_shape:.0} ms by shapes ({:.2}x; per mesh, median {:.2}x); pack mean {:.4} -> {:.4}, median {:.4} -> {:.4}",
            files.len(),
            total_shape / total_box,
            median(&ratios),
            mean(&packs_box),
            mean(&packs_shape),
            median(&packs_box),
            median(&packs_shape)
        );
        Ok(())
    }

    /// `--charts`: flattening time per chart, each method against `lscm+align` on the same chart.
    fn run_charts(&self) -> Result<()> {
        use dreamuv::charts::{self, Connectivity};
        use dreamuv::eval::EvalOptions;
        use dreamuv::metrics::median;
        let methods = [
            Method::LSCM_ALIGN,
            Method::LSCM_RECTIFY,
            Method::LSCM_RECTIFY_ASPECT,
            Method::LSCM_RECTIFY_ASPECT_PROPORTIONS,
            Method::LSCM_STRAIGHTEN,
        ];
        // per chart: triangles, then the best time of each method (µs)
        let mut rows: Vec<(usize, [f64; 5])> = Vec::new();
        let files = self.files()?;
        for f in &files {
            let asset = read_asset(f, &LoadOptions::default())?;
            let Ok(layout) = asset.mesh.uv_layout(0) else {
                continue;
            };
            for c in charts::from_layout(&asset.mesh, &layout, Connectivity::Edge) {
                if dreamuv::eval::skip_reason(&c, EvalOptions::default().min_triangles).is_some() {
                    continue;
                }
                let mut t = [f64::INFINITY; 5];
                for (k, m) in methods.iter().enumerate() {
                    for _ in 0..self.reps.max(1) {
                        let t0 = Instant::now();
                        let _ = m.flatten_chart(&c);
                        t[k] = t[k].min(t0.elapsed().as_secs_f64() * 1e6);
                    }
                }
                rows.push((c.len(), t));
            }
        }
        say!(
            "Flattening alone, chart by chart, best of {} runs: {} charts of {} files (their own seams). Ratios to lscm+align on the same chart.",
            self.reps,
            rows.len(),
            files.len()
        );
        say!();
        say!("| method | charts | triangles | µs per chart, median | ratio, median | ratio, 90th percentile | share of charts above 2x | pooled ratio |");
        say!("|---|---|---|---|---|---|---|---|");
        let buckets: [(&str, usize, usize); 4] = [
            ("all", 0, usize::MAX),
            ("<16", 0, 16),
            ("16-39", 16, 40),
            (">=40", 40, usize::MAX),
        ];
        // the baseline's own time first (its ratios are 1), so that a change to it shows beside the others'
        for (k, m) in methods.iter().enumerate() {
            for (name, lo, hi) in buckets {
                let sel: Vec<&(usize, [f64; 5])> =
                    rows.iter().filter(|r| (lo..hi).contains(&r.0)).collect();
                if sel.is_empty() {
                    continue;
                }
                let mut ratio: Vec<f64> = sel.iter().map(|r| r.1[k] / r.1[0]).collect();
                let us: Vec<f64> = sel.iter().map(|r| r.1[k]).collect();
                let pooled = sel.iter().map(|r| r.1[k]).sum::<f64>()
                    / sel.iter().map(|r| r.1[0]).sum::<f64>();
                let above = ratio.iter().filter(|&&x| x > 2.0).count() as f64 / ratio.len() as f64;
                ratio.sort_by(|a, b| a.total_cmp(b));
                let p90 = ratio[(ratio.len() * 9 / 10).min(ratio.len() - 1)];
                say!(
                    "| {m} | {} | {name} | {:.1} | {:.2} | {:.2} | {:.3} | {:.2} |",
                    sel.len(),
                    median(&us),
                    median(&ratio),
                    p90,
                    above,
                    pooled
                );
            }
        }
        Ok(())
    }
}
