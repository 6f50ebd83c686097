//! Seam metrics (protocol B, METRICS.md "Seams and orientation"): which interior edges a layout cuts, and how
//! a method's seams compare with the artist's.
//!
//! - An **edge** is keyed by its two endpoint *positions* ([`EdgeKey`]: the f32 bit patterns of the welded 3D
//!   coordinates, `-0.0` as `0.0`, the two endpoints sorted), not by vertex ids, so layouts read from different
//!   files of the same mesh (another tool's export, which reorders and splits vertices) compare edge by edge.
//! - An edge is **interior** when exactly two faces of the welded mesh use it (faces repeating a vertex have no
//!   well-defined edges and are left out); boundary and non-manifold edges are never seams.
//! - An interior edge is a **seam** when its two faces do not share both UV vertices of the edge. "Share" is
//!   decided on the UV *coordinates* at each endpoint, bit for bit: an exporter that duplicates a vertex with
//!   an identical UV has not cut the texture there, so that is not a seam; any difference (however small),
//!   and a missing or non-finite UV corner, is. For layouts built by [`crate::Mesh::uv_layout`] and by the
//!   unwrap pipeline this is the same as comparing UV vertex indices, except where two islands happen to
//!   meet with bitwise-equal coordinates, which are then not cut.

use std::collections::{HashMap, HashSet};

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::{Mesh, UvLayout};

/// An edge by its two endpoints' coordinates (f32 bit patterns, `-0.0` as `0.0`), the smaller endpoint first.
pub type EdgeKey = [[u32; 3]; 2];

/// The bit pattern of a position with `-0.0` turned into `0.0`, as [`crate::weld_positions`] welds.
pub fn position_key(p: Vec3) -> [u32; 3] {
    [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits())
}

fn uv_key(p: Vec2) -> Option<[u32; 2]> {
    p.is_finite()
        .then(|| [p.x, p.y].map(|c| (c + 0.0).to_bits()))
}

/// The interior edges of a mesh and, for every one, its two (face, corner a, corner b) uses.
type Uses = HashMap<EdgeKey, Vec<(usize, usize, usize)>>;

/// Every edge of every face with distinct, in-range vertices; corners `a`, `b` are the edge's endpoints in
/// [`EdgeKey`] order.
fn edge_uses(positions: &[Vec3], faces: &[[u32; 3]]) -> Uses {
    let mut uses: Uses = HashMap::with_capacity(faces.len() * 2);
    for (f, t) in faces.iter().enumerate() {
        let Some(keys) = t
            .iter()
            .map(|&i| positions.get(i as usize).map(|&p| position_key(p)))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        if keys[0] == keys[1] || keys[1] == keys[2] || keys[0] == keys[2] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            let (a, b) = if keys[a] <= keys[b] { (a, b) } else { (b, a) };
            uses.entry([keys[a], keys[b]]).or_default().push((f, a, b));
        }
    }
    uses.retain(|_, u| u.len() == 2);
    uses
}

/// The interior edges of a welded mesh: those used by exactly two faces.
pub fn interior_edges(mesh: &Mesh) -> HashSet<EdgeKey> {
    edge_uses(&mesh.positions, &mesh.faces)
        .into_keys()
        .collect()
}

/// The seams of `layout` on `mesh` (one UV face per mesh face): the interior edges whose two faces' UV
/// coordinates differ at either endpoint (see the module docs).
pub fn seam_edges(mesh: &Mesh, layout: &UvLayout) -> HashSet<EdgeKey> {
    seams_of(&mesh.positions, &mesh.faces, layout).1
}

/// (interior edges, seams) of a layout.
fn seams_of(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    layout: &UvLayout,
) -> (HashSet<EdgeKey>, HashSet<EdgeKey>) {
    let uses = edge_uses(positions, faces);
    let uv_at = |f: usize, corner: usize| {
        layout
            .faces
            .get(f)
            .and_then(|t| layout.uv.get(t[corner] as usize))
            .and_then(|&p| uv_key(p))
    };
    let mut seams = HashSet::new();
    for (key, u) in &uses {
        let [(f, fa, fb), (g, ga, gb)] = [u[0], u[1]];
        let same = |x: Option<[u32; 2]>, y: Option<[u32; 2]>| x.is_some() && x == y;
        if !(same(uv_at(f, fa), uv_at(g, ga)) && same(uv_at(f, fb), uv_at(g, gb))) {
            seams.insert(*key);
        }
    }
    (uses.into_keys().collect(), seams)
}

