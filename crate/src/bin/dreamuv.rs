//! The `dreamuv` command line: a thin shell over the library (argument parsing, files, progress bars).
//!
//! ```text
//! dreamuv eval ../shared/datasets/oad --split test --out docs/results.md
//! dreamuv unwrap in.glb -o out.glb --method lscm+align
//! dreamuv render in.glb -o layout.png --heat conformal
//! dreamuv bench
//! ```

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use dreamuv::eval::{self, EvalOptions, MeshEval, Protocol};
use dreamuv::flow::Rng;
use dreamuv::io::{self, Asset, ExportOptions, LoadOptions, UvTarget};
use dreamuv::render::{self, Heat, RenderOptions};
use dreamuv::seams::SeamOptions;
use dreamuv::train::{self, TrainConfig, Trainer};
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use dreamuv::{Error, Result};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "dreamuv",
    version,
    about = "Artist-like UV unwrapping: evaluate, unwrap, render, benchmark"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProtocolArg {
    /// Per chart, on the artist's seams (the paper's table).
    A,
    /// Whole mesh, complete layout.
    B,
}

#[derive(Clone, Copy, ValueEnum)]
enum HeatArg {
    /// Conformal distortion s1/s2.
    Conformal,
    /// Isometric distortion.
    Isometric,
}

#[derive(Clone, Copy, ValueEnum)]
enum TargetArg {
    /// New UVs in TEXCOORD_0, the originals moved up one set.
    Replace,
    /// New UVs in the next free TEXCOORD_n.
    NextFree,
}

/// Caps that protect memory and time; an input over one fails with a message naming the cap.
#[derive(clap::Args, Clone)]
struct LimitArgs {
    /// Largest number of triangles read from a file.
    #[arg(long, default_value_t = LoadOptions::default().max_triangles)]
    max_triangles: usize,
    /// Largest number of vertices read from a file (as stored, before welding).
    #[arg(long, default_value_t = LoadOptions::default().max_vertices)]
    max_vertices: usize,
    /// Largest file (and, separately, all its buffers together), in MiB.
    #[arg(long, default_value_t = LoadOptions::default().max_bytes >> 20)]
    max_mib: usize,
    /// Largest number of charts unwrapped.
    #[arg(long, default_value_t = UnwrapOptions::default().max_charts)]
    max_charts: usize,
}

impl LimitArgs {
    fn load(&self) -> LoadOptions {
        LoadOptions {
            max_triangles: self.max_triangles,
            max_vertices: self.max_vertices,
            max_bytes: self.max_mib.saturating_mul(1 << 20),
        }
    }
}

/// How new seams are cut (a mesh without UVs, or --reseam).
#[derive(clap::Args, Clone)]
struct SeamArgs {
    /// Largest angle (degrees) between a face's normal and its chart's mean normal.
    #[arg(long, default_value_t = SeamOptions::default().max_angle)]
    max_angle: f32,
    /// Merge neighbouring charts while the merged chart's LSCM distortion (area-weighted mean E_conf and
    /// E_iso) stays at or below this; 1 turns merging off.
    #[arg(long, default_value_t = SeamOptions::default().merge_distortion)]
    merge_distortion: f64,
    /// Largest chart as a fraction of the mesh's 3D area (0: no cap).
    #[arg(long, default_value_t = SeamOptions::default().max_chart_area)]
    max_chart_area: f64,
}

impl SeamArgs {
    fn options(&self) -> SeamOptions {
        SeamOptions {
            max_angle: self.max_angle,
            merge_distortion: self.merge_distortion,
            max_chart_area: self.max_chart_area,
            ..Default::default()
        }
    }
}

/// The learned model's weights and sampler.
#[derive(clap::Args, Clone)]
struct ModelArgs {
    /// Weights for --method model (f16 safetensors written by `dreamuv train`).
    #[arg(long, default_value = "crate/weights/default.safetensors")]
    weights: PathBuf,
    /// Euler steps of the sampler.
    #[arg(long, default_value_t = dreamuv::flow::SampleOptions::default().steps)]
    steps: usize,
    /// Seed of the sampler.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start-noise scale of the sampler (1 = as trained, 0 = deterministic from the prior); default: 0 for a
    /// prior-conditioned model (extra --samples at 1), 1 for the noise prior.
    #[arg(long)]
    temperature: Option<f32>,
}

