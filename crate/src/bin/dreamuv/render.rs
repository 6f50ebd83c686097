//! `dreamuv render`: draw a layout as PNG ([`dreamuv::render::render_png`]), the file's own UV set or a
//! method's unwrap.

use std::path::PathBuf;

use clap::ValueEnum;
use dreamuv::render::{self, Heat, RenderOptions};
use dreamuv::unwrap::{self, UnwrapOptions};
use dreamuv::{Error, Result};

use crate::args::LimitArgs;
use crate::files::read_asset;

#[derive(Clone, Copy, ValueEnum)]
enum HeatArg {
    /// Conformal distortion s1/s2.
    Conformal,
    /// Isometric distortion.
    Isometric,
}

/// Arguments of `dreamuv render`.
#[derive(clap::Args)]
pub struct RenderArgs {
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
}

impl RenderArgs {
    /// Read the input, lay it out (its UV set or `--method`) and write the PNG.
    pub fn run(self) -> Result<()> {
        let asset = read_asset(&self.input, &self.limits.load())?;
        let mesh = &asset.mesh;
        let layout = match &self.method {
            Some(m) => {
                unwrap::unwrap_mesh(
                    mesh,
                    &UnwrapOptions {
                        method: m.parse()?,
                        uv_set: self.uv_set,
                        max_charts: self.limits.max_charts,
                        ..Default::default()
                    },
                )?
                .layout
            }
            None => mesh.uv_layout(self.uv_set)?,
        };
        let heat = self.heat.map(|h| match h {
            HeatArg::Conformal => Heat::Conformal,
            HeatArg::Isometric => Heat::Isometric,
        });
        let opts = RenderOptions {
            size: self.size,
            heat,
            checker: self.checker,
            ..Default::default()
        };
        let png = render::render_png(
            &mesh.positions,
            &mesh.faces,
            &layout.uv,
            &layout.faces,
            &opts,
        )?;
        let output = &self.output;
        std::fs::write(output, png).map_err(|e| Error::Io(format!("{}: {e}", output.display())))?;
        Ok(())
    }
}