/// Precision, recall and F1 of `method` predicted seams of which `both` are the artist's, against `artist`
/// artist seams: an empty set counts 1 for its ratio (METRICS.md); F1 is 0 when both ratios are.
pub fn precision_recall_f1(both: usize, method: usize, artist: usize) -> (f64, f64, f64) {
    let ratio = |n: usize| if n == 0 { 1.0 } else { both as f64 / n as f64 };
    let (p, r) = (ratio(method), ratio(artist));
    let f1 = if p + r > 0.0 {
        2.0 * p * r / (p + r)
    } else {
        0.0
    };
    (p, r, f1)
}

/// How a method's seams and islands compare with the artist's (METRICS.md, protocol B).
///
/// Only edges interior in both meshes count. `precision` is 1 when the method cuts no seam, `recall` 1 when
/// the artist has none; `f1` is their harmonic mean (0 when both are 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeamScores {
    /// |S_method ∩ S_artist| / |S_method| (1 for an empty S_method).
    pub precision: f64,
    /// |S_method ∩ S_artist| / |S_artist| (1 for an empty S_artist).
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
    /// |S_method|: the method's seam edges among the common interior edges.
    pub method_seams: usize,
    /// |S_artist|: the artist's seam edges among the common interior edges.
    pub artist_seams: usize,
    /// Islands of the method's layout ([`super::island_ids`], the definition of [`super::Metrics::islands`]).
    pub islands: usize,
    /// Islands of the artist's layout.
    pub artist_islands: usize,
    /// `islands / artist_islands` (NaN when the artist's layout has no island).
    #[serde(deserialize_with = "super::nan_if_null")]
    pub islands_ratio: f64,
}

