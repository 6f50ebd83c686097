//! Classical flatteners for one chart (placeholder interface).

use glam::{Vec2, Vec3};

use crate::{Error, Result};

/// Least-squares conformal map with free boundary (two pins).
pub fn lscm(_positions: &[Vec3], _tris: &[[u32; 3]]) -> Result<Vec<Vec2>> {
    Err(Error::Internal("classic::lscm is not built yet".into()))
}

/// Fixed-boundary harmonic map: `fixed` vertices keep their UV, the interior is solved.
pub fn harmonic(
    _positions: &[Vec3],
    _tris: &[[u32; 3]],
    _fixed: &[(u32, Vec2)],
) -> Result<Vec<Vec2>> {
    Err(Error::Internal("classic::harmonic is not built yet".into()))
}

/// Rotate `uv` so its minimum-area bounding box is axis-aligned.
pub fn align_to_axes(_uv: &mut [Vec2]) {}

/// Boundary on a circle, interior harmonic.
pub fn harmonic_disk(_positions: &[Vec3], _tris: &[[u32; 3]]) -> Result<Vec<Vec2>> {
    Err(Error::Internal(
        "classic::harmonic_disk is not built yet".into(),
    ))
}

/// Fallback projection.
pub fn planar_projection(positions: &[Vec3], _tris: &[[u32; 3]]) -> Vec<Vec2> {
    positions.iter().map(|p| p.truncate()).collect()
}

/// Scale to 3D area.
pub fn scale_to_area(_uv: &mut [Vec2], _positions: &[Vec3], _tris: &[[u32; 3]]) {}
