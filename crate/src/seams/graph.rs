//! The edge graph the seam model reads: every edge of a face set, its faces, its four "wing" neighbours, and
//! per edge the [`FEATURES`] local and mesh-level features; plus the artists' seams of a layout as labels.
//!
//! | item | what |
//! |---|---|
//! | [`EdgeGraph::new`] | faces → edges (welded vertex pairs), their faces and wing edges |
//! | [`EdgeGraph::features`] | `[edges, FEATURES]` features, row-major (see [`FEATURE_NAMES`]) |
//! | [`EdgeGraph::labels`] | the seams of a layout, per interior edge (the training target) |
//!
//! An edge is *interior* when exactly two faces of the set use it, once in each direction (manifold and
//! consistently oriented); only interior edges are scored or labelled. Seams of a layout follow
//! `docs/METRICS.md`: an interior edge whose two faces do not share both UV vertices.
//!
//! The features are what an artist sees when choosing where to cut: the signed dihedral angle (convex or a
//! concave crease where a seam hides), the edge's length, direction and place in the bounding box, the faces'
//! shapes, the endpoints' curvature and valence, how far the edge continues a crease line (a seam runs in
//! chains), the mesh's mirror plane (artists cut symmetric meshes into halves to mirror them) and mesh-level
//! signals of how much the mesh is cut (its size, its share of sharp edges, where this edge's angle ranks).

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;

use crate::{Mesh, UvLayout};

/// Number of features per edge.
pub const FEATURES: usize = 40;

/// What each feature column is.
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "interior",
    "boundary",
    "non_manifold",
    "dihedral_signed",
    "dihedral_abs",
    "normal_dot",
    "log_length",
    "length_diag",
    "opposite_angle_min",
    "opposite_angle_max",
    "log_area_min",
    "log_area_max",
    "normal_x_abs",
    "normal_y",
    "normal_z_abs",
    "dir_x_abs",
    "dir_y_abs",
    "dir_z_abs",
    "box_x",
    "box_y",
    "box_z",
    "facing_out",
    "symmetry",
    "plane_distance",
    "on_plane",
    "mirror_edge",
    "valence_min",
    "valence_max",
    "boundary_ends",
    "curvature_max",
    "curvature_sum",
    "wing_dihedral_max",
    "wing_dihedral_mean",
    "chain_dihedral_min",
    "chain_dihedral_max",
    "chain_straightness",
    "log_faces",
    "sharp_share",
    "dihedral_rank",
    "material_boundary",
];

/// Edges of a face set with their faces and neighbours.
#[derive(Debug, Clone, Default)]
pub struct EdgeGraph {
    /// The mesh faces (ids into [`Mesh::faces`]) the graph covers; "local face" = index into this.
    pub faces: Vec<u32>,
    /// Per edge, its welded endpoints (smaller id first).
    pub edges: Vec<[u32; 2]>,
    /// Per edge, its local faces: the one using it as `a → b`, then the other (`u32::MAX` where missing).
    pub edge_faces: Vec<[u32; 2]>,
    /// Per edge: exactly two faces, one each way.
    pub interior: Vec<bool>,
    /// Per edge, its wing edges (the other edges of its faces), padded with the edge itself.
    pub nbrs: Vec<[u32; 4]>,
    /// Per local face, its three edges (`face_edges[f][k]` joins corners `k` and `k + 1`).
    pub face_edges: Vec<[u32; 3]>,
    /// Per edge, more than two faces or two faces the same way round.
    pub non_manifold: Vec<bool>,
    /// Per welded vertex `v` up to the graph's highest, where its edges start in
    /// [`EdgeGraph::vertex_edge_list`] (they end where `v + 1`'s start; one entry more than vertices); see
    /// [`EdgeGraph::edges_at`].
    pub vertex_start: Vec<u32>,
    /// The edges of every vertex, vertex by vertex, each vertex's in increasing order.
    pub vertex_edge_list: Vec<u32>,
}

