//! Charts: the UV islands of a layout, each as a small submesh ready to flatten or score.
//!
//! A [`Chart`] is a connected set of faces of a [`UvLayout`] with its own local vertex numbering (one local
//! vertex per UV vertex, so the chart is cut exactly along the layout's seams), its boundary loops, topology
//! (disk, disk with holes, closed, non-manifold), 3D and UV areas, orientation (mirrored or not), and the map
//! back to mesh faces, UV vertices and welded positions.
//!
//! Two notions of connectivity ([`Connectivity`]): faces sharing a UV *edge* (protocol A charts: every chart is
//! a manifold surface) or sharing a UV *vertex* (the paper's `islands`).
//!
//! A [`Patch`] is a chart's surface checked once, the type every per-chart stage takes (the flatteners of
//! [`crate::classic`], [`crate::post`], [`crate::rectify`], [`crate::features::encode`]):
//!
//! | item | what |
//! |---|---|
//! | [`Chart`], [`from_layout`], [`build_chart`] | the charts of a layout, with their maps back to the mesh |
//! | [`classify`], [`Topology`] | disk, disk with holes, handles, closed, non-manifold |
//! | [`Patch::new`] | every check a flattener needs, once, errors naming the chart ([`Chart::patch`]) |
//! | [`Patch::surface`] | the index and manifold checks only: for checking and repairing layouts ([`Chart::surface`]) |
//! | [`assemble`] | per-chart UVs back into one layout |
//!
//! ```
//! use dreamuv::{charts, Mesh};
//! use glam::{Vec2, Vec3};
//! let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
//! let uv = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
//! let mesh = Mesh::from_triangles(&p, &[[0, 1, 2], [1, 3, 2]], Some(&uv)).unwrap();
//! let layout = mesh.uv_layout(0).unwrap();
//! let cs = charts::from_layout(&mesh, &layout, charts::Connectivity::Edge);
//! assert_eq!(cs.len(), 1);
//! assert_eq!(cs[0].topology, charts::Topology::Disk);
//! ```

use rustc_hash::FxHashMap;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::mesh::{
    boundary_loops, boundary_next, follow_loops, loops_of_uses, repeats_vertex, signed_area_2d,
    tri_area_3d, UnionFind,
};
use crate::{Error, Mesh, Result, UvLayout};

/// Which faces belong to one chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Connectivity {
    /// Faces sharing a UV edge (both UV vertices): manifold pieces, protocol A's charts.
    #[default]
    Edge,
    /// Faces sharing a UV vertex: the paper's islands (may be pinched at a vertex).
    Vertex,
}

/// The shape of a chart as a surface.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Topology {
    /// One boundary loop, Euler characteristic 1: flattens directly.
    Disk,
    /// One outer loop and `holes` inner loops, genus 0.
    DiskWithHoles {
        /// Number of inner boundary loops.
        holes: usize,
    },
    /// Has a boundary but also handles (genus > 0): must be cut before it flattens without overlap.
    Handles {
        /// Number of boundary loops.
        loops: usize,
        /// Genus from the Euler characteristic.
        genus: usize,
    },
    /// No boundary at all (a sphere- or torus-like piece): must be cut before it flattens.
    Closed,
    /// An edge used by more than two faces, or a vertex where boundary loops touch.
    NonManifold(String),
}

/// One chart: a connected submesh of a layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Index of the chart in the list it came from.
    pub id: usize,
    /// Mesh face ids, in increasing order.
    pub faces: Vec<u32>,
    /// Local vertex -> UV vertex of the source layout.
    pub vertex_uv: Vec<u32>,
    /// Local vertex -> welded position id ([`Mesh::positions`]).
    pub vertex_pos: Vec<u32>,
    /// Local vertex positions (model units).
    pub positions: Vec<Vec3>,
    /// Local triangles (same order as `faces`).
    pub triangles: Vec<[u32; 3]>,
    /// The source layout's UV per local vertex.
    pub uv: Vec<Vec2>,
    /// Boundary loops over local vertices (empty when closed or non-manifold).
    pub boundary: Vec<Vec<u32>>,
    /// Disk, disk with holes, closed, ...: with `boundary`, what [`classify`] finds for `triangles`, which
    /// [`Chart::patch`] and [`Chart::surface`] take as they are.
    pub topology: Topology,
    /// V - E + F.
    pub euler: i64,
    /// Total 3D area (model units²).
    pub area_3d: f64,
    /// Sum of |UV area| of the source layout.
    pub area_uv: f64,
    /// Sum of signed UV area: negative when the island is mirrored.
    pub signed_area_uv: f64,
}