/// Score `method_layout` (on `method_mesh`) against `artist_layout` (on `artist_mesh`): seam precision,
/// recall and F1 over the edges interior in both meshes (matched by position, [`EdgeKey`]), and the islands
/// ratio. The two meshes may be different files of the same model.
///
/// ```
/// use dreamuv::metrics::seam_scores;
/// use dreamuv::{glam::{Vec2, Vec3}, Mesh};
/// // Two triangles sharing the edge 0-2 of a unit square.
/// let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
/// let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
/// let mesh = Mesh::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], Some(&uv)).unwrap();
/// let artist = mesh.uv_layout(0).unwrap();
/// let s = seam_scores(&mesh, &artist, &mesh, &artist);
/// assert_eq!((s.precision, s.recall, s.f1, s.artist_seams, s.islands_ratio), (1.0, 1.0, 1.0, 0, 1.0));
/// ```
pub fn seam_scores(
    method_mesh: &Mesh,
    method_layout: &UvLayout,
    artist_mesh: &Mesh,
    artist_layout: &UvLayout,
) -> SeamScores {
    let (mi, ms) = seams_of(&method_mesh.positions, &method_mesh.faces, method_layout);
    let (ai, as_) = seams_of(&artist_mesh.positions, &artist_mesh.faces, artist_layout);
    let ms: HashSet<&EdgeKey> = ms.iter().filter(|e| ai.contains(*e)).collect();
    let as_: HashSet<&EdgeKey> = as_.iter().filter(|e| mi.contains(*e)).collect();
    let (precision, recall, f1) =
        precision_recall_f1(ms.intersection(&as_).count(), ms.len(), as_.len());
    let islands = super::island_ids(&method_layout.uv, &method_layout.faces).1;
    let artist_islands = super::island_ids(&artist_layout.uv, &artist_layout.faces).1;
    SeamScores {
        precision,
        recall,
        f1,
        method_seams: ms.len(),
        artist_seams: as_.len(),
        islands,
        artist_islands,
        islands_ratio: if artist_islands == 0 {
            f64::NAN
        } else {
            islands as f64 / artist_islands as f64
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::UnionFind;

    /// A unit cube: corner `i` at `(i & 1, i >> 1 & 1, i >> 2)`; each side a quad `a b c d`
    /// (counter-clockwise from outside) split along its diagonal `a-c`: 12 triangles, 18 edges, all interior.
    fn cube_mesh() -> Mesh {
        let p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32))
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let f: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        Mesh::from_triangles(&p, &f, None).unwrap()
    }

    fn key(a: u32, b: u32) -> EdgeKey {
        let p = |i: u32| {
            position_key(Vec3::new(
                (i & 1) as f32,
                ((i >> 1) & 1) as f32,
                (i >> 2) as f32,
            ))
        };
        let (a, b) = (p(a), p(b));
        if a <= b {
            [a, b]
        } else {
            [b, a]
        }
    }

    /// The 12 edges of the cube (the sides' rims).
    fn cube_edges() -> HashSet<EdgeKey> {
        let mut e = HashSet::new();
        for a in 0..8u32 {
            for bit in [1, 2, 4] {
                if a & bit == 0 {
                    e.insert(key(a, a | bit));
                }
            }
        }
        e
    }

    /// A layout cut along `cuts`: face corners at one 3D vertex share a UV vertex when their faces are joined
    /// through uncut interior edges around it. Every UV vertex gets distinct coordinates.
    fn cut_layout(mesh: &Mesh, cuts: &HashSet<EdgeKey>) -> UvLayout {
        let n = mesh.faces.len();
        let mut dsu = UnionFind::new(3 * n);
        for (e, u) in edge_uses(&mesh.positions, &mesh.faces) {
            if !cuts.contains(&e) {
                let [(f, fa, fb), (g, ga, gb)] = [u[0], u[1]];
                dsu.union((3 * f + fa) as u32, (3 * g + ga) as u32);
                dsu.union((3 * f + fb) as u32, (3 * g + gb) as u32);
            }
        }
        let mut id = HashMap::new();
        let mut uv = Vec::new();
        let faces = (0..n)
            .map(|f| {
                [0, 1, 2].map(|k| {
                    let r = dsu.find((3 * f + k) as u32);
                    *id.entry(r).or_insert_with(|| {
                        uv.push(Vec2::new(uv.len() as f32, 0.5));
                        (uv.len() - 1) as u32
                    })
                })
            })
            .collect();
        UvLayout { uv, faces }
    }

    #[test]
    fn cube_edges_and_side_seams() {
        let mesh = cube_mesh();
        assert_eq!(interior_edges(&mesh).len(), 18);
        // every side its own island: the 12 cube edges are seams, the 6 diagonals are not
        let sides = cut_layout(&mesh, &cube_edges());
        assert_eq!(seam_edges(&mesh, &sides), cube_edges());
        assert!(!seam_edges(&mesh, &sides).contains(&key(0, 3)));
        // no cut: no seam, one island
        let whole = cut_layout(&mesh, &HashSet::new());
        assert!(seam_edges(&mesh, &whole).is_empty());
        assert_eq!(super::super::island_ids(&whole.uv, &whole.faces).1, 1);
    }

    #[test]
    fn a_layout_against_itself_scores_one() {
        let mesh = cube_mesh();
        let sides = cut_layout(&mesh, &cube_edges());
        let s = seam_scores(&mesh, &sides, &mesh, &sides);
        assert_eq!((s.precision, s.recall, s.f1), (1.0, 1.0, 1.0));
        assert_eq!((s.method_seams, s.artist_seams), (12, 12));
        assert_eq!((s.islands, s.artist_islands, s.islands_ratio), (6, 6, 1.0));
    }

    #[test]
    fn duplicated_vertices_with_equal_uvs_are_not_seams() {
        // every corner of every face its own UV vertex, with the coordinates of the side layout
        let mesh = cube_mesh();
        let sides = cut_layout(&mesh, &cube_edges());
        let split = UvLayout {
            uv: sides
                .faces
                .iter()
                .flatten()
                .map(|&i| sides.uv[i as usize])
                .collect(),
            faces: (0..sides.faces.len() as u32)
                .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
                .collect(),
        };
        assert_eq!(seam_edges(&mesh, &split), cube_edges());
        // a tiny difference is a seam: corner 0 of face 0 (vertex 0 of side z = 0) moves, which cuts that
        // face from its side's other triangle along the diagonal 0-3
        let mut nudged = split.clone();
        nudged.uv[0].x += 1e-3;
        let s = seam_edges(&mesh, &nudged);
        assert_eq!(s.len(), 13);
        assert!(s.contains(&key(0, 3)));
        // a NaN corner is a seam too
        let mut bad = split;
        bad.uv[0] = Vec2::NAN;
        assert_eq!(seam_edges(&mesh, &bad), s);
    }

    #[test]
    fn partial_overlap_has_hand_computed_precision_and_recall() {
        let mesh = cube_mesh();
        let artist = cut_layout(&mesh, &cube_edges()); // 12 seams, 6 islands
                                                       // the method joins sides z = 0 and y = 0 along 0-1 and cuts the diagonals of z = 0, z = 1, x = 0:
                                                       // 11 of the artist's seams plus 3 diagonals
        let mut cuts = cube_edges();
        cuts.remove(&key(0, 1));
        cuts.extend([key(0, 3), key(4, 7), key(0, 6)]);
        let method = cut_layout(&mesh, &cuts);
        assert_eq!(seam_edges(&mesh, &method), cuts);
        let s = seam_scores(&mesh, &method, &mesh, &artist);
        assert_eq!((s.method_seams, s.artist_seams), (14, 12));
        let (p, r) = (11.0 / 14.0, 11.0 / 12.0);
        assert!((s.precision - p).abs() < 1e-12, "{}", s.precision);
        assert!((s.recall - r).abs() < 1e-12, "{}", s.recall);
        assert!((s.f1 - 2.0 * p * r / (p + r)).abs() < 1e-12);
        // islands: z = 0's first triangle alone, its second with y = 0, z = 1 and x = 0 in two, y = 1, x = 1
        assert_eq!((s.islands, s.artist_islands), (8, 6));
        assert!((s.islands_ratio - 8.0 / 6.0).abs() < 1e-12);
        // and the other way round, precision and recall swap
        let t = seam_scores(&mesh, &artist, &mesh, &method);
        assert!((t.precision - r).abs() < 1e-12 && (t.recall - p).abs() < 1e-12);
    }

    #[test]
    fn empty_sets_count_one_and_foreign_edges_are_left_out() {
        let mesh = cube_mesh();
        let whole = cut_layout(&mesh, &HashSet::new());
        let sides = cut_layout(&mesh, &cube_edges());
        let s = seam_scores(&mesh, &whole, &mesh, &sides);
        assert_eq!((s.precision, s.recall, s.f1), (1.0, 0.0, 0.0));
        assert_eq!((s.islands, s.artist_islands), (1, 6));
        assert!((s.islands_ratio - 1.0 / 6.0).abs() < 1e-12);
        let s = seam_scores(&mesh, &whole, &mesh, &whole);
        assert_eq!(
            (s.precision, s.recall, s.f1, s.islands_ratio),
            (1.0, 1.0, 1.0, 1.0)
        );
        // the artist's mesh without side z = 1: its 4 rim edges and its diagonal are boundary or gone
        // there, and drop out of both sets
        let open = Mesh::from_triangles(
            &mesh.positions,
            &[&mesh.faces[..2], &mesh.faces[4..]].concat(),
            None,
        )
        .unwrap();
        assert_eq!(interior_edges(&open).len(), 8 + 5);
        let open_sides = cut_layout(&open, &cube_edges());
        let s = seam_scores(&mesh, &sides, &open, &open_sides);
        assert_eq!((s.method_seams, s.artist_seams, s.f1), (8, 8, 1.0));
        // faces repeating a vertex have no edges; layouts with too few faces cut what they lack
        let mut short = sides.clone();
        short.faces.truncate(10);
        assert!(seam_edges(&mesh, &short).is_superset(&cube_edges()));
    }
}
