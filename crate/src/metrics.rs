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