impl Chart {
    /// The island is mirrored in the source layout (total signed UV area < 0).
    pub fn mirrored(&self) -> bool {
        self.signed_area_uv < 0.0
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// No triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Disk or disk with holes: a free-boundary flattener (LSCM) applies directly.
    pub fn is_flattenable(&self) -> bool {
        matches!(
            self.topology,
            Topology::Disk | Topology::DiskWithHoles { .. }
        )
    }

    /// Number of faces whose signed UV area disagrees with the chart's majority orientation (by area).
    pub fn flipped_faces(&self) -> usize {
        count_flipped(&self.uv, &self.triangles)
    }

    /// The chart's surface with every check a flattener needs ([`Patch::new`] with the chart's id; a disk's
    /// boundary loops are the chart's own, found with its topology).
    pub fn patch(&self) -> Result<Patch<'_>> {
        if self.is_flattenable() {
            return Patch::classified(
                self.id,
                &self.positions,
                &self.triangles,
                self.boundary.clone(),
            );
        }
        Patch::new(self.id, &self.positions, &self.triangles)
    }

    /// The chart's surface with the index and manifold checks only ([`Patch::surface`] with the chart's id;
    /// the boundary loops are the chart's own where its topology was found).
    pub fn surface(&self) -> Result<Patch<'_>> {
        if matches!(self.topology, Topology::NonManifold(_)) {
            return Patch::surface(self.id, &self.positions, &self.triangles);
        }
        Patch::with_loops(
            self.id,
            &self.positions,
            &self.triangles,
            self.boundary.clone(),
        )
    }
}

/// One chart's surface in chart-local indexing, checked once: what every per-chart stage takes.
///
/// `triangles` index `positions` (model units), counter-clockwise seen from the front. The checks, in this
/// order, each an [`Error::Chart`] naming the chart's `id`:
/// 1. every position is finite ([`Patch::new`] only);
/// 2. every index is in range;
/// 3. the *proper* triangles (those without a repeated vertex; the others have no area and no edges) form a
///    manifold whose boundary loops can be followed ([`boundary_loops`]);
/// 4. ([`Patch::new`] only) there is a proper triangle, a boundary loop, one edge-connected piece (triangles
///    sharing an edge are joined), and a positive, finite 3D area.
///
/// [`Patch::new`] makes all of them: a chart the flatteners take (a disk, or a disk with holes, when its
/// Euler characteristic says so: see [`classify`]). [`Patch::surface`] makes checks 2 and 3: enough to check
/// or repair a layout of a chart that need not flatten (closed, in several pieces, of zero area); a
/// flattener given such a patch makes the remaining checks itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch<'a> {
    id: usize,
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    proper: Vec<[u32; 3]>,
    used: Vec<bool>,
    loops: Vec<Vec<u32>>,
    area_3d: f64,
    /// Checks 1 and 4 passed.
    flattenable: bool,
}

