//! The mesh and UV-layout types every stage shares, and the geometry helpers they need.
//!
//! - [`Mesh`]: what [`crate::io::load`] produces. Source vertices (as the file stores them, split by UV and
//!   normal) are kept with their link back to the glTF primitive; `positions`/`faces` are the same triangles
//!   over *welded* positions (equal coordinates merged), which recovers the 3D connectivity across UV seams.
//! - [`UvLayout`]: UV vertices plus, for every mesh face, its three UV-vertex indices. A seam is a UV-vertex
//!   split: two faces share a 3D edge but not its UV vertices.
//!
//! Conventions: positions in model units, world space (node transforms applied). UV with **v up** (u right),
//! as artists author them, so a triangle whose UV winding matches its 3D winding has positive signed UV area.
//! glTF stores TEXCOORD with the origin top-left, i.e. `(u, 1 - v)`; [`crate::io`] converts at the boundary.

use glam::{DVec2, DVec3, Vec2, Vec3};
use rustc_hash::FxHashMap as HashMap;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Where a glTF primitive's data went in a [`Mesh`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveInfo {
    /// glTF mesh index.
    pub mesh: usize,
    /// Primitive index within that mesh.
    pub primitive: usize,
    /// The first node of the default scene that instances the mesh (its world transform was applied).
    pub node: Option<usize>,
    /// Material index, if any.
    pub material: Option<usize>,
    /// Range of this primitive's source vertices in [`Mesh::source`].
    pub vertices: std::ops::Range<usize>,
    /// Range of this primitive's faces in [`Mesh::faces`].
    pub faces: std::ops::Range<usize>,
    /// Number of TEXCOORD_n sets the primitive has.
    pub uv_sets: usize,
}

/// One vertex as the file stores it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SourceVertex {
    /// Index into [`Mesh::primitives`].
    pub primitive: u32,
    /// Vertex index within the glTF primitive (its accessor element).
    pub index: u32,
    /// Welded position id (index into [`Mesh::positions`]).
    pub position: u32,
}

/// A triangle mesh with its link back to the source file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Welded 3D positions, world space, model units.
    pub positions: Vec<Vec3>,
    /// Triangles over `positions` (counter-clockwise seen from the front).
    pub faces: Vec<[u32; 3]>,
    /// For every face, its three corners as indices into `source` (same order as `faces`).
    pub corners: Vec<[u32; 3]>,
    /// Source vertices, all primitives concatenated.
    pub source: Vec<SourceVertex>,
    /// Per source vertex unit normal (from the file, or computed from the faces when absent).
    pub normals: Vec<Vec3>,
    /// `uv_sets[k][v]` = TEXCOORD_k of source vertex `v`, v up. NaN where that vertex's primitive lacks set k.
    pub uv_sets: Vec<Vec<Vec2>>,
    /// The primitives that were loaded.
    pub primitives: Vec<PrimitiveInfo>,
    /// What was skipped or repaired while loading (one line each, naming the primitive).
    pub warnings: Vec<String>,
}