impl EdgeGraph {
    /// The edges of `faces` (mesh face ids). Faces with a repeated corner still join the graph; their
    /// collapsed edge does not.
    pub fn new(mesh: &Mesh, faces: &[u32]) -> EdgeGraph {
        let mut ids: HashMap<(u32, u32), u32> =
            HashMap::with_capacity_and_hasher(faces.len() * 2, Default::default());
        let mut edges = Vec::new();
        // per edge: how many faces use it (counted up to three) and the first two, each with its way
        let mut users: Vec<(u8, [(u32, bool); 2])> = Vec::new();
        let mut face_edges = vec![[u32::MAX; 3]; faces.len()];
        for (l, &f) in faces.iter().enumerate() {
            let t = mesh.faces[f as usize];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    continue;
                }
                let key = (a.min(b), a.max(b));
                let e = *ids.entry(key).or_insert_with(|| {
                    edges.push([key.0, key.1]);
                    users.push((0, [(0, false); 2]));
                    (edges.len() - 1) as u32
                });
                let (count, first) = &mut users[e as usize];
                if (*count as usize) < 2 {
                    first[*count as usize] = (l as u32, a < b);
                }
                *count = (*count + 1).min(3);
                face_edges[l][k] = e;
            }
        }
        let n = edges.len();
        let mut edge_faces = vec![[u32::MAX; 2]; n];
        let mut interior = vec![false; n];
        let mut non_manifold = vec![false; n];
        for e in 0..n {
            let (count, u) = &users[e];
            match (count, u) {
                (1, [(f, _), _]) => edge_faces[e] = [*f, u32::MAX],
                (2, [(f, fwd), (g, gwd)]) => {
                    // the face that uses the edge as a → b (a < b) first
                    edge_faces[e] = if *fwd { [*f, *g] } else { [*g, *f] };
                    interior[e] = fwd != gwd && f != g;
                    non_manifold[e] = !interior[e];
                }
                _ => {
                    edge_faces[e] = [u[0].0, u[1].0];
                    non_manifold[e] = true;
                }
            }
        }
        let mut nbrs = vec![[0u32; 4]; n];
        for (e, slot) in nbrs.iter_mut().enumerate() {
            let mut k = 0;
            for &f in &edge_faces[e] {
                if f == u32::MAX {
                    continue;
                }
                for &o in &face_edges[f as usize] {
                    if o != e as u32 && o != u32::MAX && k < 4 {
                        slot[k] = o;
                        k += 1;
                    }
                }
            }
            for s in slot.iter_mut().skip(k) {
                *s = e as u32;
            }
        }
        // per vertex its edges (bucketed in edge order: each vertex's list increases)
        let top = edges.iter().flatten().max().map_or(0, |&v| v as usize + 1);
        let ends = edges
            .iter()
            .enumerate()
            .flat_map(|(e, &[a, b])| [(a as usize, e as u32), (b as usize, e as u32)]);
        let (vertex_start, vertex_edge_list) = crate::sort::buckets(top, ends);
        EdgeGraph {
            vertex_start,
            vertex_edge_list,
            faces: faces.to_vec(),
            edges,
            edge_faces,
            interior,
            nbrs,
            face_edges,
            non_manifold,
        }
    }

    /// The edges at welded vertex `v`, in increasing order (none for a vertex not in the graph).
    pub fn edges_at(&self, v: u32) -> &[u32] {
        match (
            self.vertex_start.get(v as usize),
            self.vertex_start.get(v as usize + 1),
        ) {
            (Some(&s), Some(&e)) => &self.vertex_edge_list[s as usize..e as usize],
            _ => &[],
        }
    }

    /// Number of edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// No edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The seams of `layout` (one UV face per mesh face): per edge, `Some(true)` for an interior edge whose two
    /// faces do not share both UV vertices, `Some(false)` for one they share, `None` for the other edges.
    pub fn labels(&self, mesh: &Mesh, layout: &UvLayout) -> Vec<Option<bool>> {
        let uv_at = |local: u32, v: u32| -> u32 {
            let f = self.faces[local as usize] as usize;
            let k = mesh.faces[f].iter().position(|&x| x == v).unwrap_or(0);
            layout.faces[f][k]
        };
        (0..self.len())
            .map(|e| {
                if !self.interior[e] {
                    return None;
                }
                let [a, b] = self.edges[e];
                let [f, g] = self.edge_faces[e];
                Some(uv_at(f, a) != uv_at(g, a) || uv_at(f, b) != uv_at(g, b))
            })
            .collect()
    }

    /// The angle (radians) between the file's own vertex normals across edge `e` (the larger of its two
    /// endpoints; 0 for an edge that is not interior): a hard edge of the file's smoothing. Not a feature: on
    /// the dataset the exporter split normals at UV seams too, so it would leak the labels into the input.
    pub fn normal_crease(&self, mesh: &Mesh, e: usize) -> f64 {
        let [f, g] = self.edge_faces[e];
        if !self.interior[e] || mesh.normals.len() != mesh.source.len() {
            return 0.0;
        }
        let normal_at = |l: u32, v: u32| -> Option<DVec3> {
            let mf = self.faces[l as usize] as usize;
            let k = mesh.faces[mf].iter().position(|&x| x == v)?;
            let n = mesh.normals[mesh.corners[mf][k] as usize].as_dvec3();
            (n.length_squared() > 0.0 && n.is_finite()).then(|| n.normalize())
        };
        self.edges[e]
            .iter()
            .filter_map(|&v| {
                Some(
                    normal_at(f, v)?
                        .dot(normal_at(g, v)?)
                        .clamp(-1.0, 1.0)
                        .acos(),
                )
            })
            .fold(0.0, f64::max)
    }

    /// The features of every edge, row-major `[edges, FEATURES]` (see [`FEATURE_NAMES`]); non-finite input
    /// gives zeros, never NaN.
    pub fn features(&self, mesh: &Mesh) -> Vec<f32> {
        let n = self.len();
        let mut out = vec![0f32; n * FEATURES];
        if n == 0 {
            return out;
        }
        let pos = |v: u32| mesh.positions[v as usize].as_dvec3();
        // faces: unit normal, area, centroid
        let nf = self.faces.len();
        let mut normal = vec![DVec3::ZERO; nf];
        let mut area = vec![0f64; nf];
        let mut centroid = vec![DVec3::ZERO; nf];
        for (l, &f) in self.faces.iter().enumerate() {
            let t = mesh.faces[f as usize];
            let [p0, p1, p2] = t.map(pos);
            let c = (p1 - p0).cross(p2 - p0);
            let len = c.length();
            if len > 0.0 && len.is_finite() {
                normal[l] = c / len;
                area[l] = 0.5 * len;
            }
            centroid[l] = (p0 + p1 + p2) / 3.0;
        }
        // the bounding box and scales
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for e in &self.edges {
            for &v in e {
                lo = lo.min(pos(v));
                hi = hi.max(pos(v));
            }
        }
        let ext = (hi - lo).max(DVec3::splat(1e-12));
        let centre = (lo + hi) * 0.5;
        let diag = ext.length().max(1e-12);
        let mean_len = self
            .edges
            .iter()
            .map(|&[a, b]| (pos(a) - pos(b)).length())
            .sum::<f64>()
            / n as f64;
        let mean_len = mean_len.max(1e-12);
        let mean_area = (area.iter().sum::<f64>() / nf.max(1) as f64).max(1e-24);
        // vertices: angle sums; valence and boundary from their edges
        let top = self.vertex_start.len().saturating_sub(1);
        let mut angle_sum = vec![0f64; top];
        // per face with area, its corners' angles (each the angle opposite one of its edges)
        let mut corner_angle = vec![[f64::NAN; 3]; nf];
        for (l, &f) in self.faces.iter().enumerate() {
            let t = mesh.faces[f as usize];
            if area[l] == 0.0 {
                continue;
            }
            for k in 0..3 {
                let (a, b, c) = (pos(t[k]), pos(t[(k + 1) % 3]), pos(t[(k + 2) % 3]));
                corner_angle[l][k] = (b - a).angle_between(c - a);
                angle_sum[t[k] as usize] += corner_angle[l][k];
            }
        }
        let edges_at = |v: u32| self.edges_at(v);
        let valence = |v: u32| edges_at(v).len();
        let boundary_of: Vec<bool> = (0..top as u32)
            .map(|v| edges_at(v).iter().any(|&e| !self.interior[e as usize]))
            .collect();
        let on_boundary = |v: u32| boundary_of[v as usize];
        let curvature_of: Vec<f64> = (0..top as u32)
            .map(|v| {
                let full = if on_boundary(v) {
                    std::f64::consts::PI
                } else {
                    std::f64::consts::TAU
                };
                (full - angle_sum[v as usize]) / std::f64::consts::PI
            })
            .collect();
        let curvature = |v: u32| curvature_of[v as usize];
        // dihedral angles (radians, signed: + convex, - concave)
        let dihedral: Vec<f64> = (0..n)
            .map(|e| {
                let [f, g] = self.edge_faces[e];
                if !self.interior[e] {
                    return 0.0;
                }
                let (nf, ng) = (normal[f as usize], normal[g as usize]);
                if nf == DVec3::ZERO || ng == DVec3::ZERO {
                    return 0.0;
                }
                let angle = nf.dot(ng).clamp(-1.0, 1.0).acos();
                let convex = (centroid[g as usize] - centroid[f as usize]).dot(nf) <= 0.0;
                if convex {
                    angle
                } else {
                    -angle
                }
            })
            .collect();
        // mesh-level: share of sharp interior edges, rank of each edge's angle
        let interior_ids: Vec<usize> = (0..n).filter(|&e| self.interior[e]).collect();
        let sharp_share = if interior_ids.is_empty() {
            0.0
        } else {
            interior_ids
                .iter()
                .filter(|&&e| dihedral[e].abs() > 30f64.to_radians())
                .count() as f64
                / interior_ids.len() as f64
        };
        let mut rank = vec![0f64; n];
        {
            let mut order = interior_ids.clone();
            crate::sort::sort_by(&mut order, |&a, &b| {
                dihedral[a].abs().total_cmp(&dihedral[b].abs())
            });
            let m = order.len().max(2) - 1;
            for (i, &e) in order.iter().enumerate() {
                rank[e] = i as f64 / m as f64;
            }
        }
        let sym = Symmetry::find(mesh, &self.edges, lo, hi);
        // the edges by their ends, for the mirror test (none without a symmetry, which never asks)
        let edge_id: HashMap<(u32, u32), u32> = if sym.score == 0.0 {
            HashMap::default()
        } else {
            (self.edges.iter().enumerate())
                .map(|(e, &[a, b])| ((a, b), e as u32))
                .collect()
        };
        let prim = |l: u32| mesh.face_primitive(self.faces[l as usize] as usize);

        // each edge's unit direction, once; from one end `v`, the direction to its other end
        let unit: Vec<DVec3> = self
            .edges
            .iter()
            .map(|&[x, y]| (pos(y) - pos(x)).normalize_or_zero())
            .collect();
        let toward = |o: u32, v: u32| -> DVec3 {
            let u = unit[o as usize];
            if self.edges[o as usize][0] == v || u == DVec3::ZERO {
                u
            } else {
                -u
            }
        };
        // vertices where many edges meet: their edges' directions in a tree (see `chain` below)
        let fans: HashMap<u32, Directions> = (0..top as u32)
            .filter(|&v| edges_at(v).len() > Directions::MIN_EDGES)
            .map(|v| {
                let dirs = edges_at(v).iter().map(|&o| toward(o, v));
                (v, Directions::new(dirs.collect()))
            })
            .collect();
        let log_faces = (nf as f64).ln() / 10.0;
        // per face, its area's log over the mean's (once: three edges ask)
        let log_area: Vec<f64> = area
            .iter()
            .map(|&a| {
                if a > 0.0 {
                    (a / mean_area).ln().clamp(-6.0, 6.0)
                } else {
                    -6.0
                }
            })
            .collect();
        for e in 0..n {
            let [a, b] = self.edges[e];
            let (pa, pb) = (pos(a), pos(b));
            let d = pb - pa;
            let len = d.length();
            let dir = if len > 0.0 { d / len } else { DVec3::ZERO };
            let mid = (pa + pb) * 0.5;
            let [f, g] = self.edge_faces[e];
            let has = |x: u32| x != u32::MAX;
            let nsum = [f, g]
                .iter()
                .filter(|&&x| has(x))
                .map(|&x| normal[x as usize])
                .sum::<DVec3>();
            let navg = nsum.normalize_or_zero();
            let opposite = |x: u32| -> f64 {
                if !has(x) {
                    return 0.0;
                }
                let t = mesh.faces[self.faces[x as usize] as usize];
                let angle = match t.iter().position(|&v| v != a && v != b) {
                    // the angle is symmetric in its two sides: the corner's, bit for bit
                    Some(k) if area[x as usize] != 0.0 => corner_angle[x as usize][k],
                    k => {
                        let po = pos(k.map_or(a, |k| t[k]));
                        (pa - po).angle_between(pb - po)
                    }
                };
                angle / std::f64::consts::PI
            };
            let (oa, ob) = (opposite(f), opposite(g));
            let la = |x: u32| -> f64 {
                if has(x) {
                    log_area[x as usize]
                } else {
                    -6.0
                }
            };
            let (af, ag) = if has(g) {
                (la(f), la(g))
            } else {
                (la(f), la(f))
            };
            let (mut wing_max, mut wing_sum, mut wing_count) = (0.0f64, 0.0f64, 0usize);
            for &o in self.nbrs[e].iter().filter(|&&o| o as usize != e) {
                let d = dihedral[o as usize].abs();
                wing_max = wing_max.max(d);
                wing_sum += d;
                wing_count += 1;
            }
            let wing_mean = if wing_count == 0 {
                0.0
            } else {
                wing_sum / wing_count as f64
            };
            // the crease line through each endpoint: the other edge there most nearly continuing this one
            // (the first of the most nearly, in the vertex's edge order; where many edges meet, among those
            // the vertex's direction tree finds nearest to `away`, which hold them)
            let chain = |v: u32, away: DVec3| -> (f64, f64) {
                let list = edges_at(v);
                let mut best = (f64::NEG_INFINITY, 0.0);
                let mut consider = |o: u32| {
                    if o as usize == e {
                        return;
                    }
                    let dd = toward(o, v);
                    let straight = dd.dot(away);
                    if straight > best.0 {
                        best = (straight, dihedral[o as usize].abs());
                    }
                };
                match fans.get(&v) {
                    Some(tree) if away != DVec3::ZERO => {
                        for k in tree.candidates(away, list.binary_search(&(e as u32)).ok()) {
                            consider(list[k]);
                        }
                    }
                    _ => list.iter().for_each(|&o| consider(o)),
                }
                if best.0 == f64::NEG_INFINITY {
                    (0.0, 0.0)
                } else {
                    best
                }
            };
            let (sa, da) = chain(a, -dir);
            let (sb, db) = chain(b, dir);
            let (plane_dist, on_plane, mirror) = sym.edge(pa, pb, a, b, &edge_id);
            let material = has(g) && prim(f) != prim(g);
            let row = &mut out[e * FEATURES..(e + 1) * FEATURES];
            let pi = std::f64::consts::PI;
            let v: [f64; FEATURES] = [
                self.interior[e] as u8 as f64,
                (!has(g)) as u8 as f64,
                self.non_manifold[e] as u8 as f64,
                dihedral[e] / pi,
                dihedral[e].abs() / pi,
                if self.interior[e] {
                    normal[f as usize].dot(normal[g as usize])
                } else {
                    1.0
                },
                (len / mean_len).max(1e-6).ln().clamp(-4.0, 4.0),
                len / diag,
                oa.min(ob),
                oa.max(ob),
                af.min(ag),
                af.max(ag),
                navg.x.abs(),
                navg.y,
                navg.z.abs(),
                dir.x.abs(),
                dir.y.abs(),
                dir.z.abs(),
                (mid.x - lo.x) / ext.x,
                (mid.y - lo.y) / ext.y,
                (mid.z - lo.z) / ext.z,
                {
                    let r = mid - centre;
                    let l = r.length();
                    if l > 0.0 {
                        r.dot(navg) / l
                    } else {
                        0.0
                    }
                },
                sym.score,
                plane_dist,
                on_plane as u8 as f64,
                mirror as u8 as f64,
                (valence(a).min(valence(b)) as f64 / 8.0).min(2.0),
                (valence(a).max(valence(b)) as f64 / 8.0).min(2.0),
                (on_boundary(a) as u8 + on_boundary(b) as u8) as f64 / 2.0,
                curvature(a).abs().max(curvature(b).abs()).min(2.0),
                (curvature(a) + curvature(b)).clamp(-2.0, 2.0),
                wing_max / pi,
                wing_mean / pi,
                da.min(db) / pi,
                da.max(db) / pi,
                sa.min(sb),
                log_faces,
                sharp_share,
                rank[e],
                material as u8 as f64,
            ];
            for (o, x) in row.iter_mut().zip(v) {
                *o = if x.is_finite() { x as f32 } else { 0.0 };
            }
        }
        out
    }
}