impl<'a> Patch<'a> {
    /// Every check (see the type's docs): a chart the flatteners take.
    pub fn new(id: usize, positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Result<Self> {
        check_finite(id, positions)?;
        let mut patch = Patch::surface(id, positions, triangles)?;
        patch.check_flattenable()?;
        patch.flattenable = true;
        Ok(patch)
    }

    /// The index and manifold checks only (checks 2 and 3 of the type's docs).
    pub fn surface(id: usize, positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Result<Self> {
        let n = positions.len();
        check_indices(id, n, triangles)?;
        let proper: Vec<[u32; 3]> = triangles
            .iter()
            .copied()
            .filter(|t| !repeats_vertex(t))
            .collect();
        let loops = boundary_loops(&proper, n).map_err(|e| Error::chart(id, e))?;
        Ok(Patch::of_proper(id, positions, triangles, proper, loops))
    }

    /// [`Patch::new`] of triangles [`classify`] found to be a disk (or a disk with holes), with the boundary
    /// loops it returned: the same patch, without following the loops again.
    pub(crate) fn classified(
        id: usize,
        positions: &'a [Vec3],
        triangles: &'a [[u32; 3]],
        loops: Vec<Vec<u32>>,
    ) -> Result<Self> {
        check_finite(id, positions)?;
        let mut patch = Patch::with_loops(id, positions, triangles, loops)?;
        patch.check_flattenable()?;
        patch.flattenable = true;
        Ok(patch)
    }

    /// [`Patch::surface`] of triangles [`classify`] found to be manifold (no repeated vertex), with the
    /// boundary loops it returned.
    fn with_loops(
        id: usize,
        positions: &'a [Vec3],
        triangles: &'a [[u32; 3]],
        loops: Vec<Vec<u32>>,
    ) -> Result<Self> {
        check_indices(id, positions.len(), triangles)?;
        debug_assert!(!triangles.iter().any(repeats_vertex));
        Ok(Patch::of_proper(
            id,
            positions,
            triangles,
            triangles.to_vec(),
            loops,
        ))
    }

    /// The patch of `proper` (the triangles without a repeated vertex) and their boundary `loops`.
    fn of_proper(
        id: usize,
        positions: &'a [Vec3],
        triangles: &'a [[u32; 3]],
        proper: Vec<[u32; 3]>,
        loops: Vec<Vec<u32>>,
    ) -> Self {
        let n = positions.len();
        let mut used = vec![false; n];
        for t in &proper {
            for &v in t {
                used[v as usize] = true;
            }
        }
        let area_3d = proper.iter().map(|t| tri_area_3d(positions, t)).sum();
        Patch {
            id,
            positions,
            triangles,
            proper,
            used,
            loops,
            area_3d,
            flattenable: false,
        }
    }

    /// The chart's id, named by every error about it.
    pub fn id(&self) -> usize {
        self.id
    }

    /// Vertex positions (model units).
    pub fn positions(&self) -> &'a [Vec3] {
        self.positions
    }

    /// The triangles as given, repeated-vertex ones included.
    pub fn triangles(&self) -> &'a [[u32; 3]] {
        self.triangles
    }

    /// The triangles without a repeated vertex, in input order: the ones with topology and area.
    pub fn proper(&self) -> &[[u32; 3]] {
        &self.proper
    }

    /// Whether each vertex is used by a proper triangle.
    pub fn used(&self) -> &[bool] {
        &self.used
    }

    /// Boundary loops of the proper triangles (the interior on their left); empty when closed.
    pub fn loops(&self) -> &[Vec<u32>] {
        &self.loops
    }

    /// Total 3D area of the proper triangles (model units²).
    pub fn area_3d(&self) -> f64 {
        self.area_3d
    }

    /// [`Error::Chart`] naming this chart.
    pub(crate) fn err(&self, reason: impl Into<String>) -> Error {
        Error::chart(self.id, reason)
    }

    /// At least one boundary loop.
    pub(crate) fn require_boundary(&self) -> Result<()> {
        if self.loops.is_empty() {
            return Err(self.err("closed surface (no boundary loop)"));
        }
        Ok(())
    }

    /// The input of a boundary step (rectify, straighten): one UV per vertex, finite on the proper
    /// triangles, and a boundary to work on.
    pub(crate) fn require_boundary_uv(&self, uv: &[Vec2]) -> Result<()> {
        let n = self.positions.len();
        if uv.len() != n {
            return Err(self.err(format!("{} UVs for {n} vertices", uv.len())));
        }
        if let Some(&v) = self
            .proper()
            .iter()
            .flatten()
            .find(|&&v| !uv[v as usize].is_finite())
        {
            return Err(self.err(format!("UV of vertex {v} is not finite")));
        }
        self.require_boundary()
    }

    /// Checks 1 and 4 (made by [`Patch::new`]; a patch from [`Patch::surface`] makes them here).
    pub(crate) fn require_flattenable(&self) -> Result<()> {
        if self.flattenable {
            return Ok(());
        }
        check_finite(self.id, self.positions)?;
        self.check_flattenable()
    }

    /// Check 4.
    // `!(x > 0.0)` says "not positive, or NaN".
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn check_flattenable(&self) -> Result<()> {
        if self.proper.is_empty() {
            return Err(self.err("no triangles"));
        }
        self.require_boundary()?;
        // Edge-connectivity over triangles: triangles sharing an undirected edge are joined.
        let good = &self.proper;
        let mut uf = UnionFind::new(good.len());
        crate::mesh::each_edge_use(good, self.positions.len(), |c, first| {
            uf.union(first / 3, c / 3)
        });
        let components = (0..good.len() as u32).filter(|&f| uf.find(f) == f).count();
        if components > 1 {
            return Err(self.err(format!("{components} edge-connected pieces (expected one)")));
        }
        let area = self.area_3d;
        if !(area > 0.0) || !area.is_finite() {
            return Err(self.err("zero 3D area"));
        }
        Ok(())
    }
}

