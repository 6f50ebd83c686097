//! Unwrapping plain indexed arrays, as xatlas offers it: positions and triangle indices in; new UVs, new
//! indices and a vertex map (new vertex → original vertex) out, vertices split along the seams.
//!
//! The entry point for embedders that hold geometry rather than files (a three.js `BufferGeometry`, a
//! glTF-Transform primitive, a game engine's mesh): [`unwrap_arrays`] checks the arrays, joins positions that
//! differ by rounding only ([`snap_colocal`]), unwraps them with the same pipeline as a file
//! ([`crate::unwrap::unwrap_mesh_with`]) and [`split`]s the result. Every other
//! attribute of the caller's mesh follows `vertex_map`.
//!
//! ```
//! use dreamuv::indexed::unwrap_arrays;
//! // a unit quad as two triangles
//! let positions = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
//! let indices = [0, 1, 2, 0, 2, 3];
//! let out = unwrap_arrays(&positions, &indices, &Default::default(), None)?.arrays;
//! assert_eq!(out.indices.len(), 6);
//! assert_eq!(out.uvs.len(), 2 * out.vertex_map.len());
//! # Ok::<(), dreamuv::Error>(())
//! ```

use rustc_hash::FxHashMap as HashMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::learned::Model;
use crate::metrics::{self, Metrics};
use crate::unwrap::{self, UnwrapOptions, Unwrapped};
use crate::{Error, Mesh, Result, UvLayout};

/// What [`unwrap_arrays`] returns: the layout as indexed arrays and the whole unwrap (chart reports, warnings,
/// the layout per face), with the welded mesh it was made on for its scores ([`ArraysUnwrap::metrics`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ArraysUnwrap {
    /// New UVs, indices and vertex map.
    pub arrays: IndexedLayout,
    /// The unwrap itself.
    pub unwrapped: Unwrapped,
    /// The mesh of the arrays (positions joined and welded) that was unwrapped.
    pub mesh: Mesh,
}

impl ArraysUnwrap {
    /// The layout's scores ([`crate::metrics::evaluate`] on the input triangles): made when asked for, since
    /// they take about a twentieth of a large mesh's unwrap.
    pub fn metrics(&self) -> Metrics {
        let layout = &self.unwrapped.layout;
        metrics::evaluate(
            &self.mesh.positions,
            &self.mesh.faces,
            &layout.uv,
            &layout.faces,
        )
    }
}

/// A layout as indexed arrays: what [`split`] returns.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IndexedLayout {
    /// Two floats per new vertex, in `[0,1]`, v up (glTF stores `1 - v`).
    pub uvs: Vec<f32>,
    /// Three new vertex indices per triangle, triangles in the input's order.
    pub indices: Vec<u32>,
    /// For every new vertex, the input vertex it copies (positions, normals and any other attribute).
    pub vertex_map: Vec<u32>,
}

/// Split `mesh`'s source vertices where `layout` gives one vertex several UVs: one new vertex per distinct
/// (source vertex, UV vertex) pair, numbered in order of first use by the faces.
///
/// Errors when `layout` does not have one UV face per mesh face or names a missing or non-finite UV.
pub fn split(mesh: &Mesh, layout: &UvLayout) -> Result<IndexedLayout> {
    if layout.faces.len() != mesh.faces.len() {
        return Err(Error::InvalidOption {
            name: "layout",
            reason: format!(
                "{} UV faces for {} mesh faces",
                layout.faces.len(),
                mesh.faces.len()
            ),
        });
    }
    let mut out = IndexedLayout::default();
    let mut ids: HashMap<(u32, u32), u32> =
        HashMap::with_capacity_and_hasher(mesh.source.len(), Default::default());
    for (f, (corners, uvf)) in mesh.corners.iter().zip(&layout.faces).enumerate() {
        for k in 0..3 {
            let key = (mesh.source[corners[k] as usize].index, uvf[k]);
            let next = out.vertex_map.len() as u32;
            let id = *ids.entry(key).or_insert(next);
            if id == next {
                let uv = layout
                    .uv
                    .get(uvf[k] as usize)
                    .copied()
                    .filter(|p| p.is_finite())
                    .ok_or_else(|| Error::InvalidOption {
                        name: "layout",
                        reason: format!(
                            "face {f} uses UV vertex {}, missing or not finite",
                            uvf[k]
                        ),
                    })?;
                out.vertex_map.push(key.0);
                out.uvs.extend([uv.x, uv.y]);
            }
            out.indices.push(id);
        }
    }
    Ok(out)
}