/// The unit directions of a vertex's edges in a k-d tree, for the edge most nearly continuing another
/// (largest `d · away`, for unit vectors the nearest to `away`) without trying every pair of edges there.
struct Directions {
    /// Per edge of the vertex (in its order), its direction (zero for an edge without length).
    dirs: Vec<DVec3>,
    /// The nonzero directions' positions in tree order: a slice's middle is its node, split on axis
    /// `depth % 3`.
    tree: Vec<u32>,
    /// The positions of the edges without length.
    zero: Vec<usize>,
}

impl Directions {
    /// Vertices with more edges than this get a tree; the others try every edge.
    const MIN_EDGES: usize = 64;

    /// Squared distances this close to the nearest are candidates too: for unit vectors `|d - a|² = 2 -
    /// 2 d · a` up to rounding far below this, so the largest products are all among them.
    const MARGIN: f64 = 1e-9;

    fn new(dirs: Vec<DVec3>) -> Directions {
        let mut tree: Vec<u32> = (0..dirs.len() as u32)
            .filter(|&k| dirs[k as usize] != DVec3::ZERO)
            .collect();
        fn build(t: &mut [u32], dirs: &[DVec3], depth: usize) {
            if t.len() <= 1 {
                return;
            }
            let (axis, mid) = (depth % 3, t.len() / 2);
            crate::sort::sort_by(t, |&a, &b| {
                dirs[a as usize][axis].total_cmp(&dirs[b as usize][axis])
            });
            let (left, right) = t.split_at_mut(mid);
            build(left, dirs, depth + 1);
            build(&mut right[1..], dirs, depth + 1);
        }
        build(&mut tree, &dirs, 0);
        let zero = (0..dirs.len())
            .filter(|&k| dirs[k] == DVec3::ZERO)
            .collect();
        Directions { dirs, tree, zero }
    }