/// Every position finite (check 1 of [`Patch`]).
pub(crate) fn check_finite(id: usize, positions: &[Vec3]) -> Result<()> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(i) => Err(Error::chart(id, format!("position {i} is not finite"))),
        None => Ok(()),
    }
}

/// Every index of `tris` below `n` (check 2 of [`Patch`]).
pub(crate) fn check_indices(id: usize, n: usize, tris: &[[u32; 3]]) -> Result<()> {
    match tris
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
    {
        Some((f, t)) => Err(Error::chart(
            id,
            format!("triangle {f} {t:?} indexes past the {n} vertices"),
        )),
        None => Ok(()),
    }
}

/// Faces whose signed area sign disagrees with the sign of the total signed area (zero-area faces excluded).
pub(crate) fn count_flipped(uv: &[Vec2], tris: &[[u32; 3]]) -> usize {
    let areas: Vec<f64> = tris.iter().map(|t| signed_area_2d(uv, t)).collect();
    let total: f64 = areas.iter().sum();
    areas
        .iter()
        .filter(|&&a| a != 0.0 && (a > 0.0) != (total > 0.0))
        .count()
}

/// Connected components of `faces` (UV-vertex indices) under `conn`: a component id per face, numbered in
/// order of first appearance.
pub fn components(faces: &[[u32; 3]], conn: Connectivity) -> Vec<u32> {
    let mut dsu = UnionFind::new(faces.len());
    match conn {
        Connectivity::Vertex => {
            let mut first: FxHashMap<u32, u32> = FxHashMap::default();
            for (f, t) in faces.iter().enumerate() {
                for &v in t {
                    match first.get(&v) {
                        Some(&g) => dsu.union(g, f as u32),
                        None => {
                            first.insert(v, f as u32);
                        }
                    }
                }
            }
        }
        Connectivity::Edge => {
            let mut first: FxHashMap<(u32, u32), u32> = FxHashMap::default();
            for (f, t) in faces.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    if a == b {
                        continue;
                    }
                    match first.get(&(a.min(b), a.max(b))) {
                        Some(&g) => dsu.union(g, f as u32),
                        None => {
                            first.insert((a.min(b), a.max(b)), f as u32);
                        }
                    }
                }
            }
        }
    }
    let mut ids: FxHashMap<u32, u32> = FxHashMap::default();
    (0..faces.len() as u32)
        .map(|f| {
            let r = dsu.find(f);
            let n = ids.len() as u32;
            *ids.entry(r).or_insert(n)
        })
        .collect()
}

/// Split a layout into charts. Every face lands in exactly one chart; chart ids follow the first face.
pub fn from_layout(mesh: &Mesh, layout: &UvLayout, conn: Connectivity) -> Vec<Chart> {
    let comp = components(&layout.faces, conn);
    let n = comp.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let mut groups: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (f, &c) in comp.iter().enumerate() {
        groups[c as usize].push(f as u32);
    }
    groups
        .into_iter()
        .enumerate()
        .map(|(id, faces)| build_chart(mesh, layout, id, faces))
        .collect()
}

/// Build one chart from a set of mesh faces of `layout`.
pub fn build_chart(mesh: &Mesh, layout: &UvLayout, id: usize, faces: Vec<u32>) -> Chart {
    let (triangles, first) = renumber(faces.iter().map(|&f| layout.faces[f as usize]));
    let corner = |of: &[[u32; 3]], (i, k): (usize, usize)| of[faces[i] as usize][k];
    let vertex_uv: Vec<u32> = first.iter().map(|&c| corner(&layout.faces, c)).collect();
    let vertex_pos: Vec<u32> = first.iter().map(|&c| corner(&mesh.faces, c)).collect();
    let positions: Vec<Vec3> = vertex_pos
        .iter()
        .map(|&p| mesh.positions[p as usize])
        .collect();
    let uv: Vec<Vec2> = vertex_uv.iter().map(|&u| layout.uv[u as usize]).collect();
    let (topology, boundary, euler) = classify(&triangles, positions.len());
    let area_3d = triangles.iter().map(|t| tri_area_3d(&positions, t)).sum();
    let signed: Vec<f64> = triangles.iter().map(|t| signed_area_2d(&uv, t)).collect();
    Chart {
        id,
        faces,
        vertex_uv,
        vertex_pos,
        positions,
        triangles,
        uv,
        boundary,
        topology,
        euler,
        area_3d,
        area_uv: signed.iter().map(|a| a.abs()).sum(),
        signed_area_uv: signed.iter().sum(),
    }
}