impl ModelArgs {
    fn sample_options(&self) -> dreamuv::flow::SampleOptions {
        dreamuv::flow::SampleOptions {
            steps: self.steps,
            seed: self.seed,
            temperature: self.temperature,
        }
    }

    /// Load the weights when one of `methods` needs them.
    fn load(
        &self,
        methods: &[Method],
    ) -> Result<Option<(dreamuv::model::FlowNet, dreamuv::flow::SampleOptions)>> {
        if !methods.iter().any(|m| m.is_learned()) {
            return Ok(None);
        }
        let net = read_weights(&self.weights, "weights")?;
        Ok(Some((net, self.sample_options())))
    }
}

/// A model from a weights file; `what` names it in the error.
fn read_weights(path: &Path, what: &str) -> Result<dreamuv::model::FlowNet> {
    let bytes = std::fs::read(path).map_err(|e| {
        Error::Io(format!(
            "{what} {}: {e} (train with `dreamuv train`, or pass --weights)",
            path.display()
        ))
    })?;
    dreamuv::model::FlowNet::from_safetensors(&bytes, None)
}

#[derive(Subcommand)]
enum Command {
    /// Score UV layouts with the METRICS.md metrics (protocol A per chart, B per mesh).
    Eval {
        /// A .glb/.gltf file, a folder of them, or a dataset folder with manifest.jsonl.
        path: PathBuf,
        /// Methods, comma-separated: gt, lscm, lscm+align, harmonic, abf, lscm+rectify, model, model+rectify.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "gt,lscm,lscm+align,harmonic,lscm+rectify"
        )]
        method: Vec<String>,
        /// Protocol A (per chart) or B (whole mesh).
        #[arg(long, value_enum, default_value = "a", ignore_case = true)]
        protocol: ProtocolArg,
        /// Dataset split to use when the folder has a manifest.jsonl (train, val, test).
        #[arg(long)]
        split: Option<String>,
        /// Only the first N files (in sorted order).
        #[arg(long)]
        limit: Option<usize>,
        /// Print one JSON object instead of the markdown table.
        #[arg(long)]
        json: bool,
        /// Also write the markdown table, headed by the command that made it, to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Protocol B: strip the files' seams and cut new ones (seams::segment), as for a mesh without UVs.
        #[arg(long)]
        reseam: bool,
        /// Also score the learned methods of --method with other weights or steps, as rows `method@NAME`
        /// (repeatable): NAME=PATH to a .safetensors file written by `dreamuv train`, optionally followed by
        /// @STEPS (Euler steps for this variant; default --steps).
        #[arg(long = "variant", value_name = "NAME=PATH")]
        variants: Vec<String>,
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        seams: SeamArgs,
    },
    /// Unwrap a mesh and write a GLB with the new UVs.
    Unwrap {
        /// Input .glb or .gltf (external buffers are read from beside it).
        input: PathBuf,
        /// Output .glb.
        #[arg(short, long)]
        output: PathBuf,
        /// Flattening method: lscm, lscm+align, harmonic, abf, lscm+rectify, model, model+rectify, or auto
        /// (model+rectify when the --weights file exists, else lscm+align).
        #[arg(long, default_value = "auto")]
        method: String,
        /// Where the new UVs go.
        #[arg(long, value_enum, default_value = "replace")]
        uv_target: TargetArg,
        /// Padding between islands in texels.
        #[arg(long, default_value_t = 4.0)]
        padding: f32,
        /// Texture resolution the padding refers to.
        #[arg(long, default_value_t = 1024)]
        resolution: u32,
        /// Stack identical islands (copies of one part, flattened alike) on one place, as game art does.
        #[arg(long)]
        stack: bool,
        /// Also write the layout as PNG here.
        #[arg(long)]
        png: Option<PathBuf>,
        #[command(flatten)]
        model: ModelArgs,
        /// Layouts drawn per chart by the model; the flip-free one that packs best is kept.
        #[arg(long, default_value_t = 1)]
        samples: usize,
        /// Ignore the file's seams and cut new ones (a mesh without UVs always gets new seams).
        #[arg(long)]
        reseam: bool,
        #[command(flatten)]
        seams: SeamArgs,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Draw a UV layout as PNG: the file's own UVs, or a method's unwrap.
    Render {
        /// Input .glb or .gltf.
        input: PathBuf,
        /// Output .png.
        #[arg(short, long)]
        output: PathBuf,
        /// Draw this method's unwrap instead of the file's UV set.
        #[arg(long)]
        method: Option<String>,
        /// The file's UV set to draw.
        #[arg(long, default_value_t = 0)]
        uv_set: usize,
        /// Colour faces by distortion.
        #[arg(long, value_enum)]
        heat: Option<HeatArg>,
        /// Draw a checker under the islands.
        #[arg(long)]
        checker: bool,
        /// Image size in pixels.
        #[arg(long, default_value_t = 1024)]
        size: u32,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Train the flow model on a dataset's train split (validating on val), writing runs/<name>.
    Train {
        /// A preset (tiny, small, base, paper) or a JSON file with a full training config.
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
    },
    /// Benchmark the unwrap methods on meshes (ms per chart and per 1k vertices).
    Bench {
        /// Files or folders to time (default: tests/fixtures).
        #[arg(default_value = "tests/fixtures")]
        paths: Vec<PathBuf>,
        /// Repetitions per file.
        #[arg(long, default_value_t = 5)]
        reps: usize,
        #[command(flatten)]
        model: ModelArgs,
    },
}

fn main() {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Eval {
            path,
            method,
            protocol,
            split,
            limit,
            json,
            out,
            threads,
            reseam,
            variants,
            model,
            seams,
        } => cmd_eval(
            &path,
            &method,
            protocol,
            split.as_deref(),
            limit,
            json,
            out.as_deref(),
            threads,
            reseam,
            &variants,
            &model,
            &seams,
        ),
        Command::Unwrap {
            input,
            output,
            method,
            uv_target,
            padding,
            resolution,
            stack,
            png,
            model,
            samples,
            reseam,
            seams,
            limits,
        } => cmd_unwrap(
            &input,
            &output,
            &method,
            uv_target,
            dreamuv::pack::PackOptions {
                padding,
                resolution,
                stack,
                ..Default::default()
            },
            png.as_deref(),
            &model,
            samples,
            reseam,
            &seams,
            &limits,
        ),
        Command::Render {
            input,
            output,
            method,
            uv_set,
            heat,
            checker,
            size,
            limits,
        } => cmd_render(
            &input,
            &output,
            method.as_deref(),
            uv_set,
            heat,
            checker,
            size,
            &limits,
        ),
        Command::Bench { paths, reps, model } => cmd_bench(&paths, reps, &model),
        Command::Train {
            config,
            out,
            resume,
            data,
            steps,
            mitl_steps,
            interior_weight,
            batch_vertices,
            lr,
            val_charts,
            seed,
            threads,
        } => (|| -> Result<()> {
            let mut cfg = if Path::new(&config).is_file() {
                let text = std::fs::read_to_string(&config)?;
                serde_json::from_str(&text).map_err(|e| Error::InvalidOption {
                    name: "config",
                    reason: format!("{config}: {e}"),
                })
            } else {
                dreamuv::model::Config::preset(&config).map(|model| TrainConfig {
                    model,
                    ..Default::default()
                })
            }?;
            if let Some(v) = steps {
                cfg.steps = v;
            }
            if let Some(v) = mitl_steps {
                cfg.mitl_steps = v;
            }
            if let Some(v) = interior_weight {
                cfg.weights.interior = v;
            }
            if let Some(v) = batch_vertices {
                cfg.batch_vertices = v;
            }
            if let Some(v) = lr {
                cfg.lr = v;
            }
            if let Some(v) = val_charts {
                cfg.val_charts = v;
            }
            if let Some(v) = seed {
                cfg.seed = v;
            }
            cmd_train(cfg, &out, resume, &data, threads)
        })(),
    };
    if let Err(e) = r {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn progress(n: usize, what: &str) -> ProgressBar {
    let pb = if std::io::stderr().is_terminal() {
        ProgressBar::new(n as u64)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// Read a .glb, or a .gltf with the external buffers and images it names from beside it; a file larger than
/// `limits.max_bytes` is refused before it is read.
fn read_asset(path: &Path, limits: &LoadOptions) -> Result<Asset> {
    let io_error = |e: std::io::Error| Error::Io(format!("{}: {e}", path.display()));
    let size = std::fs::metadata(path).map_err(io_error)?.len();
    if size > limits.max_bytes as u64 {
        return Err(Error::TooLarge {
            what: "file bytes",
            value: usize::try_from(size).unwrap_or(usize::MAX),
            limit: limits.max_bytes,
            option: "max_bytes (--max-mib)",
        });
    }
    let bytes = std::fs::read(path).map_err(io_error)?;
    let uris = io::external_uris(&bytes);
    if uris.is_empty() {
        return io::load(&bytes, limits);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut files: HashMap<String, Vec<u8>> = uris
        .into_iter()
        .filter_map(|uri| std::fs::read(dir.join(&uri)).ok().map(|data| (uri, data)))
        .collect();
    files.insert(name.clone(), bytes);
    io::load_files(&name, &files, limits)
}

/// The files an eval path names: one file, a folder (recursively), or a dataset folder with a manifest.
fn list_files(path: &Path, split: Option<&str>) -> Result<Vec<PathBuf>> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let manifest = path.join("manifest.jsonl");
    let mut files = Vec::new();
    if manifest.is_file() {
        let text = std::fs::read_to_string(&manifest)?;
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let row: serde_json::Value = serde_json::from_str(line)
                .map_err(|e| Error::Io(format!("{}:{}: {e}", manifest.display(), i + 1)))?;
            if split.is_some_and(|s| row.get("split").and_then(|v| v.as_str()) != Some(s)) {
                continue;
            }
            if let Some(p) = row.get("path").and_then(|v| v.as_str()) {
                files.push(path.join(p));
            }
        }
    } else {
        if split.is_some() {
            return Err(Error::InvalidOption {
                name: "split",
                reason: format!("{} has no manifest.jsonl", path.display()),
            });
        }
        let mut stack = vec![path.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in
                std::fs::read_dir(&d).map_err(|e| Error::Io(format!("{}: {e}", d.display())))?
            {
                let p = e?.path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "glb" || x == "gltf") {
                    files.push(p);
                }
            }
        }
    }
    files.sort();
    Ok(files)
}

fn parse_methods(names: &[String]) -> Result<Vec<Method>> {
    names.iter().map(|m| m.parse()).collect()
}

/// Run `f` over `items` on `threads` threads, results in input order.
fn par_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    pb: &ProgressBar,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                if let Ok(mut slot) = out[i].lock() {
                    *slot = Some(r);
                }
                pb.inc(1);
            });
        }
    });
    out.into_iter()
        .filter_map(|m| m.into_inner().ok().flatten())
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn cmd_eval(
    path: &Path,
    methods: &[String],
    protocol: ProtocolArg,
    split: Option<&str>,
    limit: Option<usize>,
    json: bool,
    out: Option<&Path>,
    threads: Option<usize>,
    reseam: bool,
    variants: &[String],
    model: &ModelArgs,
    seams: &SeamArgs,
) -> Result<()> {
    let methods = parse_methods(methods)?;
    let net = model.load(&methods)?;
    let learned: Vec<Method> = methods.iter().copied().filter(|m| m.is_learned()).collect();
    // other weights for the learned methods: (name, network)
    let mut others = Vec::new();
    for v in variants {
        let Some((name, file)) = v.split_once('=') else {
            return Err(Error::InvalidOption {
                name: "variant",
                reason: format!("{v:?} is not NAME=PATH"),
            });
        };
        if learned.is_empty() {
            return Err(Error::InvalidOption {
                name: "variant",
                reason: "--variant needs a learned method (model, model+rectify) in --method"
                    .into(),
            });
        }
        let (file, steps) = match file.rsplit_once('@') {
            Some((f, k)) => (
                f,
                k.parse::<usize>().map_err(|_| Error::InvalidOption {
                    name: "variant",
                    reason: format!("{v:?}: @{k} is not a number of steps"),
                })?,
            ),
            None => (file, model.steps),
        };
        let sample = dreamuv::flow::SampleOptions {
            steps,
            ..model.sample_options()
        };
        others.push((
            name.to_string(),
            read_weights(Path::new(file), &format!("variant {name}:"))?,
            sample,
        ));
    }
    let protocol = match protocol {
        ProtocolArg::A => Protocol::A,
        ProtocolArg::B => Protocol::B,
    };
    let mut files = list_files(path, split)?;
    if let Some(n) = limit {
        files.truncate(n);
    }
    if files.is_empty() {
        return Err(Error::Io(format!(
            "no .glb/.gltf files under {}",
            path.display()
        )));
    }
    let opts = EvalOptions {
        methods: methods.clone(),
        protocol,
        reseam,
        seams: seams.options(),
        ..Default::default()
    };
    let threads =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pb = progress(files.len(), "eval");
    let t0 = Instant::now();
    let results: Vec<(String, Result<MeshEval>)> = par_map(&files, threads, &pb, |f| {
        let name = f.strip_prefix(path).unwrap_or(f).display().to_string();
        let r = read_asset(f, &LoadOptions::default()).and_then(|a| {
            let mut e =
                eval::evaluate_mesh_with(&a.mesh, &opts, net.as_ref().map(|(n, s)| (n, s)))?;
            for (vname, vnet, sample) in &others {
                let vopts = EvalOptions {
                    methods: learned.clone(),
                    ..opts.clone()
                };
                let mut v = eval::evaluate_mesh_with(&a.mesh, &vopts, Some((vnet, sample)))?;
                v.samples.iter_mut().for_each(|s| s.variant = vname.clone());
                e.samples.extend(v.samples);
            }
            Ok(e)
        });
        (name, r)
    });
    pb.finish_and_clear();
    let mut rows: Vec<(Method, String)> = methods.iter().map(|&m| (m, String::new())).collect();
    for (vname, _, _) in &others {
        rows.extend(learned.iter().map(|&m| (m, vname.clone())));
    }
    let table = eval::summarize_variants(protocol, &rows, &results);
    let secs = t0.elapsed().as_secs_f64();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&table.to_json())
                .map_err(|e| Error::Internal(e.to_string()))?
        );
    } else {
        print!("{}", table.markdown());
        for (f, e) in &table.failed {
            eprintln!("failed: {f}: {e}");
        }
        eprintln!("{} files in {secs:.1} s", files.len());
    }
    if let Some(out) = out {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let mut doc = format!(
            "<!-- generated by `dreamuv {}`; do not edit by hand -->\n\n# Results: protocol {:?}\n\nGenerated by:\n\n```sh\ndreamuv {}\n```\n\n",
            args.join(" "),
            protocol,
            args.join(" ")
        );
        doc += &table.markdown();
        if !table.failed.is_empty() {
            doc += "**Files that failed**\n\n";
            for (f, e) in &table.failed {
                doc += &format!("- `{f}`: {e}\n");
            }
        }
        std::fs::write(out, doc).map_err(|e| Error::Io(format!("{}: {e}", out.display())))?;
    }
    Ok(())
}