    /// The edges (positions in the vertex's order, increasing) that may continue `away` best: those whose
    /// directions are within [`Directions::MARGIN`] of the nearest to `away` (leaving out `skip`), and every
    /// edge without length.
    fn candidates(&self, away: DVec3, skip: Option<usize>) -> Vec<usize> {
        let skip = skip.map_or(u32::MAX, |k| k as u32);
        let mut nearest = f64::INFINITY;
        self.nearest(&self.tree, 0, away, skip, &mut nearest);
        let reach = nearest + Self::MARGIN;
        let mut out: Vec<usize> = self.zero.clone();
        let mut near = Vec::new();
        self.collect(&self.tree, 0, away, skip, reach, &mut near);
        out.extend(near);
        crate::sort::sort(&mut out);
        out
    }

    /// Branch and bound over `t` (a subtree at `depth`): `best` becomes the smallest squared distance from
    /// `q` to a direction of `t` other than `skip`'s, if smaller.
    fn nearest(&self, t: &[u32], depth: usize, q: DVec3, skip: u32, best: &mut f64) {
        if t.is_empty() {
            return;
        }
        let mid = t.len() / 2;
        let p = self.dirs[t[mid] as usize];
        if t[mid] != skip {
            let d2 = (p - q).length_squared();
            if d2 < *best {
                *best = d2;
            }
        }
        let diff = q[depth % 3] - p[depth % 3];
        let (near, far) = if diff < 0.0 {
            (&t[..mid], &t[mid + 1..])
        } else {
            (&t[mid + 1..], &t[..mid])
        };
        self.nearest(near, depth + 1, q, skip, best);
        if !(diff * diff > *best + Self::MARGIN) {
            self.nearest(far, depth + 1, q, skip, best);
        }
    }