/// Chart-local numbering of a face set given by its corners' vertex ids: local ids in order of first
/// appearance. Returns the local triangles and, per local vertex, where it first appears (face position in
/// the input, corner).
fn renumber(faces: impl Iterator<Item = [u32; 3]>) -> (Vec<[u32; 3]>, Vec<(usize, usize)>) {
    let mut local: FxHashMap<u32, u32> = FxHashMap::default();
    let mut first = Vec::new();
    let tris = faces
        .enumerate()
        .map(|(i, t)| {
            let mut lt = [0u32; 3];
            for k in 0..3 {
                lt[k] = *local.entry(t[k]).or_insert_with(|| {
                    first.push((i, k));
                    (first.len() - 1) as u32
                });
            }
            lt
        })
        .collect();
    (tris, first)
}

/// Mesh faces `faces` as their own small mesh over welded positions (not split at UV seams): the positions
/// they use and their triangles indexing them, numbered as [`build_chart`] numbers a chart's vertices.
pub(crate) fn submesh(mesh: &Mesh, faces: &[u32]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (tris, first) = renumber(faces.iter().map(|&f| mesh.faces[f as usize]));
    let positions = first
        .iter()
        .map(|&(i, k)| mesh.positions[mesh.faces[faces[i] as usize][k] as usize])
        .collect();
    (positions, tris)
}

/// Topology of a connected triangle set over `n` vertices: (kind, boundary loops, Euler characteristic).
pub fn classify(tris: &[[u32; 3]], n: usize) -> (Topology, Vec<Vec<u32>>, i64) {
    // a manifold set's edges come with its boundary (linear); any other's come from its sorted edge uses,
    // which then give its boundary (or the error that names its first irregular edge)
    let regular = boundary_next(tris, n);
    let uses = match regular {
        Some(_) => Vec::new(),
        None => crate::mesh::edge_uses(tris.iter().copied()),
    };
    let edges = match &regular {
        Some((_, edges)) => *edges,
        None => uses.chunk_by(|x, y| x.0 == y.0).count(),
    };
    let used = {
        let mut u = vec![false; n];
        tris.iter().flatten().for_each(|&v| u[v as usize] = true);
        u.iter().filter(|&&x| x).count() as i64
    };
    let euler = used - edges as i64 + tris.len() as i64;
    if let Some(t) = tris.iter().find(|t| repeats_vertex(t)) {
        return (
            Topology::NonManifold(format!("triangle {t:?} repeats a vertex")),
            Vec::new(),
            euler,
        );
    }
    let loops = match regular {
        Some((next, _)) => follow_loops(&next),
        None => loops_of_uses(&uses, n),
    };
    match loops {
        Err(e) => (Topology::NonManifold(e), Vec::new(), euler),
        Ok(loops) if loops.is_empty() => (Topology::Closed, loops, euler),
        Ok(loops) => {
            // chi = 2 - 2g - b
            let b = loops.len() as i64;
            let two_g = 2 - b - euler;
            if two_g == 0 {
                let topo = if b == 1 {
                    Topology::Disk
                } else {
                    Topology::DiskWithHoles {
                        holes: b as usize - 1,
                    }
                };
                (topo, loops, euler)
            } else if two_g > 0 && two_g % 2 == 0 {
                (
                    Topology::Handles {
                        loops: b as usize,
                        genus: (two_g / 2) as usize,
                    },
                    loops,
                    euler,
                )
            } else {
                let why = format!("Euler characteristic {euler} with {b} boundary loops (inconsistent orientation)");
                (Topology::NonManifold(why), loops, euler)
            }
        }
    }
}

