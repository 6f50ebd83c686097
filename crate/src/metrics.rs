//! The paper's UV quality metrics, exactly as `docs/METRICS.md` defines them (placeholder interface).

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Scores of one layout (a whole mesh, or one chart).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Area-weighted mean conformal distortion s1/s2 over valid faces (ideal 1).
    pub e_conf: f64,
    /// Area-weighted mean isometric distortion max(s1, 1/s2) after area normalisation (ideal 1).
    pub e_iso: f64,
    /// Exact overlap fraction (0 = no overlap).
    pub overlap: f64,
    /// Boundary straightness S_rect (0 = straight).
    pub s_rect: f64,
    /// Number of islands (triangles sharing a UV vertex).
    pub islands: usize,
    /// Packing efficiency: UV area over bounding-box area.
    pub pack: f64,
    /// Fraction of non-degenerate faces flipped against their island's majority.
    pub flipped: f64,
    /// Faces.
    pub faces: usize,
    /// Valid faces.
    pub valid_faces: usize,
    /// Degenerate.
    pub degenerate_uv: usize,
    /// Median.
    pub e_conf_median: f64,
    /// Max.
    pub e_conf_max: f64,
    /// Median.
    pub e_iso_median: f64,
    /// Max.
    pub e_iso_max: f64,
    /// Mirrored islands.
    pub mirrored_islands: usize,
    /// 3D area.
    pub area_3d: f64,
    /// UV area.
    pub area_uv: f64,
}

/// RMSE to artist.
pub fn artist_rmse(_method_uv: &[Vec2], _artist_uv: &[Vec2], _tris: &[[u32; 3]]) -> f64 {
    0.0
}

/// Per-face distortion.
pub fn face_distortion(
    _p: &[Vec3],
    faces: &[[u32; 3]],
    _uv: &[Vec2],
    _uf: &[[u32; 3]],
) -> Vec<[f64; 2]> {
    vec![[1.0, 1.0]; faces.len()]
}

/// Score a layout: `positions`/`faces` in 3D, `uv`/`uv_faces` its UV (one UV face per 3D face).
pub fn evaluate(
    _positions: &[Vec3],
    _faces: &[[u32; 3]],
    _uv: &[Vec2],
    _uv_faces: &[[u32; 3]],
) -> Metrics {
    Metrics::default()
}