    /// Every position of `t` but `skip` whose direction is within `reach` (squared) of `q`.
    fn collect(
        &self,
        t: &[u32],
        depth: usize,
        q: DVec3,
        skip: u32,
        reach: f64,
        out: &mut Vec<usize>,
    ) {
        if t.is_empty() {
            return;
        }
        let mid = t.len() / 2;
        let p = self.dirs[t[mid] as usize];
        if t[mid] != skip && !((p - q).length_squared() > reach) {
            out.push(t[mid] as usize);
        }
        // the left holds no coordinate above the node's, the right none below: a side is left out only
        // when `q` lies beyond the node's coordinate on the other side by more than `reach`
        let diff = q[depth % 3] - p[depth % 3];
        if !(diff >= 0.0 && diff * diff > reach) {
            self.collect(&t[..mid], depth + 1, q, skip, reach, out);
        }
        if !(diff < 0.0 && diff * diff > reach) {
            self.collect(&t[mid + 1..], depth + 1, q, skip, reach, out);
        }
    }
}

/// The mesh's best mirror plane among the three axis planes through its bounding box's centre.
struct Symmetry {
    /// Share of vertices whose mirror image is a vertex (0 = no symmetry).
    score: f64,
    axis: usize,
    centre: f64,
    extent: f64,
    tol: f64,
    /// Per welded vertex, its mirror partner (`u32::MAX`: none).
    partner: HashMap<u32, u32>,
}