/// A new layout made of per-chart UVs: chart `c`'s local vertex `v` becomes one UV vertex holding `uvs[c][v]`.
/// Faces not covered by any chart keep UV vertex 0 at the origin (none are, for charts from [`from_layout`]).
pub fn assemble(face_count: usize, charts: &[Chart], uvs: &[Vec<Vec2>]) -> UvLayout {
    let mut out = UvLayout {
        uv: Vec::new(),
        faces: vec![[0; 3]; face_count],
    };
    for (chart, uv) in charts.iter().zip(uvs) {
        let base = out.uv.len() as u32;
        out.uv.extend_from_slice(uv);
        for (t, &f) in chart.triangles.iter().zip(&chart.faces) {
            out.faces[f as usize] = t.map(|v| v + base);
        }
    }
    if out.uv.is_empty() {
        out.uv.push(Vec2::ZERO);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2x1 strip of quads whose UVs are cut between the two quads.
    fn two_islands() -> (Mesh, UvLayout) {
        let p: Vec<Vec3> = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1)]
            .iter()
            .map(|&(x, y)| Vec3::new(x as f32, y as f32, 0.0))
            .collect();
        let mut pos = Vec::new();
        let mut uv = Vec::new();
        let mut faces = Vec::new();
        // left quad: vertices 0,1,4,3 ; right quad: 1,2,5,4 with UV shifted by +10 (a seam along x = 1)
        for (quad, off) in [([0usize, 1, 4, 3], 0.0f32), ([1, 2, 5, 4], 10.0)] {
            let b = pos.len() as u32;
            for &q in &quad {
                pos.push(p[q]);
                uv.push(Vec2::new(p[q].x + off, p[q].y));
            }
            faces.push([b, b + 1, b + 2]);
            faces.push([b, b + 2, b + 3]);
        }
        let m = Mesh::from_triangles(&pos, &faces, Some(&uv)).unwrap();
        let l = m.uv_layout(0).unwrap();
        (m, l)
    }

    #[test]
    fn seams_split_charts_and_each_is_a_disk() {
        let (m, l) = two_islands();
        let cs = from_layout(&m, &l, Connectivity::Edge);
        assert_eq!(cs.len(), 2);
        for c in &cs {
            assert_eq!(c.topology, Topology::Disk);
            assert_eq!(c.euler, 1);
            assert_eq!(c.boundary.len(), 1);
            assert_eq!(c.boundary[0].len(), 4);
            assert!((c.area_3d - 1.0).abs() < 1e-9);
            assert!(!c.mirrored());
        }
        // the seam vertices share a welded position across the two charts
        let shared: Vec<_> = cs[0]
            .vertex_pos
            .iter()
            .filter(|p| cs[1].vertex_pos.contains(p))
            .collect();
        assert_eq!(shared.len(), 2);
    }

    #[test]
    fn vertex_and_edge_connectivity_differ_at_a_pinch() {
        // two triangles touching at one vertex
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ];
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let m = Mesh::from_triangles(&p, &[[0, 1, 2], [0, 3, 4]], Some(&uv)).unwrap();
        let l = m.uv_layout(0).unwrap();
        assert_eq!(components(&l.faces, Connectivity::Edge), vec![0, 1]);
        assert_eq!(components(&l.faces, Connectivity::Vertex), vec![0, 0]);
        let pinched = from_layout(&m, &l, Connectivity::Vertex);
        assert!(matches!(pinched[0].topology, Topology::NonManifold(_)));
    }

    #[test]
    fn closed_and_annulus_and_mirrored() {
        let tet = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]];
        assert_eq!(classify(&tet, 4).0, Topology::Closed);
        let ring: Vec<[u32; 3]> = (0..4u32)
            .flat_map(|i| {
                let j = (i + 1) % 4;
                [[i, j, 4 + j], [i, 4 + j, 4 + i]]
            })
            .collect();
        assert_eq!(classify(&ring, 8).0, Topology::DiskWithHoles { holes: 1 });
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let uv = [Vec2::ZERO, Vec2::Y, Vec2::X]; // reversed winding in UV
        let m = Mesh::from_triangles(&p, &[[0, 1, 2]], Some(&uv)).unwrap();
        let c = &from_layout(&m, &m.uv_layout(0).unwrap(), Connectivity::Edge)[0];
        assert!(c.mirrored());
        assert_eq!(
            c.flipped_faces(),
            0,
            "a wholly mirrored island is not flipped within itself"
        );
    }

    #[test]
    fn patch_checks_name_the_chart_in_order() {
        let reason = |r: Result<Patch>| match r {
            Err(Error::Chart { chart: 7, reason }) => reason,
            other => panic!("{other:?}"),
        };
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::NAN];
        // a non-finite position is reported before a bad index, and only by `new`
        let r = reason(Patch::new(7, &p, &[[0, 1, 9]]));
        assert_eq!(r, "position 4 is not finite");
        let r = reason(Patch::surface(7, &p, &[[0, 1, 9]]));
        assert_eq!(r, "triangle 0 [0, 1, 9] indexes past the 5 vertices");
        let p = &p[..4];
        let tet = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]];
        assert!(reason(Patch::new(7, p, &tet)).starts_with("closed surface"));
        let closed = Patch::surface(7, p, &tet).unwrap();
        assert!(closed.loops().is_empty());
        // the flatteners make the remaining checks of a surface patch, naming the chart
        match crate::classic::lscm(&closed) {
            Err(Error::Chart { chart: 7, reason }) => assert!(reason.starts_with("closed")),
            other => panic!("{other:?}"),
        }
        let r = reason(Patch::new(7, p, &[[0, 1, 2], [1, 0, 3], [0, 1, 3]]));
        assert!(r.contains("non-manifold edge (0, 1)"), "{r}");
        assert_eq!(reason(Patch::new(7, p, &[[0, 0, 1]])), "no triangles");
        let two = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::ONE,
            Vec3::new(0.0, 1.0, 1.0),
        ];
        let r = reason(Patch::new(7, &two, &[[0, 1, 2], [3, 4, 5]]));
        assert_eq!(r, "2 edge-connected pieces (expected one)");
        // a closed tetrahedron and a triangle at one of its corners: one boundary loop, two pieces
        let tetra_and_one = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3], [0, 4, 5]];
        let r = reason(Patch::new(7, &two, &tetra_and_one));
        assert_eq!(r, "2 edge-connected pieces (expected one)");
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert_eq!(reason(Patch::new(7, &line, &[[0, 1, 2]])), "zero 3D area");
        // repeated-vertex triangles are set apart and the rest is checked
        let ok = Patch::new(7, p, &[[0, 1, 2], [2, 2, 3]]).unwrap();
        assert_eq!(
            (ok.id(), ok.proper(), ok.triangles().len()),
            (7, &[[0, 1, 2]][..], 2)
        );
        assert_eq!(ok.used(), &[true, true, true, false]);
        assert_eq!(ok.loops(), &[vec![0, 1, 2]]);
        assert!((ok.area_3d() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn chart_errors_carry_the_chart_id_from_every_stage() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let t = [[0u32, 1, 2]];
        let uv = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let chart = Patch::surface(3, &p, &t).unwrap();
        let id = |e: Error| match e {
            Error::Chart { chart, .. } => chart,
            other => panic!("{other:?}"),
        };
        assert_eq!(id(crate::classic::lscm(&chart).unwrap_err()), 3);
        assert_eq!(id(crate::classic::abf(&chart).unwrap_err()), 3);
        assert_eq!(id(crate::classic::harmonic_disk(&chart).unwrap_err()), 3);
        assert_eq!(
            id(crate::learned::features::encode(&chart, 4).unwrap_err()),
            3
        );
        assert_eq!(id(crate::post::check(&chart, &uv[..2]).unwrap_err()), 3);
        let opts = crate::post::FinalizeOptions::default();
        assert_eq!(
            id(crate::post::finalize(&chart, &mut [Vec2::ZERO; 2], &opts).unwrap_err()),
            3
        );
        let r = crate::rectify::rectify(&chart, &[Vec2::NAN; 3], &Default::default());
        assert_eq!(id(r.unwrap_err()), 3);
    }

    #[test]
    fn assemble_round_trips_the_layout() {
        let (m, l) = two_islands();
        let cs = from_layout(&m, &l, Connectivity::Edge);
        let uvs: Vec<Vec<Vec2>> = cs.iter().map(|c| c.uv.clone()).collect();
        let out = assemble(m.faces.len(), &cs, &uvs);
        for f in 0..m.faces.len() {
            for k in 0..3 {
                assert_eq!(
                    out.uv[out.faces[f][k] as usize],
                    l.uv[l.faces[f][k] as usize]
                );
            }
        }
    }
}
