//! `dreamuv unwrap`: unwrap a mesh ([`dreamuv::unwrap::unwrap_mesh_with`]) and write a GLB with the new UVs
//! (and, optionally, the layout as PNG).

use std::path::PathBuf;
use std::time::Instant;

use clap::ValueEnum;
use dreamuv::io::{self, ExportOptions, UvTarget};
use dreamuv::pack::PackOptions;
use dreamuv::render::{self, RenderOptions};
use dreamuv::straighten::StraightenOptions;
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use dreamuv::{Error, Result};

use crate::args::{LimitArgs, ModelArgs, SeamArgs};
use crate::files::read_asset;

#[derive(Clone, Copy, ValueEnum)]
enum TargetArg {
    /// New UVs in TEXCOORD_0, the originals moved up one set.
    Replace,
    /// New UVs in the next free TEXCOORD_n.
    NextFree,
    /// New UVs in TEXCOORD_0, the old TEXCOORD_0 dropped (the other sets and the materials unchanged).
    Overwrite,
}

/// Arguments of `dreamuv unwrap`.
#[derive(clap::Args)]
pub struct UnwrapArgs {
    /// Input .glb or .gltf (external buffers are read from beside it).
    input: PathBuf,
    /// Output .glb.
    #[arg(short, long)]
    output: PathBuf,
    /// Flattening method: lscm, lscm+align, harmonic, abf, lscm+rectify, lscm+rectify+aspect,
    /// lscm+rectify+aspect+proportions, lscm+straighten, model, model+rectify (any of the last two kinds
    /// +aspect, any aligned one +proportions), or auto (lscm+rectify+aspect+proportions, the default).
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
    /// Pack islands by their boxes only (faster; by default they are also placed by their shapes, so small
    /// islands go into the bays of large ones, where that fills the square better).
    #[arg(long)]
    pack_boxes: bool,
    /// Also write the layout as PNG here.
    #[arg(long)]
    png: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    /// Layouts drawn per chart by the model; the flip-free one that packs best is kept.
    #[arg(long, default_value_t = 1)]
    samples: usize,
    /// The smallest chart (triangles) the model flattens; smaller ones get `lscm` with the method's boundary
    /// stage (1: the model flattens every chart).
    #[arg(long, default_value_t = UnwrapOptions::default().model_min_triangles)]
    model_min_triangles: usize,
    /// Ignore the file's seams and cut new ones (a mesh without UVs always gets new seams).
    #[arg(long)]
    reseam: bool,
    #[command(flatten)]
    seams: SeamArgs,
    /// lscm+straighten / model+straighten: boundary probability at and above which an edge is laid straight
    /// (0 = the model's own threshold).
    #[arg(long, default_value_t = 0.0)]
    straighten_threshold: f32,
    /// lscm+straighten / model+straighten: largest mean E_conf a straightened chart may have.
    #[arg(long, default_value_t = 1.5)]
    straighten_max_distortion: f64,
    /// lscm+straighten / model+straighten: solves before a chart keeps its LSCM layout (each drops the least
    /// confident quarter of the runs).
    #[arg(long, default_value_t = 4)]
    straighten_attempts: usize,
    #[command(flatten)]
    limits: LimitArgs,
}

impl UnwrapArgs {
    /// The method `--method` names (`auto`: [`Method::RECOMMENDED`]).
    fn method(&self) -> Result<Method> {
        if !self.method.eq_ignore_ascii_case("auto") {
            return self.method.parse();
        }
        Ok(Method::RECOMMENDED)
    }

    /// Unwrap the input, write the GLB (and PNG), and report the layout's metrics on standard error.
    pub fn run(self) -> Result<()> {
        let asset = read_asset(&self.input, &self.limits.load())?;
        let opts = UnwrapOptions {
            method: self.method()?,
            ..Default::default()
        };
        if opts.method == Method::GT {
            return Err(Error::InvalidOption {
                name: "method",
                reason: "gt is the file's own layout; pick a method that unwraps".into(),
            });
        }
        let opts = UnwrapOptions {
            pack: PackOptions {
                padding: self.padding,
                resolution: self.resolution,
                stack: self.stack,
                shapes: !self.pack_boxes,
                ..Default::default()
            },
            reseam: self.reseam,
            seams: self.seams.options(),
            straighten: StraightenOptions {
                threshold: self.straighten_threshold,
                max_distortion: self.straighten_max_distortion,
                attempts: self.straighten_attempts,
            },
            sample: self.model.sample_options(),
            samples: self.samples,
            model_min_triangles: self.model_min_triangles,
            max_charts: self.limits.max_charts,
            ..opts
        };
        let net = self.model.load(&[opts.method])?;
        let t0 = Instant::now();
        let out = unwrap::unwrap_mesh_with(
            &asset.mesh,
            &opts,
            net.as_ref().map(|n| &n.0),
            &mut unwrap::no_progress,
        )?;
        for w in asset.mesh.warnings.iter().chain(&out.warnings) {
            eprintln!("warning: {w}");
        }
        let target = match self.uv_target {
            TargetArg::Replace => UvTarget::ReplaceKeepOriginal,
            TargetArg::NextFree => UvTarget::NextFree,
            TargetArg::Overwrite => UvTarget::Overwrite,
        };
        let output = &self.output;
        let glb = io::export_glb(&asset, &out.layout, &ExportOptions { target })?;
        std::fs::write(output, glb).map_err(|e| Error::Io(format!("{}: {e}", output.display())))?;
        let m = dreamuv::metrics::evaluate(
            &asset.mesh.positions,
            &asset.mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
        );
        eprintln!(
            "{} faces, {} charts, {:.0} ms: pack {:.3}, E_conf {:.3}, overlap {:.4}%, flipped {:.4}%, mirrored islands {} -> {}",
            asset.mesh.faces.len(),
            out.charts.len(),
            t0.elapsed().as_secs_f64() * 1e3,
            m.pack,
            m.e_conf,
            m.overlap * 100.0,
            m.flipped * 100.0,
            m.mirrored_islands,
            output.display()
        );
        if let Some(png) = &self.png {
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
}