impl Symmetry {
    fn find(mesh: &Mesh, edges: &[[u32; 2]], lo: DVec3, hi: DVec3) -> Symmetry {
        let mut verts: Vec<u32> = edges.iter().flatten().copied().collect();
        crate::sort::sort(&mut verts);
        verts.dedup();
        let diag = (hi - lo).length().max(1e-12);
        let tol = 1e-3 * diag;
        // cells twice the tolerance wide: everything within `tol` of a point is in the 2 × 2 × 2 cells around it
        let size = 2.0 * tol;
        let key = |q: DVec3| -> (i64, i64, i64) {
            let q = (q - lo) / size;
            (q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64)
        };
        let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::default();
        for &v in &verts {
            grid.entry(key(mesh.positions[v as usize].as_dvec3()))
                .or_default()
                .push(v);
        }
        let nearest = |p: DVec3| -> Option<u32> {
            let (x0, y0, z0) = key(p - DVec3::splat(tol));
            let (x1, y1, z1) = key(p + DVec3::splat(tol));
            let mut best: Option<(f64, u32)> = None;
            for cx in x0..=x1 {
                for cy in y0..=y1 {
                    for cz in z0..=z1 {
                        for &v in grid.get(&(cx, cy, cz)).into_iter().flatten() {
                            let d = (mesh.positions[v as usize].as_dvec3() - p).length();
                            if d <= tol && best.is_none_or(|b| d < b.0) {
                                best = Some((d, v));
                            }
                        }
                    }
                }
            }
            best.map(|b| b.1)
        };
        let centre = (lo + hi) * 0.5;
        let mut best = Symmetry {
            score: 0.0,
            axis: 0,
            centre: centre.x,
            extent: (hi - lo).x.max(1e-12),
            tol,
            partner: HashMap::default(),
        };
        for axis in 0..3 {
            let mut partner = HashMap::default();
            for &v in &verts {
                let mut p = mesh.positions[v as usize].as_dvec3();
                p[axis] = 2.0 * centre[axis] - p[axis];
                if let Some(w) = nearest(p) {
                    partner.insert(v, w);
                }
            }
            let score = partner.len() as f64 / verts.len().max(1) as f64;
            if score > best.score {
                best = Symmetry {
                    score,
                    axis,
                    centre: centre[axis],
                    extent: (hi - lo)[axis].max(1e-12),
                    tol,
                    partner,
                };
            }
        }
        best
    }