impl Mesh {
    /// Build a mesh from plain arrays: one primitive, positions used as-is (they are welded), optional UVs (v up).
    ///
    /// Useful for procedural meshes and tests. Faces must index `positions`; NaN coordinates are rejected.
    pub fn from_triangles(
        positions: &[Vec3],
        faces: &[[u32; 3]],
        uv: Option<&[Vec2]>,
    ) -> Result<Mesh> {
        let n = positions.len();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::Primitive {
                mesh: 0,
                primitive: 0,
                reason: format!("position {i} is not finite"),
            });
        }
        for (f, t) in faces.iter().enumerate() {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(Error::Primitive {
                    mesh: 0,
                    primitive: 0,
                    reason: format!(
                        "face {f} indexes vertex {:?}, but there are {n} vertices",
                        t
                    ),
                });
            }
        }
        if let Some(uv) = uv {
            if uv.len() != n {
                return Err(Error::Primitive {
                    mesh: 0,
                    primitive: 0,
                    reason: format!("{} UVs for {n} vertices", uv.len()),
                });
            }
        }
        let (weld, welded) = weld_positions(positions);
        let mut mesh = Mesh {
            positions: welded,
            faces: faces.iter().map(|t| t.map(|i| weld[i as usize])).collect(),
            corners: faces.to_vec(),
            source: (0..n)
                .map(|i| SourceVertex {
                    primitive: 0,
                    index: i as u32,
                    position: weld[i],
                })
                .collect(),
            normals: Vec::new(),
            uv_sets: uv.map(|u| vec![u.to_vec()]).unwrap_or_default(),
            primitives: vec![PrimitiveInfo {
                mesh: 0,
                primitive: 0,
                node: None,
                material: None,
                vertices: 0..n,
                faces: 0..faces.len(),
                uv_sets: usize::from(uv.is_some()),
            }],
            warnings: Vec::new(),
        };
        mesh.normals = mesh.vertex_normals();
        Ok(mesh)
    }

    /// Area-weighted vertex normals per source vertex, from the faces (unit length, +Y for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for f in &self.faces {
            let [a, b, c] = f.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in f {
                acc[i as usize] += n;
            }
        }
        self.source
            .iter()
            .map(|s| acc[s.position as usize].try_normalize().unwrap_or(Vec3::Y))
            .collect()
    }

    /// The primitive (index into [`Mesh::primitives`]) a face belongs to.
    pub fn face_primitive(&self, face: usize) -> usize {
        self.primitives
            .iter()
            .position(|p| p.faces.contains(&face))
            .unwrap_or(0)
    }

    /// The mesh's own UV set `set` as a layout: source vertices welded on (position, UV), so UV vertices are
    /// split exactly where the file's seams are.
    pub fn uv_layout(&self, set: usize) -> Result<UvLayout> {
        let uvs = match self.uv_sets.get(set) {
            Some(u) => u,
            None => {
                let p = self.primitives.first();
                return Err(Error::MissingUv {
                    mesh: p.map_or(0, |p| p.mesh),
                    primitive: p.map_or(0, |p| p.primitive),
                    set,
                });
            }
        };
        if let Some(p) = self.primitives.iter().find(|p| p.uv_sets <= set) {
            return Err(Error::MissingUv {
                mesh: p.mesh,
                primitive: p.primitive,
                set,
            });
        }
        let mut ids: HashMap<(u32, u32, u32), u32> = HashMap::default();
        let mut uv = Vec::new();
        let mut vertex_of_source = Vec::with_capacity(self.source.len());
        for (v, s) in self.source.iter().enumerate() {
            let t = uvs[v];
            let key = (s.position, t.x.to_bits(), t.y.to_bits());
            let id = *ids.entry(key).or_insert_with(|| {
                uv.push(t);
                (uv.len() - 1) as u32
            });
            vertex_of_source.push(id);
        }
        let faces = self
            .corners
            .iter()
            .map(|c| c.map(|v| vertex_of_source[v as usize]))
            .collect();
        Ok(UvLayout { uv, faces })
    }

    /// Total 3D surface area (model units²).
    pub fn area_3d(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| tri_area_3d(&self.positions, f))
            .sum()
    }
}

/// UV coordinates for every face of a mesh.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct UvLayout {
    /// UV vertices, v up. For a packed layout they lie in `[0,1]²`.
    pub uv: Vec<Vec2>,
    /// Per mesh face, the indices of its three UV vertices (same corner order as [`Mesh::faces`]).
    pub faces: Vec<[u32; 3]>,
}

impl UvLayout {
    /// Signed UV area of face `f` (positive when the UV winding matches the 3D winding).
    pub fn signed_area(&self, f: usize) -> f64 {
        signed_area_2d(&self.uv, &self.faces[f])
    }

    /// Axis-aligned bounding box `(min, max)` of the UV vertices that faces use; `None` without faces.
    pub fn bounds(&self) -> Option<(Vec2, Vec2)> {
        uv_bounds(&self.faces, &self.uv)
    }
}

/// Axis-aligned bounding box `(min, max)` of the UVs that the triangles `tris` use (indices past `uv` are
/// skipped); `None` when they use none.
pub fn uv_bounds(tris: &[[u32; 3]], uv: &[Vec2]) -> Option<(Vec2, Vec2)> {
    let mut it = tris
        .iter()
        .flatten()
        .filter_map(|&i| uv.get(i as usize).copied());
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
}