/// Unwrap a triangle mesh given as arrays: `positions` (three floats per vertex) and `indices` (three per
/// triangle, counter-clockwise seen from the front), with `opts` (new seams are always cut: the arrays carry
/// none) and, for the learned methods, `model`.
///
/// Errors: [`Error::InvalidOption`] naming `positions` or `indices` for lengths that are not multiples of
/// three, an index past the vertices, or a non-finite coordinate; [`Error::NoGeometry`] for no triangle;
/// then whatever [`unwrap::unwrap_mesh_with`] refuses.
pub fn unwrap_arrays(
    positions: &[f32],
    indices: &[u32],
    opts: &UnwrapOptions,
    model: Option<&Model>,
) -> Result<ArraysUnwrap> {
    unwrap_arrays_with(positions, indices, opts, model, &mut unwrap::no_progress)
}

/// [`unwrap_arrays`] with a progress callback ([`unwrap::unwrap_mesh_with`]'s stages; its
/// [`unwrap::Control::Stop`] cancels).
pub fn unwrap_arrays_with(
    positions: &[f32],
    indices: &[u32],
    opts: &UnwrapOptions,
    model: Option<&Model>,
    progress: &mut unwrap::Progress<'_>,
) -> Result<ArraysUnwrap> {
    let bad = |name: &'static str, reason: String| Error::InvalidOption { name, reason };
    if positions.len() % 3 != 0 {
        return Err(bad(
            "positions",
            format!("{} floats: not three per vertex", positions.len()),
        ));
    }
    if indices.len() % 3 != 0 {
        return Err(bad(
            "indices",
            format!("{} indices: not three per triangle", indices.len()),
        ));
    }
    if indices.is_empty() {
        return Err(Error::NoGeometry("no triangles in the indices".into()));
    }
    let n = positions.len() / 3;
    if let Some(i) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(bad(
            "indices",
            format!("index {i} is past the {n} vertices"),
        ));
    }
    if let Some(i) = positions.iter().position(|x| !x.is_finite()) {
        return Err(bad(
            "positions",
            format!("vertex {} has a non-finite coordinate", i / 3),
        ));
    }
    let mesh = joined_mesh(positions, indices)?;
    let opts = UnwrapOptions {
        reseam: true,
        ..opts.clone()
    };
    let unwrapped = unwrap::unwrap_mesh_with(&mesh, &opts, model, progress)?;
    Ok(ArraysUnwrap {
        arrays: split(&mesh, &unwrapped.layout)?,
        unwrapped,
        mesh,
    })
}

/// The mesh of checked arrays, its positions joined by [`snap_colocal`] and welded.
fn joined_mesh(positions: &[f32], indices: &[u32]) -> Result<Mesh> {
    let mut p: Vec<Vec3> = positions.chunks_exact(3).map(Vec3::from_slice).collect();
    snap_colocal(&mut p);
    let t: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Mesh::from_triangles(&p, &t, None)
}

/// Positions closer than this share of the mesh's largest extent are one point ([`snap_colocal`]).
pub const COLOCAL: f32 = 1e-6;