fn cmd_unwrap(
    input: &Path,
    output: &Path,
    method: &str,
    target: TargetArg,
    pack: dreamuv::pack::PackOptions,
    png: Option<&Path>,
    model: &ModelArgs,
    samples: usize,
    reseam: bool,
    seams: &SeamArgs,
    limits: &LimitArgs,
) -> Result<()> {
    let asset = read_asset(input, &limits.load())?;
    let method = if method.eq_ignore_ascii_case("auto") {
        let m = Method::default_for(model.weights.is_file());
        if !m.is_learned() {
            eprintln!(
                "note: no weights at {}; using {m} (pass --weights, or train with `dreamuv train`)",
                model.weights.display()
            );
        }
        m
    } else {
        method.parse()?
    };
    let mut opts = UnwrapOptions {
        method,
        ..Default::default()
    };
    if opts.method == Method::Gt {
        return Err(Error::InvalidOption {
            name: "method",
            reason: "gt is the file's own layout; pick a method that unwraps".into(),
        });
    }
    opts.pack = pack;
    opts.reseam = reseam;
    opts.seams = seams.options();
    opts.sample = model.sample_options();
    opts.samples = samples;
    opts.max_charts = limits.max_charts;
    let net = model.load(&[opts.method])?;
    let t0 = Instant::now();
    let out = unwrap::unwrap_mesh_with(
        &asset.mesh,
        &opts,
        net.as_ref().map(|n| &n.0),
        &mut |_, _, _| {},
    )?;
    for w in asset.mesh.warnings.iter().chain(&out.warnings) {
        eprintln!("warning: {w}");
    }
    let target = match target {
        TargetArg::Replace => UvTarget::ReplaceKeepOriginal,
        TargetArg::NextFree => UvTarget::NextFree,
    };
    let glb = io::export_glb(&asset, &out.layout, &ExportOptions { target })?;
    std::fs::write(output, glb).map_err(|e| Error::Io(format!("{}: {e}", output.display())))?;
    let m = dreamuv::metrics::evaluate(
        &asset.mesh.positions,
        &asset.mesh.faces,
        &out.layout.uv,
        &out.layout.faces,
    );
    eprintln!(
        "{} faces, {} charts, {:.0} ms: pack {:.3}, E_conf {:.3}, overlap {:.4}%, flipped {:.4}% -> {}",
        asset.mesh.faces.len(),
        out.charts.len(),
        t0.elapsed().as_secs_f64() * 1e3,
        m.pack,
        m.e_conf,
        m.overlap * 100.0,
        m.flipped * 100.0,
        output.display()
    );
    if let Some(png) = png {
        let bytes = render::render_png(
            &asset.mesh.positions,
            &asset.mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
            &RenderOptions::default(),
        )?;
        std::fs::write(png, bytes).map_err(|e| Error::Io(format!("{}: {e}", png.display())))?;
    }
    Ok(())
}