    /// An edge's distance to the plane (of the axis extent), whether it lies in the plane, whether its mirror
    /// image is an edge.
    fn edge(
        &self,
        pa: DVec3,
        pb: DVec3,
        a: u32,
        b: u32,
        edge_id: &HashMap<(u32, u32), u32>,
    ) -> (f64, bool, bool) {
        if self.score == 0.0 {
            return (1.0, false, false);
        }
        let da = (pa[self.axis] - self.centre).abs();
        let db = (pb[self.axis] - self.centre).abs();
        let dist = (0.5 * (da + db) / (0.5 * self.extent)).min(1.0);
        let on = da <= self.tol && db <= self.tol;
        let mirror = match (self.partner.get(&a), self.partner.get(&b)) {
            (Some(&x), Some(&y)) => edge_id.contains_key(&(x.min(y), x.max(y))),
            _ => false,
        };
        (dist, on, mirror)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};

    fn cube() -> Mesh {
        let (p, t) = crate::classic::testmesh::cube();
        Mesh::from_triangles(&p, &t, None).unwrap()
    }

    /// The direction tree's candidates hold the first edge of largest `d · away` (what trying every edge
    /// finds), for fans in a plane (with repeated directions), cones, spheres and edges without length,
    /// queried with the negated directions themselves (as `chain` does) and at random.
    #[test]
    fn the_direction_tree_finds_what_trying_every_edge_finds() {
        let mut rng = crate::learned::Rng::new(11);
        let unit = |rng: &mut crate::learned::Rng| {
            DVec3::new(
                rng.normal() as f64,
                rng.normal() as f64,
                rng.normal() as f64,
            )
            .normalize_or_zero()
        };
        for case in 0..60 {
            let n = 65 + case * 7;
            let dirs: Vec<DVec3> = (0..n)
                .map(|k| match case % 4 {
                    // a fan in the plane, every direction twice over
                    0 => {
                        let a = std::f64::consts::TAU * (k % (n / 2)) as f64 / (n / 2) as f64;
                        DVec3::new(a.cos(), a.sin(), 0.0)
                    }
                    // a narrow cone: every query is far from all of them
                    1 => (DVec3::Z + 0.1 * unit(&mut rng)).normalize(),
                    2 if k % 9 == 0 => DVec3::ZERO,
                    _ => unit(&mut rng),
                })
                .collect();
            let tree = Directions::new(dirs.clone());
            let first_best =
                |away: DVec3, skip: Option<usize>, ks: &mut dyn Iterator<Item = usize>| {
                    let mut best = (f64::NEG_INFINITY, usize::MAX);
                    for k in ks {
                        if Some(k) != skip && dirs[k].dot(away) > best.0 {
                            best = (dirs[k].dot(away), k);
                        }
                    }
                    best.1
                };
            for k in 0..n {
                let (away, skip) = if k % 2 == 0 {
                    (-dirs[k], Some(k))
                } else {
                    (unit(&mut rng), None)
                };
                if away == DVec3::ZERO {
                    continue;
                }
                let all = first_best(away, skip, &mut (0..n));
                let cand = tree.candidates(away, skip);
                assert!(cand.windows(2).all(|w| w[0] < w[1]), "candidates in order");
                assert_eq!(
                    first_best(away, skip, &mut cand.into_iter()),
                    all,
                    "case {case}, edge {k}"
                );
            }
        }
    }

