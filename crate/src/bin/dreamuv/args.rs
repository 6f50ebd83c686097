//! Argument groups several commands share: input limits, seam cutting, and the learned model's weights and
//! sampler.

use std::path::{Path, PathBuf};

use dreamuv::io::LoadOptions;
use dreamuv::learned::SampleOptions;
use dreamuv::seams::SeamOptions;
use dreamuv::unwrap::{Method, UnwrapOptions};
use dreamuv::Model;
use dreamuv::{Error, Result};

/// Caps that protect memory and time; an input over one fails with a message naming the cap.
#[derive(clap::Args, Clone)]
pub struct LimitArgs {
    /// Largest number of triangles read from a file.
    #[arg(long, default_value_t = LoadOptions::default().max_triangles)]
    pub max_triangles: usize,
    /// Largest number of vertices read from a file (as stored, before welding).
    #[arg(long, default_value_t = LoadOptions::default().max_vertices)]
    pub max_vertices: usize,
    /// Largest file (and, separately, all its buffers together), in MiB.
    #[arg(long, default_value_t = LoadOptions::default().max_bytes >> 20)]
    pub max_mib: usize,
    /// Largest number of charts unwrapped.
    #[arg(long, default_value_t = UnwrapOptions::default().max_charts)]
    pub max_charts: usize,
}

impl LimitArgs {
    /// The caps on reading a file.
    pub fn load(&self) -> LoadOptions {
        LoadOptions {
            max_triangles: self.max_triangles,
            max_vertices: self.max_vertices,
            max_bytes: self.max_mib.saturating_mul(1 << 20),
        }
    }
}

/// How new seams are cut (a mesh without UVs, or --reseam).
#[derive(clap::Args, Clone)]
pub struct SeamArgs {
    /// Who places the seams: `learned` (the seam model, crate/weights/seams.safetensors) or `heuristic`.
    #[arg(long = "seams", default_value = "learned")]
    pub mode: dreamuv::seams::SeamMode,
    /// Largest angle (degrees) between a face's normal and its chart's mean normal.
    #[arg(long, default_value_t = SeamOptions::default().max_angle)]
    pub max_angle: f32,
    /// Merge neighbouring charts while the merged chart's LSCM distortion (area-weighted mean E_conf and
    /// E_iso) stays at or below this; 1 turns merging off.
    #[arg(long, default_value_t = SeamOptions::default().merge_distortion)]
    pub merge_distortion: f64,
    /// Learned seams: cut edges whose seam probability reaches this (0: the model's own, chosen on val).
    #[arg(long, default_value_t = SeamOptions::default().threshold)]
    pub seam_threshold: f32,
    /// Learned seams: a chart is kept while its LSCM flattening is valid and its mean E_conf and E_iso stay
    /// at or below this; otherwise it is cut further.
    #[arg(long, default_value_t = SeamOptions::default().max_distortion)]
    pub max_distortion: f64,
    /// Largest chart as a fraction of the mesh's 3D area (0: no cap).
    #[arg(long, default_value_t = SeamOptions::default().max_chart_area)]
    pub max_chart_area: f64,
}

impl SeamArgs {
    /// The seam options these arguments set (the rest at their defaults).
    pub fn options(&self) -> SeamOptions {
        SeamOptions {
            mode: self.mode,
            max_angle: self.max_angle,
            merge_distortion: self.merge_distortion,
            max_chart_area: self.max_chart_area,
            threshold: self.seam_threshold,
            max_distortion: self.max_distortion,
            ..Default::default()
        }
    }
}

/// The learned model's weights and sampler.
#[derive(clap::Args, Clone)]
pub struct ModelArgs {
    /// Weights for --method model (f16 safetensors written by `dreamuv train`).
    #[arg(long, default_value = "crate/weights/default.safetensors")]
    pub weights: PathBuf,
    /// Euler steps of the sampler.
    #[arg(long, default_value_t = SampleOptions::default().steps)]
    pub steps: usize,
    /// Seed of the sampler.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Start-noise scale of the sampler (1 = as trained, 0 = deterministic from the prior); default: 0 for a
    /// prior-conditioned model (extra --samples at 1), 1 for the noise prior.
    #[arg(long)]
    pub temperature: Option<f32>,
}

impl ModelArgs {
    /// The sampler options these arguments set.
    pub fn sample_options(&self) -> SampleOptions {
        SampleOptions {
            steps: self.steps,
            seed: self.seed,
            temperature: self.temperature,
        }
    }

    /// Load the weights when one of `methods` needs them.
    pub fn load(&self, methods: &[Method]) -> Result<Option<(Model, SampleOptions)>> {
        if !methods.iter().any(|m| m.is_learned()) {
            return Ok(None);
        }
        let net = read_weights(&self.weights, "weights")?;
        Ok(Some((net, self.sample_options())))
    }
}

/// A model from a weights file; `what` names it in the error.
pub fn read_weights(path: &Path, what: &str) -> Result<Model> {
    let bytes = std::fs::read(path).map_err(|e| {
        Error::Io(format!(
            "{what} {}: {e} (train with `dreamuv train`, or pass --weights)",
            path.display()
        ))
    })?;
    Model::from_safetensors(&bytes, None)
}