fn cmd_render(
    input: &Path,
    output: &Path,
    method: Option<&str>,
    uv_set: usize,
    heat: Option<HeatArg>,
    checker: bool,
    size: u32,
    limits: &LimitArgs,
) -> Result<()> {
    let asset = read_asset(input, &limits.load())?;
    let mesh = &asset.mesh;
    let layout = match method {
        Some(m) => {
            unwrap::unwrap_mesh(
                mesh,
                &UnwrapOptions {
                    method: m.parse()?,
                    uv_set,
                    max_charts: limits.max_charts,
                    ..Default::default()
                },
            )?
            .layout
        }
        None => mesh.uv_layout(uv_set)?,
    };
    let heat = heat.map(|h| match h {
        HeatArg::Conformal => Heat::Conformal,
        HeatArg::Isometric => Heat::Isometric,
    });
    let opts = RenderOptions {
        size,
        heat,
        checker,
        ..Default::default()
    };
    let png = render::render_png(
        &mesh.positions,
        &mesh.faces,
        &layout.uv,
        &layout.faces,
        &opts,
    )?;
    std::fs::write(output, png).map_err(|e| Error::Io(format!("{}: {e}", output.display())))?;
    Ok(())
}

fn cmd_bench(paths: &[PathBuf], reps: usize, model: &ModelArgs) -> Result<()> {
    // the model is timed when its weights are there (the shipped default, or --weights)
    let net = if model.weights.is_file() {
        model.load(&[Method::Model])?
    } else {
        None
    };
    let mut methods = vec![
        Method::Lscm,
        Method::LscmAlign,
        Method::Harmonic,
        Method::LscmRectify,
    ];
    if net.is_some() {
        methods.extend(Method::LEARNED);
    }
    let mut files = Vec::new();
    for p in paths {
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
                unwrap::unwrap_mesh_with(&asset.mesh, &opts, net, &mut |_, _, _| {})?;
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
            if method == Method::Lscm {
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

fn cmd_train(
    cfg: TrainConfig,
    out: &Path,
    resume: bool,
    data: &Path,
    threads: Option<usize>,
) -> Result<()> {
    let threads =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut trainer = Trainer::new(cfg, out, resume)?;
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
    let total = cfg.steps + cfg.mitl_steps;
    let pb = if std::io::stderr().is_terminal() {
        ProgressBar::new(total as u64)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_position(trainer.step() as u64);
    let interactive = std::io::stderr().is_terminal();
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
    let args: Vec<String> = std::env::args().skip(1).collect();
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let last_val = std::fs::read_to_string(out.join("log.jsonl"))?
        .lines()
        .rev()
        .find(|l| l.contains("\"val\":{"))
        .unwrap_or("")
        .to_string();
    let meta = HashMap::from([
        (
            "train_command".to_string(),
            format!("dreamuv {}", args.join(" ")),
        ),
        ("git_commit".to_string(), commit),
        ("dataset".to_string(), data.display().to_string()),
        ("steps".to_string(), trainer.step().to_string()),
        (
            "train_config".to_string(),
            serde_json::to_string(&cfg).map_err(|e| Error::Internal(e.to_string()))?,
        ),
        ("last_validation".to_string(), last_val),
    ]);
    let bytes = trainer.export_weights(&meta)?;
    std::fs::write(out.join("model.safetensors"), &bytes)?;
    let sidecar = serde_json::json!({ "config": cfg.model, "metadata": meta });
    std::fs::write(
        out.join("model.json"),
        serde_json::to_string_pretty(&sidecar).map_err(|e| Error::Internal(e.to_string()))?,
    )?;
    eprintln!(
        "wrote {} ({} KiB)",
        out.join("model.safetensors").display(),
        bytes.len() / 1024
    );
    Ok(())
}