/// Merge bit-identical positions (after turning -0.0 into 0.0). Returns `(id per input, unique positions)`.
pub fn weld_positions(positions: &[Vec3]) -> (Vec<u32>, Vec<Vec3>) {
    let mut ids: HashMap<[u32; 3], u32> =
        HashMap::with_capacity_and_hasher(positions.len(), Default::default());
    let mut unique = Vec::new();
    let ids_out = positions
        .iter()
        .map(|p| {
            let key = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits());
            *ids.entry(key).or_insert_with(|| {
                unique.push(*p);
                (unique.len() - 1) as u32
            })
        })
        .collect();
    (ids_out, unique)
}

/// Union-find over `0..n` with path halving and union by size: connected components of faces or vertices.
pub(crate) struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    /// The representative of `x`'s set.
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = p;
            x = p;
        }
        x
    }

    /// Join the sets of `a` and `b`.
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }
}

/// Whether a triangle repeats a vertex index (it has no area and no well-defined edges).
pub(crate) fn repeats_vertex(t: &[u32; 3]) -> bool {
    t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
}

/// Area of a 3D triangle given by indices into `p`, in f64.
pub fn tri_area_3d(p: &[Vec3], f: &[u32; 3]) -> f64 {
    let [a, b, c] = f.map(|i| p[i as usize].as_dvec3());
    0.5 * (b - a).cross(c - a).length()
}

/// Signed area of a 2D triangle given by indices into `uv`, in f64 (counter-clockwise positive).
pub fn signed_area_2d(uv: &[Vec2], f: &[u32; 3]) -> f64 {
    let [a, b, c] = f.map(|i| uv[i as usize].as_dvec2());
    0.5 * (b - a).perp_dot(c - a)
}

/// The 3D triangle `(a, b, c)` written in its own orthonormal 2D frame: `a` at the origin, e1 along a->b,
/// e2 = n x e1. Returns the 2D images of b and c (a is at 0). Degenerate triangles give zeros.
pub fn local_frame(a: DVec3, b: DVec3, c: DVec3) -> (DVec2, DVec2) {
    let e1 = b - a;
    let l = e1.length();
    if l <= 0.0 {
        return (DVec2::ZERO, DVec2::ZERO);
    }
    let x = e1 / l;
    let n = e1.cross(c - a);
    let nl = n.length();
    if nl <= 0.0 {
        return (DVec2::new(l, 0.0), DVec2::new((c - a).dot(x), 0.0));
    }
    let y = (n / nl).cross(x);
    (
        DVec2::new(l, 0.0),
        DVec2::new((c - a).dot(x), (c - a).dot(y)),
    )
}

/// One use of an undirected edge by a face: the edge's vertices `[lower, upper]`, the face (as the caller
/// numbers it), and whether the face runs along it from the lower vertex to the upper.
pub(crate) type EdgeUse = ([u32; 2], u32, bool);

/// Every use of an edge by the triangles `tris` (numbered in order), sorted by edge, then face, then
/// direction, so that the uses of one edge are adjacent (`chunk_by` on the edge). A triangle's edge between
/// a repeated vertex and itself is left out.
pub(crate) fn edge_uses(tris: impl IntoIterator<Item = [u32; 3]>) -> Vec<EdgeUse> {
    let tris = tris.into_iter();
    let mut uses = Vec::with_capacity(tris.size_hint().0 * 3);
    for (f, t) in tris.enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                uses.push(([a.min(b), a.max(b)], f as u32, a < b));
            }
        }
    }
    crate::sort::sort(&mut uses);
    uses
}

/// [`edge_uses`] without the sort: each use of an edge by `tris` (the corner `c = 3 f + k`, whose edge runs
/// from `t[k]` to `t[(k + 1) % 3]`; an edge from a vertex to itself is left out) handed to `each` with the
/// first use of the same undirected edge (in corner order; itself for the first), the edges in order of
/// their lower vertex. Linear: the uses are bucketed by their lower vertex, and in a bucket each upper vertex
/// marks the first use it meets. Every vertex below `n`.
pub(crate) fn each_edge_use(tris: &[[u32; 3]], n: usize, mut each: impl FnMut(u32, u32)) {
    let ends = |c: u32| {
        let (t, k) = (tris[c as usize / 3], c as usize % 3);
        let (a, b) = (t[k], t[(k + 1) % 3]);
        (a.min(b), a.max(b))
    };
    let uses = (0..3 * tris.len() as u32).filter_map(|c| {
        let (lo, hi) = ends(c);
        (lo != hi).then_some((lo as usize, c))
    });
    let (start, uses) = crate::sort::buckets(n, uses);
    let mut mark = vec![(u32::MAX, 0u32); n]; // per upper vertex: (lower vertex, first use)
    for lo in 0..n {
        for &c in &uses[start[lo] as usize..start[lo + 1] as usize] {
            let m = &mut mark[ends(c).1 as usize];
            if m.0 != lo as u32 {
                *m = (lo as u32, c);
            }
            each(c, m.1);
        }
    }
}