/// Move every position within [`COLOCAL`] × the bounding box's largest side (per coordinate) of an earlier
/// one onto it, so that the welding of [`Mesh::from_triangles`] (bit-identical positions) joins them.
///
/// Geometry built in code rarely repeats a point bit for bit: three.js's `SphereGeometry` puts the seam
/// column's second copy at `sin(2π) ≈ -2.4e-16` and the south pole's vertices on a circle of radius
/// `sin(π) ≈ 1.2e-16`, which left unjoined are a crack from pole to pole and a hole at the pole. xatlas joins
/// such vertices too (within an absolute epsilon); here the tolerance follows the mesh's size. Each position
/// is compared with the earlier ones that stayed themselves (the first of a cluster), in input order,
/// through a grid of cells of the tolerance's size.
pub fn snap_colocal(positions: &mut [Vec3]) {
    let Some((lo, hi)) = positions
        .iter()
        .map(|&p| (p, p))
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    else {
        return;
    };
    let eps = (hi - lo).max_element() * COLOCAL;
    if eps.is_nan() || eps <= 0.0 {
        return;
    }
    let cell = |p: Vec3| ((p - lo) / eps).floor().as_ivec3();
    let mut kept: HashMap<glam::IVec3, Vec<u32>> = HashMap::default();
    for i in 0..positions.len() {
        let p = positions[i];
        let c = cell(p);
        let near = (-1..=1)
            .flat_map(|x| {
                (-1..=1).flat_map(move |y| (-1..=1).map(move |z| glam::IVec3::new(x, y, z)))
            })
            .filter_map(|d| kept.get(&(c + d)))
            .flatten()
            .map(|&k| positions[k as usize])
            .find(|q| (*q - p).abs().max_element() <= eps);
        match near {
            Some(q) => positions[i] = q,
            None => kept.entry(c).or_default().push(i as u32),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_within_the_tolerance_are_joined_and_others_kept() {
        let mut p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(1e-9, -1e-12, 0.0),    // the first, up to rounding
            Vec3::new(2.0, 1.0 + 1e-7, 1.0), // the second, within 1e-6 of the extent 2
            Vec3::new(2.0, 1.0 + 1e-5, 1.0), // 5e-6 of the extent away: another point
            Vec3::new(-0.0, 0.0, 0.0),
        ];
        snap_colocal(&mut p);
        assert_eq!(p[2], p[0]);
        assert_eq!(p[3], p[1]);
        assert_ne!(p[4], p[1]);
        assert_eq!(p[4], Vec3::new(2.0, 1.0 + 1e-5, 1.0));
        assert_eq!(p[5], p[0]);
        // a single point, or all at one point: nothing to do, nothing divided by zero
        let mut one = vec![Vec3::ONE; 3];
        snap_colocal(&mut one);
        assert_eq!(one, vec![Vec3::ONE; 3]);
    }

    #[test]
    fn a_tube_whose_seam_column_misses_itself_by_rounding_is_welded_closed() {
        // a tube of 8 x 4 quads whose last column repeats the first a rounding off (sin(2π) is not 0 in f32):
        // joined, the welding makes it a closed tube (one vertex per column and row)
        let (nu, nv) = (8usize, 4usize);
        let mut positions = Vec::new();
        for j in 0..=nv {
            for i in 0..=nu {
                let a = std::f32::consts::TAU * i as f32 / nu as f32;
                let off = if i == nu { 1e-9 } else { 0.0 };
                positions.extend([a.cos(), a.sin() + off, j as f32]);
            }
        }
        let mut indices = Vec::new();
        let at = |j: usize, i: usize| (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                indices.extend([
                    at(j, i),
                    at(j, i + 1),
                    at(j + 1, i + 1),
                    at(j, i),
                    at(j + 1, i + 1),
                    at(j + 1, i),
                ]);
            }
        }
        let out = unwrap_arrays(&positions, &indices, &Default::default(), None).unwrap();
        let mesh = joined_mesh(&positions, &indices).unwrap();
        assert_eq!(
            mesh.positions.len(),
            nu * (nv + 1),
            "the seam column joined"
        );
        assert_eq!(out.metrics().flipped_faces, 0);
        assert_eq!(out.arrays.indices.len(), indices.len());
    }

    #[test]
    fn a_cube_splits_along_its_seams_and_every_corner_keeps_its_position() {
        let (p, t) = crate::classic::testmesh::cube();
        let positions: Vec<f32> = p.iter().flat_map(|v| v.to_array()).collect();
        let indices: Vec<u32> = t.iter().flatten().copied().collect();
        let unwrap = unwrap_arrays(&positions, &indices, &Default::default(), None).unwrap();
        assert_eq!(unwrap.metrics().flipped_faces, 0);
        let ArraysUnwrap {
            arrays: out,
            unwrapped: full,
            ..
        } = unwrap;
        assert_eq!(out.indices.len(), indices.len());
        assert_eq!(out.uvs.len(), 2 * out.vertex_map.len());
        // a closed cube needs seams: more vertices than the input's 8, fewer than a vertex per corner
        assert!(out.vertex_map.len() > p.len() && out.vertex_map.len() < indices.len());
        for (c, &new) in out.indices.iter().enumerate() {
            assert_eq!(out.vertex_map[new as usize], indices[c], "corner {c}");
            let uv = [out.uvs[2 * new as usize], out.uvs[2 * new as usize + 1]];
            let l = full.layout.uv[full.layout.faces[c / 3][c % 3] as usize];
            assert_eq!(uv, [l.x, l.y]);
            assert!(uv.iter().all(|x| (0.0..=1.0).contains(x)));
        }
    }

    #[test]
    fn bad_arrays_are_named() {
        let opts = UnwrapOptions::default();
        let quad = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0];
        let err = |p: &[f32], i: &[u32]| unwrap_arrays(p, i, &opts, None).unwrap_err().to_string();
        assert!(err(&quad[..8], &[0, 1, 2]).contains("positions"));
        assert!(err(&quad, &[0, 1]).contains("indices"));
        assert!(err(&quad, &[0, 1, 3]).contains("past the 3 vertices"));
        assert!(err(&quad, &[]).contains("no triangles"));
        let mut nan = quad;
        nan[4] = f32::NAN;
        assert!(err(&nan, &[0, 1, 2]).contains("vertex 1"));
    }
}