    #[test]
    fn a_cube_has_18_interior_edges_with_12_convex_right_angles() {
        let m = cube();
        let all: Vec<u32> = (0..12).collect();
        let g = EdgeGraph::new(&m, &all);
        assert_eq!(g.len(), 18);
        assert!(g.interior.iter().all(|&i| i));
        let x = g.features(&m);
        let signed: Vec<f32> = (0..18).map(|e| x[e * FEATURES + 3]).collect();
        assert_eq!(
            signed.iter().filter(|&&d| (d - 0.5).abs() < 1e-5).count(),
            12
        );
        assert_eq!(signed.iter().filter(|&&d| d.abs() < 1e-5).count(), 6);
        // the cube is mirror-symmetric: every cube edge has its mirror image (the diagonals need not)
        assert!(x.chunks(FEATURES).all(|r| r[22] == 1.0));
        assert!(x
            .chunks(FEATURES)
            .filter(|r| (r[3] - 0.5).abs() < 1e-5)
            .all(|r| r[25] == 1.0));
        assert!(x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn labels_are_the_uv_splits() {
        // two triangles sharing the edge 1-2: one layout shares the UVs, the other splits them
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let tris = [[0, 1, 2], [2, 1, 3]];
        let m = Mesh::from_triangles(&p, &tris, None).unwrap();
        let g = EdgeGraph::new(&m, &[0, 1]);
        assert_eq!(g.interior.iter().filter(|&&i| i).count(), 1);
        let joined = UvLayout {
            uv: vec![Vec2::ZERO; 4],
            faces: vec![[0, 1, 2], [2, 1, 3]],
        };
        let split = UvLayout {
            uv: vec![Vec2::ZERO; 6],
            faces: vec![[0, 1, 2], [4, 5, 3]],
        };
        let count = |l: &UvLayout| g.labels(&m, l).iter().filter(|x| **x == Some(true)).count();
        assert_eq!((count(&joined), count(&split)), (0, 1));
        // boundary edges are never labelled
        assert_eq!(
            g.labels(&m, &split).iter().filter(|x| x.is_none()).count(),
            4
        );
    }
}