/// Topology of a triangle set over `n` vertices: the boundary loops, following each face's winding.
///
/// A boundary edge is a directed edge `(a, b)` of some face whose twin `(b, a)` appears in no face and which
/// no other face uses in either direction. Returns the loops (each a vertex cycle, the chart interior on its
/// left), or an error naming the first non-manifold edge (used by more than two faces, or twice in the same
/// direction) or a boundary vertex where several loops touch.
pub fn boundary_loops(tris: &[[u32; 3]], n: usize) -> std::result::Result<Vec<Vec<u32>>, String> {
    if let Some(t) = tris.iter().find(|t| t.iter().any(|&v| v as usize >= n)) {
        return Err(format!("triangle {t:?} indexes past {n} vertices"));
    }
    match boundary_next(tris, n) {
        Some((next, _)) => follow_loops(&next),
        None => loops_of_uses(&edge_uses(tris.iter().copied()), n),
    }
}

/// Per vertex, the next one along its boundary loop (`u32::MAX`: not on the boundary), and the number of
/// edges, for a triangle set whose every edge is used at most once each way and whose boundary vertices
/// each start one boundary edge; `None` otherwise (or for a triangle indexing past `n`). Linear: the uses
/// are bucketed by start and by end vertex, and a use `a → b` is a boundary edge when there is no `b → a`.
pub(crate) fn boundary_next(tris: &[[u32; 3]], n: usize) -> Option<(Vec<u32>, usize)> {
    if tris.iter().flatten().any(|&v| v as usize >= n) {
        return None;
    }
    // the directed uses bucketed by their start and by their end
    let uses = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .filter(|&(a, b)| a != b);
    let (out_at, to) = crate::sort::buckets(n, uses.clone().map(|(a, b)| (a as usize, b)));
    let (in_at, from) = crate::sort::buckets(n, uses.map(|(a, b)| (b as usize, a)));
    // per vertex `a` in turn, the vertices with a use into `a` and those `a` has a use to are marked with
    // `a`: each use is then looked at once, however many faces meet at a vertex
    let (mut into, mut onto) = (vec![u32::MAX; n], vec![u32::MAX; n]);
    let mut next = vec![u32::MAX; n];
    let mut twinned = 0usize;
    for a in 0..n {
        for &x in &from[in_at[a] as usize..in_at[a + 1] as usize] {
            if std::mem::replace(&mut into[x as usize], a as u32) == a as u32 {
                return None; // x -> a twice
            }
        }
        for &b in &to[out_at[a] as usize..out_at[a + 1] as usize] {
            if std::mem::replace(&mut onto[b as usize], a as u32) == a as u32 {
                return None; // a -> b twice
            }
            if into[b as usize] == a as u32 {
                twinned += 1; // b -> a, once
            } else if next[a] != u32::MAX {
                return None; // two boundary edges leave a
            } else {
                next[a] = b;
            }
        }
    }
    Some((next, to.len() - twinned / 2))
}

/// The loops through `next` (per vertex the next boundary vertex, `u32::MAX` off the boundary), each from
/// its lowest vertex, in the order of those.
pub(crate) fn follow_loops(next: &[u32]) -> std::result::Result<Vec<Vec<u32>>, String> {
    const NONE: u32 = u32::MAX;
    let n = next.len();
    let mut seen = vec![false; n];
    let mut loops = Vec::new();
    for s in 0..n as u32 {
        if next[s as usize] == NONE || seen[s as usize] {
            continue;
        }
        let mut lp = vec![s];
        seen[s as usize] = true;
        let mut v = s;
        loop {
            let w = next[v as usize];
            if w == NONE {
                return Err(format!("open boundary at vertex {v}"));
            }
            if w == s {
                break;
            }
            if std::mem::replace(&mut seen[w as usize], true) {
                return Err(format!("boundary vertex {w} is visited twice"));
            }
            lp.push(w);
            v = w;
        }
        loops.push(lp);
    }
    Ok(loops)
}

/// [`boundary_loops`] from the sorted edge uses ([`edge_uses`]) of triangles over `n` vertices: the error it
/// names is the first in edge order.
pub(crate) fn loops_of_uses(
    uses: &[EdgeUse],
    n: usize,
) -> std::result::Result<Vec<Vec<u32>>, String> {
    // per boundary vertex, the next one along its loop (NONE: not on the boundary)
    const NONE: u32 = u32::MAX;
    let mut next = vec![NONE; n];
    for edge in uses.chunk_by(|x, y| x.0 == y.0) {
        let [lo, hi] = edge[0].0;
        let fwd = edge.iter().filter(|u| u.2).count();
        let bwd = edge.len() - fwd;
        if fwd + bwd > 2 || fwd > 1 || bwd > 1 {
            return Err(format!(
                "non-manifold edge ({lo}, {hi}): used {fwd}+{bwd} times"
            ));
        }
        if fwd + bwd == 1 {
            let (a, b) = if fwd == 1 { (lo, hi) } else { (hi, lo) };
            if next[a as usize] != NONE {
                return Err(format!(
                    "non-manifold boundary vertex {a}: several boundary loops touch"
                ));
            }
            next[a as usize] = b;
        }
    }
    follow_loops(&next)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_uses_are_grouped_by_edge_in_face_order() {
        // a quad, then a triangle repeating a vertex
        let uses = edge_uses([[0, 1, 2], [0, 2, 3], [3, 3, 1]]);
        let edges: Vec<[u32; 2]> = uses.iter().map(|u| u.0).collect();
        assert_eq!(
            edges,
            vec![
                [0, 1],
                [0, 2],
                [0, 2],
                [0, 3],
                [1, 2],
                [1, 3],
                [1, 3],
                [2, 3]
            ]
        );
        // the diagonal: face 0 runs 2 -> 0 (down), face 1 runs 0 -> 2 (up)
        assert_eq!(&uses[1..3], &[([0, 2], 0, false), ([0, 2], 1, true)]);
        // the repeated vertex's edge (3, 3) is left out; its other two both join 3 and 1
        assert_eq!(&uses[5..7], &[([1, 3], 2, false), ([1, 3], 2, true)]);
        assert_eq!(uses.chunk_by(|x, y| x.0 == y.0).count(), 6);
    }

    #[test]
    fn boundary_of_a_quad_and_an_annulus() {
        let quad = [[0, 1, 2], [0, 2, 3]];
        assert_eq!(boundary_loops(&quad, 4).unwrap(), vec![vec![0, 1, 2, 3]]);
        // square ring: outer 0..4, inner 4..8
        let ring: Vec<[u32; 3]> = (0..4u32)
            .flat_map(|i| {
                let j = (i + 1) % 4;
                [[i, j, 4 + j], [i, 4 + j, 4 + i]]
            })
            .collect();
        let loops = boundary_loops(&ring, 8).unwrap();
        assert_eq!(loops.len(), 2);
        assert!(
            boundary_loops(&[[0, 1, 2], [0, 1, 3]], 4).is_err(),
            "same-direction edge is non-manifold"
        );
        let closed = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]];
        assert!(boundary_loops(&closed, 4).unwrap().is_empty());
    }

    /// The linear boundary ([`boundary_next`]) agrees with the sorted one wherever it answers, and answers
    /// for every manifold set: random triangle sets over few vertices (so edges repeat, turn and fan out),
    /// grids with holes, triangles repeating a vertex; the edge count is that of the distinct edges.
    #[test]
    fn the_linear_boundary_agrees_with_the_sorted_one() {
        let mut rng = crate::learned::Rng::new(3);
        let mut next = move |m: u32| (rng.next_u64() % m as u64) as u32;
        let (mut answered, mut refused) = (0, 0);
        for case in 0..2000u32 {
            let n = 3 + case % 7;
            let tris: Vec<[u32; 3]> = if case % 2 == 0 {
                (0..1 + case % 6)
                    .map(|_| [next(n), next(n), next(n)])
                    .collect()
            } else {
                // a w×2 strip of quads with some removed: disks, rings, bow ties
                let w = 2 + case % 4;
                let id = |x: u32, y: u32| y * (w + 1) + x;
                let mut t = Vec::new();
                for x in 0..w {
                    for y in 0..2 {
                        if next(4) > 0 {
                            t.push([id(x, y), id(x + 1, y), id(x + 1, y + 1)]);
                            t.push([id(x, y), id(x + 1, y + 1), id(x, y + 1)]);
                        }
                    }
                }
                t
            };
            let n = n.max(tris.iter().flatten().max().map_or(0, |&v| v + 1)) as usize;
            let sorted = loops_of_uses(&edge_uses(tris.iter().copied()), n);
            let distinct = edge_uses(tris.iter().copied())
                .chunk_by(|x, y| x.0 == y.0)
                .count();
            match boundary_next(&tris, n) {
                Some((nx, edges)) => {
                    answered += 1;
                    assert_eq!(follow_loops(&nx), sorted, "{tris:?}");
                    assert_eq!(edges, distinct, "{tris:?}");
                }
                None => {
                    refused += 1;
                    assert!(
                        sorted.is_err(),
                        "{tris:?}: refused, but the sorted boundary is {sorted:?}"
                    );
                }
            }
            assert_eq!(boundary_loops(&tris, n), sorted);
        }
        assert!(
            answered > 500 && refused > 200,
            "{answered} answered, {refused} refused"
        );
    }

    /// A fan of 100,000 triangles around one vertex (a finely cut disk's cap): one boundary loop through every
    /// rim vertex, each use looked at once (a scan of the centre's uses per use would be 10^10 steps).
    #[test]
    fn a_fan_around_one_vertex_is_one_loop() {
        let m = 100_000u32;
        let fan: Vec<[u32; 3]> = (0..m).map(|i| [0, 1 + i, 1 + (i + 1) % m]).collect();
        let (next, edges) = boundary_next(&fan, m as usize + 1).expect("a manifold fan");
        assert_eq!(edges, 2 * m as usize);
        let loops = follow_loops(&next).unwrap();
        assert_eq!(loops.len(), 1);
        assert_eq!(loops[0].len(), m as usize);
        assert!(loops[0].iter().all(|&v| v != 0));
    }

    #[test]
    fn welding_merges_equal_positions_and_signed_zero() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(-0.0, 0.0, 0.0), Vec3::X];
        let (ids, u) = weld_positions(&p);
        assert_eq!(ids, vec![0, 1, 0, 1]);
        assert_eq!(u.len(), 2);
    }

    #[test]
    fn uv_layout_splits_at_seams_only() {
        // Two triangles sharing the edge (1,2) in 3D; source vertices duplicated, UVs equal on one side only.
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::X,
            Vec3::Y,
            Vec3::new(1.0, 1.0, 0.0),
        ];
        let uv = [
            Vec2::ZERO,
            Vec2::X,
            Vec2::Y,
            Vec2::X,
            Vec2::new(5.0, 5.0),
            Vec2::ONE,
        ];
        let m = Mesh::from_triangles(&p, &[[0, 1, 2], [3, 5, 4]], Some(&uv)).unwrap();
        assert_eq!(m.positions.len(), 4);
        let l = m.uv_layout(0).unwrap();
        // vertex 1 and 3 share position and UV -> one UV vertex; 2 and 4 differ in UV -> seam.
        assert_eq!(l.uv.len(), 5);
        assert_eq!(l.faces[0][1], l.faces[1][0]);
        assert_ne!(l.faces[0][2], l.faces[1][2]);
    }

    #[test]
    fn local_frame_preserves_lengths_and_area() {
        let (a, b, c) = (
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(2.0, 2.0, 4.0),
            DVec3::new(1.0, 5.0, 3.0),
        );
        let (b2, c2) = local_frame(a, b, c);
        assert!((b2.length() - (b - a).length()).abs() < 1e-12);
        assert!((c2.length() - (c - a).length()).abs() < 1e-12);
        let area3 = 0.5 * (b - a).cross(c - a).length();
        assert!(
            (0.5 * b2.perp_dot(c2) - area3).abs() < 1e-12,
            "2D area must be positive and equal"
        );
    }
}
