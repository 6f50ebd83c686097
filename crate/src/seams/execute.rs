//! The executor of the learned seams: per-edge seam probabilities ([`SeamNet`]) → a [`Cut`] whose every chart
//! is a disk that flattens validly, within a distortion bound.
//!
//! 1. **Cut** every interior edge whose probability reaches the threshold (the model's own, chosen on val, or
//!    [`SeamOptions::threshold`]); mesh boundaries, non-manifold and inconsistently oriented edges and (with
//!    [`SeamOptions::materials`]) material boundaries are always cut. Charts are the faces connected across
//!    uncut edges.
//! 2. **Prune** cuts that end inside a chart (a slit to nowhere does not help the flattening): repeatedly
//!    uncut an edge whose endpoint touches no other cut. What is left inside a chart runs from boundary to
//!    boundary: the one cut that opens a cylinder into a strip.
//! 3. **Check** each chart: a disk whose LSCM flattening has no flip and no boundary
//!    crossing and whose area-weighted E_conf and E_iso stay within [`SeamOptions::max_distortion`]. A chart
//!    that is not:
//!    - with holes (a ring around a cylinder): cut the cheapest path (length × (1 − p)) from its outer loop to
//!      each hole, then check again;
//!    - closed with handles, or with a boundary and handles (a smooth torus the model found nothing to cut
//!      on): cut the shortest system of loops that opens it into one disk (a torus: one meridian and one
//!      longitude), kept when that disk passes the check and its longest loop is at most 4 times as long
//!      as its shortest (`MAX_OPENED_ASPECT`); a longer one (a thin ring; a spiralling tube packs
//!      badly as one strip) is cut across its longest loop, at evenly spaced points, along the shortest
//!      path between each point's two copies (a ring around the tube), into pieces about as long as the
//!      tube is around (`PIECE_ASPECT`), kept when every piece passes;
//!    - otherwise the model is unsure there: the heuristic [`super::segment`] cuts that chart's faces (a
//!      closed chart of genus 0, a sphere, always goes there).
//!      (Cutting the chart's edges down to a lower threshold instead was tried: on val it shatters closed
//!      statues into confetti and scores lower.)
//!
//! Tiny charts are kept: the artists' layouts are full of one- and two-triangle islands, and merging them
//! away (tried) costs more recall than it saves islands.
//!
//! | item | what |
//! |---|---|
//! | [`Cut`] | charts (face lists) plus the cuts inside them |
//! | [`cut`] | faces → [`Cut`], by [`SeamOptions::mode`], each side of two-sided parts apart |
//! | [`heuristic`] | the same in heuristic mode (it cannot fail) |
//! | [`learned`] | the executor with a given [`SeamNet`] |
//! | [`cut_layout`] | a [`Cut`] as a [`UvLayout`] split along every cut (UVs zero) |

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use glam::Vec3;

use super::graph::EdgeGraph;
use super::net::SeamNet;
use super::{flat_of, segment, Flat, SeamMode, SeamOptions};
use crate::charts::{classify, Topology};
use crate::mesh::UnionFind;
use crate::{Mesh, Result, UvLayout};

/// Where to cut a face set: charts, and the seams inside them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cut {
    /// Lists of mesh face ids, every face of the set once.
    pub charts: Vec<Vec<u32>>,
    /// Edges (welded vertex pairs, smaller first) cut although faces on both sides are in one chart: a
    /// cylinder's strip seam, or a non-manifold edge inside a chart.
    pub slits: Vec<[u32; 2]>,
}

/// Cut `faces` (mesh face ids) into charts as `opts.mode` says: the [`heuristic`] seams, or the learned seams
/// with the shipped model ([`SeamNet::builtin`]); two-sided parts' back sides apart from their fronts
/// ([`super::sheets`]), each side cut on its own.
pub fn cut(mesh: &Mesh, faces: &[u32], opts: &SeamOptions) -> Result<Cut> {
    match opts.mode {
        SeamMode::Heuristic => Ok(heuristic(mesh, faces, opts)),
        SeamMode::Learned => {
            let net = SeamNet::builtin()?;
            Ok(by_sheet(mesh, faces, |sheet| {
                learned(mesh, sheet, opts, net)
            }))
        }
    }
}

/// The heuristic seams ([`segment`]) of `faces`, each side of two-sided parts cut on its own: [`cut`] in
/// heuristic mode, which cannot fail.
pub fn heuristic(mesh: &Mesh, faces: &[u32], opts: &SeamOptions) -> Cut {
    by_sheet(mesh, faces, |sheet| Cut {
        charts: segment(mesh, sheet, opts),
        slits: Vec::new(),
    })
}

/// `cut_sheet` on every sheet of `faces` ([`super::sheets`]), the results together.
fn by_sheet(mesh: &Mesh, faces: &[u32], cut_sheet: impl Fn(&[u32]) -> Cut) -> Cut {
    let mut out = Cut::default();
    for sheet in super::sheets::sheets(mesh, faces) {
        let c = cut_sheet(&sheet);
        out.charts.extend(c.charts);
        out.slits.extend(c.slits);
    }
    out
}

/// Largest chart (faces) checked with a flattening; larger ones are split by the heuristic.
const MAX_CHECKED_FACES: usize = 20_000;

/// A closed chart opened into one disk ([`Exec::open_to_disk`]) is kept whole only when its longest loop
/// is at most this many times as long as its shortest (a tube's length over its girth): a longer strip (a
/// thin ring, a spiralling tube) packs into a square badly; and a piece cut from it only when its
/// minimum-area rectangle is at most this many times as long as wide.
const MAX_OPENED_ASPECT: f64 = 4.0;

/// An opened chart longer than [`MAX_OPENED_ASPECT`] is cut across into pieces this many times as long as
/// its girth (its shortest loop: around a tube) ([`Exec::split_strip`]), at most [`MAX_PIECES`] of them.
const PIECE_ASPECT: f64 = 1.0;

/// See [`PIECE_ASPECT`].
const MAX_PIECES: usize = 64;

/// The learned executor (see the module docs) with `net`'s probabilities.
pub fn learned(mesh: &Mesh, faces: &[u32], opts: &SeamOptions, net: &SeamNet) -> Cut {
    if faces.is_empty() {
        return Cut::default();
    }
    let graph = EdgeGraph::new(mesh, faces);
    let prob = net.probabilities(&graph, &graph.features(mesh));
    let threshold = if opts.threshold > 0.0 && opts.threshold < 1.0 {
        opts.threshold
    } else {
        net.config().threshold
    };
    execute(mesh, &graph, &prob, threshold, opts)
}

/// The executor on given probabilities (one per edge of `graph`).
pub fn execute(
    mesh: &Mesh,
    graph: &EdgeGraph,
    prob: &[f32],
    threshold: f32,
    opts: &SeamOptions,
) -> Cut {
    let mut x = Exec::new(mesh, graph, prob, opts);
    for e in 0..graph.len() {
        if prob[e] >= threshold {
            x.cut[e] = true;
        }
    }
    x.prune();
    let all: Vec<u32> = (0..graph.faces.len() as u32).collect();
    let mut charts: Vec<Vec<u32>> = Vec::new();
    let mut heuristic: Vec<Vec<u32>> = Vec::new();
    for piece in x.components(&all) {
        x.settle(piece, &mut charts, &mut heuristic);
    }

    // the output: mesh face ids, and the cuts left inside charts
    let mut chart_of = vec![u32::MAX; graph.faces.len()];
    for (c, m) in charts.iter().enumerate() {
        for &l in m {
            chart_of[l as usize] = c as u32;
        }
    }
    // the cut edges with faces on both sides in one chart: interior ones, and non-manifold ones where two of
    // their faces share a chart (a two-sided face pair stays apart); faces left to the heuristic are in no
    // chart yet: its charts bring their own seams
    let mut seen: HashSet<(u32, u32)> = HashSet::default();
    let mut inside: HashSet<u32> = HashSet::default();
    for (l, &c) in chart_of.iter().enumerate() {
        if c == u32::MAX {
            continue;
        }
        for &e in &graph.face_edges[l] {
            if e != u32::MAX && x.cut[e as usize] && !seen.insert((e, c)) {
                inside.insert(e);
            }
        }
    }
    let mut slits: Vec<[u32; 2]> = inside
        .into_iter()
        .map(|e| graph.edges[e as usize])
        .collect();
    crate::sort::sort(&mut slits);
    let mut out: Vec<Vec<u32>> = charts
        .into_iter()
        .map(|m| m.into_iter().map(|l| graph.faces[l as usize]).collect())
        .collect();
    for h in heuristic {
        let global: Vec<u32> = h.iter().map(|&l| graph.faces[l as usize]).collect();
        out.extend(segment(mesh, &global, opts));
    }
    Cut { charts: out, slits }
}

struct Exec<'a> {
    mesh: &'a Mesh,
    g: &'a EdgeGraph,
    prob: &'a [f32],
    opts: &'a SeamOptions,
    /// Per edge: cut (always for edges that are not interior, and for hard edges).
    cut: Vec<bool>,
    /// Per edge: must stay cut.
    hard: Vec<bool>,
    /// Per graph face: its position in the face list [`Exec::patch`] is given (`u32::MAX` between calls).
    local: std::cell::RefCell<Vec<u32>>,
}

/// What [`Exec::open_to_disk`] cut: its longest loop (welded vertices in order) and how many times as long
/// as its shortest that is (a tube's length over its girth).
struct Opened {
    long: Vec<u32>,
    ratio: f64,
    /// The graph edges it cut (uncut before), to undo.
    cut: Vec<u32>,
}

impl<'a> Exec<'a> {
    fn new(mesh: &'a Mesh, g: &'a EdgeGraph, prob: &'a [f32], opts: &'a SeamOptions) -> Self {
        let materials = opts.materials && mesh.primitives.len() > 1;
        let hard: Vec<bool> = (0..g.len())
            .map(|e| {
                let [f, h] = g.edge_faces[e];
                !g.interior[e]
                    || (materials
                        && mesh.face_primitive(g.faces[f as usize] as usize)
                            != mesh.face_primitive(g.faces[h as usize] as usize))
            })
            .collect();
        Exec {
            mesh,
            g,
            prob,
            opts,
            cut: hard.clone(),
            hard,
            local: std::cell::RefCell::new(vec![u32::MAX; g.faces.len()]),
        }
    }

    /// Uncut edges that end at a vertex touching no other cut, until there are none.
    fn prune(&mut self) {
        let mut degree: HashMap<u32, u32> = HashMap::default();
        for e in 0..self.g.len() {
            if self.cut[e] {
                for v in self.g.edges[e] {
                    *degree.entry(v).or_default() += 1;
                }
            }
        }
        let mut queue: Vec<u32> = degree
            .iter()
            .filter(|&(_, &d)| d == 1)
            .map(|(&v, _)| v)
            .collect();
        crate::sort::sort(&mut queue);
        while let Some(v) = queue.pop() {
            if degree.get(&v) != Some(&1) {
                continue;
            }
            let Some(&e) = self.g.edges_at(v).iter().find(|&&e| self.cut[e as usize]) else {
                continue;
            };
            if self.hard[e as usize] {
                continue;
            }
            self.cut[e as usize] = false;
            for w in self.g.edges[e as usize] {
                let d = degree.entry(w).or_default();
                *d -= 1;
                if *d == 1 {
                    queue.push(w);
                }
            }
        }
    }

    /// Faces of `faces` (local ids) connected across uncut edges.
    fn components(&self, faces: &[u32]) -> Vec<Vec<u32>> {
        let inside: HashSet<u32> = faces.iter().copied().collect();
        let mut seen: HashSet<u32> = HashSet::default();
        let mut out = Vec::new();
        for &s in faces {
            if !seen.insert(s) {
                continue;
            }
            let mut stack = vec![s];
            let mut part = Vec::new();
            while let Some(f) = stack.pop() {
                part.push(f);
                for &e in &self.g.face_edges[f as usize] {
                    if e == u32::MAX || self.cut[e as usize] {
                        continue;
                    }
                    let [a, b] = self.g.edge_faces[e as usize];
                    let o = if a == f { b } else { a };
                    if o != u32::MAX && inside.contains(&o) && seen.insert(o) {
                        stack.push(o);
                    }
                }
            }
            crate::sort::sort(&mut part);
            out.push(part);
        }
        out
    }

    /// A chart (local faces) as its own mesh, split along the cuts inside it: positions, triangles, and per
    /// chart vertex its welded vertex.
    fn patch(&self, faces: &[u32]) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<u32>) {
        let mut index = self.local.borrow_mut();
        for (i, &f) in faces.iter().enumerate() {
            index[f as usize] = i as u32;
        }
        let mut uf = UnionFind::new(faces.len() * 3);
        let corner = |i: usize, v: u32| -> u32 {
            let t = self.mesh.faces[self.g.faces[faces[i] as usize] as usize];
            (i * 3 + t.iter().position(|&x| x == v).unwrap_or(0)) as u32
        };
        for (i, &f) in faces.iter().enumerate() {
            for &e in &self.g.face_edges[f as usize] {
                if e == u32::MAX || self.cut[e as usize] {
                    continue;
                }
                let [a, b] = self.g.edge_faces[e as usize];
                let o = if a == f { b } else { a };
                let j = index[o as usize] as usize;
                if j == u32::MAX as usize || j < i {
                    continue;
                }
                for v in self.g.edges[e as usize] {
                    uf.union(corner(i, v), corner(j, v));
                }
            }
        }
        for &f in faces {
            index[f as usize] = u32::MAX;
        }
        drop(index);
        // per corner class (its root), the welded vertex
        let mut id = vec![u32::MAX; faces.len() * 3];
        let mut welded = Vec::new();
        let mut tris = Vec::with_capacity(faces.len());
        for (i, &f) in faces.iter().enumerate() {
            let t = self.mesh.faces[self.g.faces[f as usize] as usize];
            let mut out = [0u32; 3];
            for k in 0..3 {
                let r = uf.find((i * 3 + k) as u32) as usize;
                // a face repeating a vertex has one corner per position: keep them apart by corner
                if id[r] == u32::MAX {
                    welded.push(t[k]);
                    id[r] = (welded.len() - 1) as u32;
                }
                out[k] = id[r];
            }
            tris.push(out);
        }
        let positions = welded
            .iter()
            .map(|&v| self.mesh.positions[v as usize])
            .collect();
        (positions, tris, welded)
    }

    /// How the chart (local faces) flattens ([`flat_of`]; `rect`: its bounding rectangle measured too).
    fn check(&self, faces: &[u32], rect: bool) -> Flat {
        if faces.len() > MAX_CHECKED_FACES {
            return Flat::BAD;
        }
        let (p, t, _) = self.patch(faces);
        flat_of(&p, &t, false, rect)
    }

    fn passes(&self, f: &Flat) -> bool {
        let bound = if self.opts.max_distortion > 1.0 {
            self.opts.max_distortion
        } else {
            SeamOptions::default().max_distortion
        };
        f.valid && f.conf <= bound && f.iso <= bound
    }

    /// Check a chart (local faces); where it fails, open its holes, else leave it to the heuristic (see the
    /// module docs). Charts that pass go to `out`, charts left to the heuristic to `heuristic`.
    fn settle(&mut self, faces: Vec<u32>, out: &mut Vec<Vec<u32>>, heuristic: &mut Vec<Vec<u32>>) {
        if faces.len() <= 1 || self.passes(&self.check(&faces, false)) {
            out.push(faces);
            return;
        }
        // holes: open each with its cheapest cut to the outer loop
        if self.bridge(&faces) && self.passes(&self.check(&faces, false)) {
            out.push(faces);
            return;
        }
        // closed or with handles, and smooth enough that the model cut nothing: the shortest cut graph that
        // opens it into one disk, kept when that disk flattens validly within the bound and is not a long
        // strip (a torus becomes one rectangle), else cut across into pieces that all pass
        if let Some(mut opened) = self.open_to_disk(&faces) {
            if opened.ratio <= MAX_OPENED_ASPECT && self.passes(&self.check(&faces, false)) {
                out.push(faces);
                return;
            }
            // a long strip (a tube): cut across into pieces about PIECE_ASPECT times as long as wide
            let pieces = (opened.ratio / PIECE_ASPECT).ceil();
            if pieces >= 2.0 && pieces <= MAX_PIECES as f64 {
                let (long, at) = (&opened.long, &mut opened.cut);
                if let Some(parts) = self.split_strip(&faces, long, pieces as usize, at) {
                    let fits = |q: &Vec<u32>| {
                        let f = self.check(q, true);
                        self.passes(&f) && f.aspect <= MAX_OPENED_ASPECT
                    };
                    if parts.iter().all(fits) {
                        out.extend(parts);
                        return;
                    }
                }
            }
            for e in opened.cut {
                self.cut[e as usize] = false;
            }
        }
        // the model is unsure here: the heuristic cuts these faces (its charts bring their own seams)
        heuristic.push(faces);
    }

    /// Cut a chart (local faces) that is closed or has handles open into one disk along a short cut graph,
    /// in the manner of Erickson and Whittlesey's greedy system of loops: a shortest-path tree from the
    /// chart's boundary (or, closed, from an endpoint of its likeliest seam edge; cost = length × (1.05 − p),
    /// as [`Exec::bridge`]), a maximum spanning tree of the faces across the other edges weighted by the
    /// length of the loop each edge closes with the tree, and what is left cut: the edges outside the face
    /// tree, with the tree's dangling branches pruned. Their union with the boundary is a cut graph whose
    /// loops are the shortest through the tree's root, so a torus is cut along one meridian and one
    /// longitude. A closed chart of genus 0 has no such loop and is left as it is (one cut path would open a
    /// sphere into one disk whose far end shrinks to a point). Whether anything was cut.
    fn open_to_disk(&mut self, faces: &[u32]) -> Option<Opened> {
        if faces.len() > MAX_CHECKED_FACES {
            return None;
        }
        let (p, t, welded) = self.patch(faces);
        let (topo, loops, _) = classify(&t, p.len());
        if !matches!(topo, Topology::Closed | Topology::Handles { .. }) {
            return None;
        }
        // the chart's uncut edges, by welded vertex pair
        let edge_of = self.uncut_edges(faces);
        // local edges: endpoints (smaller first), graph edge, cost, the local faces on either side
        let mut local: HashMap<(u32, u32), usize> = HashMap::default();
        let mut ends: Vec<[u32; 2]> = Vec::new();
        let mut graph_edge: Vec<u32> = Vec::new();
        let mut sides: Vec<[u32; 2]> = Vec::new();
        for (l, tri) in t.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k].min(tri[(k + 1) % 3]), tri[k].max(tri[(k + 1) % 3]));
                let i = *local.entry((a, b)).or_insert_with(|| {
                    let (wa, wb) = (welded[a as usize], welded[b as usize]);
                    ends.push([a, b]);
                    graph_edge.push(*edge_of.get(&(wa.min(wb), wa.max(wb))).unwrap_or(&u32::MAX));
                    sides.push([u32::MAX; 2]);
                    ends.len() - 1
                });
                let s = &mut sides[i];
                if s[0] == u32::MAX {
                    s[0] = l as u32;
                } else {
                    s[1] = l as u32;
                }
            }
        }
        let n = ends.len();
        // interior: two faces of the chart and a graph edge that may be cut
        let inner = |i: usize| sides[i][1] != u32::MAX && graph_edge[i] != u32::MAX;
        let cost: Vec<f64> = (0..n)
            .map(|i| {
                let [a, b] = ends[i];
                let len = (p[a as usize] - p[b as usize]).length() as f64;
                let prob = self
                    .prob
                    .get(graph_edge[i] as usize)
                    .copied()
                    .unwrap_or(0.0);
                len * (1.05 - prob as f64)
            })
            .collect();
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); p.len()];
        for i in (0..n).filter(|&i| inner(i)) {
            for v in ends[i] {
                adj[v as usize].push(i);
            }
        }
        // the shortest-path tree from the sources
        let sources: Vec<u32> = if loops.is_empty() {
            let best = (0..n).filter(|&i| inner(i)).max_by(|&i, &j| {
                let (pi, pj) = (
                    self.prob[graph_edge[i] as usize],
                    self.prob[graph_edge[j] as usize],
                );
                pi.total_cmp(&pj).then(j.cmp(&i))
            });
            match best {
                Some(i) => vec![ends[i][0]],
                None => return None,
            }
        } else {
            loops.iter().flatten().copied().collect()
        };
        let mut dist = vec![f64::INFINITY; p.len()];
        let mut parent = vec![usize::MAX; p.len()];
        let mut heap = BinaryHeap::new();
        for &s in &sources {
            dist[s as usize] = 0.0;
            heap.push(Reverse((0u64, s)));
        }
        while let Some(Reverse((d, v))) = heap.pop() {
            let d = f64::from_bits(d);
            if d > dist[v as usize] {
                continue;
            }
            for &i in &adj[v as usize] {
                let [a, b] = ends[i];
                let w = if a == v { b } else { a };
                let nd = d + cost[i];
                if nd < dist[w as usize] {
                    dist[w as usize] = nd;
                    parent[w as usize] = i;
                    heap.push(Reverse((nd.to_bits(), w)));
                }
            }
        }
        if dist.iter().any(|d| !d.is_finite()) {
            return None; // not connected through its uncut edges
        }
        let mut in_tree = vec![false; n];
        for &i in parent.iter().filter(|&&i| i != usize::MAX) {
            in_tree[i] = true;
        }
        // the faces' maximum spanning tree over the other inner edges, longest loop first
        let mut rest: Vec<usize> = (0..n).filter(|&i| inner(i) && !in_tree[i]).collect();
        let loop_len = |i: usize| dist[ends[i][0] as usize] + dist[ends[i][1] as usize] + cost[i];
        crate::sort::sort_by(&mut rest, |&i, &j| {
            loop_len(j).total_cmp(&loop_len(i)).then(i.cmp(&j))
        });
        let mut uf = UnionFind::new(t.len());
        let mut cut = vec![false; n];
        for i in (0..n).filter(|&i| inner(i)) {
            cut[i] = true;
        }
        for &i in &rest {
            let [f, g] = sides[i];
            if uf.find(f) != uf.find(g) {
                uf.union(f, g);
                cut[i] = false;
            }
        }
        // prune dangling cuts: a cut edge with an endpoint where no other cut or boundary edge meets
        let mut degree = vec![0u32; p.len()];
        for i in 0..n {
            if cut[i] || !inner(i) {
                for v in ends[i] {
                    degree[v as usize] += 1;
                }
            }
        }
        let mut queue: Vec<u32> = (0..p.len() as u32)
            .filter(|&v| degree[v as usize] == 1)
            .collect();
        while let Some(v) = queue.pop() {
            if degree[v as usize] != 1 {
                continue;
            }
            let Some(&i) = adj[v as usize].iter().find(|&&i| cut[i]) else {
                continue;
            };
            cut[i] = false;
            for w in ends[i] {
                degree[w as usize] -= 1;
                if degree[w as usize] == 1 {
                    queue.push(w);
                }
            }
        }
        // the longest loop (welded vertices in order): each edge outside both trees with the tree's paths
        // from its ends back to the sources
        let mut longest: (f64, Vec<u32>) = (0.0, Vec::new());
        let mut shortest = (f64::INFINITY, Vec::new());
        let mut rings = 0;
        for &i in rest.iter().filter(|&&i| cut[i]) {
            rings += 1;
            let path = |mut v: u32| {
                let mut out = vec![v];
                while parent[v as usize] != usize::MAX {
                    let [a, b] = ends[parent[v as usize]];
                    v = if a == v { b } else { a };
                    out.push(v);
                }
                out
            };
            let [a, b] = ends[i];
            let mut ring = path(a);
            ring.reverse();
            ring.extend(path(b));
            // the two paths' common stretch towards the root is no part of the loop
            while ring.len() > 3 && ring[1] == ring[ring.len() - 2] {
                ring.pop();
                ring.remove(0);
            }
            let len: f64 = ring
                .windows(2)
                .map(|w| (p[w[0] as usize] - p[w[1] as usize]).length() as f64)
                .sum();
            if len < shortest.0 {
                shortest = (len, ring.clone());
            }
            if len > longest.0 {
                longest = (len, ring.iter().map(|&v| welded[v as usize]).collect());
            }
        }
        let euler = p.len() as i64 - n as i64 + t.len() as i64;
        if loops.is_empty() && euler == 0 && rings == 2 {
            // a torus: cut its shortest loop alone (a cylinder), then the shortest path between the two
            // copies of the loop's root, so that the two cuts meet at one point and the disk is a
            // quadrilateral glued to itself side to side (what the flattener lays out as a rectangle,
            // `method::glued_rectangle`)
            let ring = &shortest.1;
            let mut done = Vec::new();
            for w in ring.windows(2) {
                let i = local[&(w[0].min(w[1]), w[0].max(w[1]))];
                self.cut[graph_edge[i] as usize] = true;
                done.push(graph_edge[i]);
            }
            let Some((path, len)) =
                self.cut_between_copies(faces, welded[ring[0] as usize], &mut done)
            else {
                for &e in &done {
                    self.cut[e as usize] = false;
                }
                return None;
            };
            return Some(Opened {
                long: path,
                ratio: len / shortest.0,
                cut: done,
            });
        }
        let done: Vec<u32> = (0..n).filter(|&i| cut[i]).map(|i| graph_edge[i]).collect();
        for &e in &done {
            self.cut[e as usize] = true;
        }
        (!done.is_empty()).then_some(Opened {
            long: longest.1,
            ratio: longest.0 / shortest.0,
            cut: done,
        })
    }

    /// A chart (local faces) that [`Exec::open_to_disk`] opened into a long strip, cut across into `pieces`
    /// along its `long` loop (welded vertices in order): at points evenly spaced along the loop, the
    /// shortest path between the point's two copies on the strip's sides (around a tube: a ring); the edges
    /// it cuts go to `done`. The pieces, or `None` when a point has no two copies or no path joins them.
    fn split_strip(
        &mut self,
        faces: &[u32],
        long: &[u32],
        pieces: usize,
        done: &mut Vec<u32>,
    ) -> Option<Vec<Vec<u32>>> {
        let len = |w: &[u32]| {
            (self.mesh.positions[w[0] as usize] - self.mesh.positions[w[1] as usize]).length()
                as f64
        };
        let total: f64 = long.windows(2).map(len).sum();
        // the loop's vertices at the arc lengths total × j / pieces
        let mut at = Vec::new();
        let mut run = 0.0;
        let mut j = 1;
        for w in long.windows(2) {
            run += len(w);
            while j < pieces && run >= total * j as f64 / pieces as f64 {
                at.push(w[1]);
                j += 1;
            }
        }
        for w in at {
            self.cut_between_copies(faces, w, done)?;
        }
        Some(self.components(faces))
    }

    /// Cut the shortest path (by length, over the chart's uncut edges) between the two copies of the welded
    /// vertex `w` on the boundary of a chart (local faces) glued to itself there; the edges it cuts go to
    /// `done`. The path's welded vertices and its length, or `None` when `w` has not exactly two copies or
    /// no path joins them.
    fn cut_between_copies(
        &mut self,
        faces: &[u32],
        w: u32,
        done: &mut Vec<u32>,
    ) -> Option<(Vec<u32>, f64)> {
        let (p, t, welded) = self.patch(faces);
        let adj = self.chart_graph(faces, &p, &t, &welded, |len, _| len);
        let copies: Vec<u32> = (0..p.len() as u32)
            .filter(|&v| welded[v as usize] == w)
            .collect();
        let [from, to] = copies[..] else { return None };
        let mut dist = vec![f64::INFINITY; p.len()];
        let mut prev: Vec<Option<(u32, u32)>> = vec![None; p.len()];
        let mut heap = BinaryHeap::new();
        dist[from as usize] = 0.0;
        heap.push(Reverse((0u64, from)));
        while let Some(Reverse((d, v))) = heap.pop() {
            let d = f64::from_bits(d);
            if v == to {
                break;
            }
            if d > dist[v as usize] {
                continue;
            }
            for &(x, c, e) in &adj[v as usize] {
                if d + c < dist[x as usize] {
                    dist[x as usize] = d + c;
                    prev[x as usize] = Some((v, e));
                    heap.push(Reverse(((d + c).to_bits(), x)));
                }
            }
        }
        if !dist[to as usize].is_finite() {
            return None;
        }
        let mut path = vec![welded[to as usize]];
        let mut v = to;
        while let Some((u, e)) = prev[v as usize] {
            self.cut[e as usize] = true;
            done.push(e);
            path.push(welded[u as usize]);
            v = u;
        }
        Some((path, dist[to as usize]))
    }

    /// The uncut edges of a chart's faces (local faces), by welded vertex pair (smaller first).
    fn uncut_edges(&self, faces: &[u32]) -> HashMap<(u32, u32), u32> {
        let mut edge_of: HashMap<(u32, u32), u32> = HashMap::default();
        for &f in faces {
            for &e in &self.g.face_edges[f as usize] {
                if e != u32::MAX && !self.cut[e as usize] {
                    let [a, b] = self.g.edges[e as usize];
                    edge_of.insert((a, b), e);
                }
            }
        }
        edge_of
    }

    /// The chart-local vertex graph of a chart's [`Exec::patch`] (`p`, `t`, `welded`) over its uncut edges:
    /// per vertex its neighbours with the cost `cost(length, graph edge)` and the graph edge (each edge
    /// listed once per face it borders, both ways).
    fn chart_graph(
        &self,
        faces: &[u32],
        p: &[Vec3],
        t: &[[u32; 3]],
        welded: &[u32],
        cost: impl Fn(f64, u32) -> f64,
    ) -> Vec<Vec<(u32, f64, u32)>> {
        let edge_of = self.uncut_edges(faces);
        let mut adj: Vec<Vec<(u32, f64, u32)>> = vec![Vec::new(); p.len()];
        for tri in t {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let (wa, wb) = (welded[a as usize], welded[b as usize]);
                if let Some(&e) = edge_of.get(&(wa.min(wb), wa.max(wb))) {
                    let c = cost((p[a as usize] - p[b as usize]).length() as f64, e);
                    adj[a as usize].push((b, c, e));
                    adj[b as usize].push((a, c, e));
                }
            }
        }
        adj
    }

    /// Cut the cheapest path from the chart's first boundary loop to each other loop (Dijkstra over uncut
    /// interior edges, cost = length × (1.05 − p)). Whether anything was cut.
    fn bridge(&mut self, faces: &[u32]) -> bool {
        let (p, t, welded) = self.patch(faces);
        let (topo, loops, _) = classify(&t, p.len());
        if !matches!(topo, Topology::DiskWithHoles { .. }) || loops.len() < 2 {
            return false;
        }
        // chart-local vertex graph over uncut, non-boundary edges
        let adj = self.chart_graph(faces, &p, &t, &welded, |len, e| {
            len * (1.05 - self.prob[e as usize] as f64)
        });
        let mut reached: HashSet<u32> = loops[0].iter().copied().collect();
        let mut any = false;
        for target in &loops[1..] {
            let goal: HashSet<u32> = target.iter().copied().collect();
            let mut dist = vec![f64::INFINITY; p.len()];
            let mut from: Vec<Option<(u32, u32)>> = vec![None; p.len()];
            let mut heap = BinaryHeap::new();
            for &s in &reached {
                dist[s as usize] = 0.0;
                heap.push(Reverse((0u64, s)));
            }
            let mut hit = None;
            while let Some(Reverse((d, v))) = heap.pop() {
                let d = f64::from_bits(d);
                if d > dist[v as usize] {
                    continue;
                }
                if goal.contains(&v) {
                    hit = Some(v);
                    break;
                }
                for &(w, c, e) in &adj[v as usize] {
                    let nd = d + c;
                    if nd < dist[w as usize] {
                        dist[w as usize] = nd;
                        from[w as usize] = Some((v, e));
                        heap.push(Reverse((nd.to_bits(), w)));
                    }
                }
            }
            let Some(mut v) = hit else { continue };
            while let Some((u, e)) = from[v as usize] {
                self.cut[e as usize] = true;
                reached.insert(v);
                any = true;
                v = u;
            }
            reached.extend(target.iter().copied());
        }
        any
    }
}

/// `cut` as a layout over the whole mesh: every chart's faces get their own UV vertices, split again along
/// the cuts inside the chart (UVs zero); faces outside every chart keep their UV vertices of `base` (or get
/// fresh ones without a base). Flatten the charts [`crate::charts::from_layout`] finds on it.
pub fn cut_layout(mesh: &Mesh, base: Option<&UvLayout>, cut: &Cut) -> UvLayout {
    let mut out = match base {
        Some(b) => b.clone(),
        None => UvLayout {
            uv: Vec::new(),
            faces: vec![[u32::MAX; 3]; mesh.faces.len()],
        },
    };
    let slits: HashSet<[u32; 2]> = cut.slits.iter().copied().collect();
    let mut next = out.uv.len() as u32;
    let mut first = vec![u32::MAX; mesh.positions.len()];
    for members in &cut.charts {
        // corners of the chart's faces, joined across the chart's uncut edges: those exactly two of its faces
        // use, once each way (never across an edge the chart's faces use otherwise)
        let uses = crate::mesh::edge_uses(members.iter().map(|&f| mesh.faces[f as usize]));
        let mut uf = UnionFind::new(members.len() * 3);
        for edge in uses.chunk_by(|x, y| x.0 == y.0) {
            let (&[(key, i, fi), (_, j, fj)], false) = (edge, slits.contains(&edge[0].0)) else {
                continue;
            };
            if fi == fj || i == j {
                continue;
            }
            let corner = |x: u32, v: u32| {
                let t = mesh.faces[members[x as usize] as usize];
                x * 3 + t.iter().position(|&w| w == v).unwrap_or(0) as u32
            };
            for v in key {
                uf.union(corner(i, v), corner(j, v));
            }
        }
        // a face without area (a sliver, a repeated corner) shares the UV vertices of the chart's other faces at
        // its corners, as its edges may join nothing: it stays in its chart instead of becoming an island
        let flat =
            |f: u32| crate::mesh::tri_area_3d(&mesh.positions, &mesh.faces[f as usize]) == 0.0;
        // (per mesh vertex, the first corner of a face with area at it: `first`, reset after each chart)
        for (i, &f) in members.iter().enumerate() {
            if !flat(f) {
                for (k, &v) in mesh.faces[f as usize].iter().enumerate() {
                    if first[v as usize] == u32::MAX {
                        first[v as usize] = (i * 3 + k) as u32;
                    }
                }
            }
        }
        for (i, &f) in members.iter().enumerate() {
            let t = mesh.faces[f as usize];
            if flat(f) {
                for (k, &v) in t.iter().enumerate() {
                    if first[v as usize] != u32::MAX {
                        uf.union((i * 3 + k) as u32, first[v as usize]);
                    }
                }
            }
            // a face repeating a vertex repeats its UV vertex too (charts leave such faces out)
            for (k, l) in [(0, 1), (1, 2), (0, 2)] {
                if t[k] == t[l] {
                    uf.union((i * 3 + k) as u32, (i * 3 + l) as u32);
                }
            }
        }
        for &v in members.iter().flat_map(|&f| &mesh.faces[f as usize]) {
            first[v as usize] = u32::MAX;
        }
        // per corner class (its root), the UV vertex
        let mut id = vec![u32::MAX; members.len() * 3];
        for (i, &f) in members.iter().enumerate() {
            let mut face = [0u32; 3];
            for (k, slot) in face.iter_mut().enumerate() {
                let r = uf.find((i * 3 + k) as u32) as usize;
                if id[r] == u32::MAX {
                    id[r] = next;
                    next += 1;
                }
                *slot = id[r];
            }
            out.faces[f as usize] = face;
        }
    }
    for f in out.faces.iter_mut() {
        if f[0] == u32::MAX {
            *f = [next, next + 1, next + 2];
            next += 3;
        }
    }
    out.uv.resize(next as usize, glam::Vec2::ZERO);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::charts::{self, Connectivity};
    use glam::Vec3;

    /// An open cylinder of `n` segments around and `m` rings, axis y.
    fn tube(n: u32, m: u32) -> Mesh {
        let mut p = Vec::new();
        for j in 0..=m {
            for i in 0..n {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                p.push(Vec3::new(a.cos(), j as f32 * 0.5, -a.sin()));
            }
        }
        let mut t = Vec::new();
        for j in 0..m {
            for i in 0..n {
                let (a, b) = (j * n + i, j * n + (i + 1) % n);
                let (c, d) = (a + n, b + n);
                t.push([a, b, d]);
                t.push([a, d, c]);
            }
        }
        Mesh::from_triangles(&p, &t, None).unwrap()
    }

    /// [`crate::classic::testmesh::torus`] as a mesh.
    fn torus(n: u32, m: u32, r: f32) -> Mesh {
        let (p, t) = crate::classic::testmesh::torus(n, m, r);
        Mesh::from_triangles(&p, &t, None).unwrap()
    }

    #[test]
    fn a_smooth_torus_is_opened_into_one_disk_along_two_loops() {
        // (the heuristic's normal cone cuts a torus into rings and strips)
        let (n, m) = (32, 12);
        let mesh = torus(n, m, 0.4);
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let g = EdgeGraph::new(&mesh, &all);
        let prob = vec![0.01f32; g.len()];
        let cut = execute(&mesh, &g, &prob, 0.5, &SeamOptions::default());
        assert_eq!(cut.charts.len(), 1);
        // a meridian around the tube (m edges) and a longitude around the axis (n edges), through one vertex
        assert_eq!(cut.slits.len() as u32, n + m, "{:?}", cut.slits);
        let layout = cut_layout(&mesh, None, &cut);
        let c = charts::from_layout(&mesh, &layout, Connectivity::Edge);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].topology, Topology::Disk);
    }

    #[test]
    fn a_thin_ring_is_opened_and_cut_across_into_pieces_as_long_as_its_girth() {
        // around its axis 2π, around its tube 2π × 0.15: one strip would be about 6.7 times as long as
        // wide, so it is cut across into 7 pieces, each a disk
        let mesh = torus(96, 8, 0.15);
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let g = EdgeGraph::new(&mesh, &all);
        let cut = execute(
            &mesh,
            &g,
            &vec![0.01; g.len()],
            0.5,
            &SeamOptions::default(),
        );
        assert!(
            (6..=8).contains(&cut.charts.len()),
            "{} pieces",
            cut.charts.len()
        );
        let layout = cut_layout(&mesh, None, &cut);
        let c = charts::from_layout(&mesh, &layout, Connectivity::Edge);
        assert_eq!(c.len(), cut.charts.len());
        assert!(c.iter().all(|c| c.topology == Topology::Disk));
        // pieces of about equal length
        let sizes: Vec<usize> = cut.charts.iter().map(Vec::len).collect();
        let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
        assert!(*hi <= 2 * lo, "{sizes:?}");
    }

    #[test]
    fn an_uncut_tube_is_opened_by_one_strip_seam() {
        let mesh = tube(16, 4);
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let g = EdgeGraph::new(&mesh, &all);
        // the model sees nothing to cut, except a slight preference for the seam at angle 0
        let prob: Vec<f32> = (0..g.len())
            .map(|e| {
                let [a, b] = g.edges[e];
                if a % 16 == 0 && b % 16 == 0 {
                    0.3
                } else if g.interior[e] {
                    0.01
                } else {
                    1.0
                }
            })
            .collect();
        let cut = execute(&mesh, &g, &prob, 0.5, &SeamOptions::default());
        assert_eq!(cut.charts.len(), 1, "{:?}", cut.charts.len());
        // the strip seam runs along the preferred line, one edge per ring
        assert_eq!(cut.slits.len(), 4);
        assert!(cut.slits.iter().all(|[a, b]| a % 16 == 0 && b % 16 == 0));
        let layout = cut_layout(&mesh, None, &cut);
        let c = charts::from_layout(&mesh, &layout, Connectivity::Edge);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].topology, Topology::Disk);
    }

    #[test]
    fn dangling_cuts_are_pruned_and_closed_loops_kept() {
        let mesh = tube(12, 6);
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let g = EdgeGraph::new(&mesh, &all);
        // a ring around the middle (a closed loop: two charts) and a short dangling cut
        let prob: Vec<f32> = (0..g.len())
            .map(|e| {
                let [a, b] = g.edges[e];
                let ring = a / 12 == 3 && b / 12 == 3;
                let dangling = (a, b) == (1, 13);
                if ring || dangling || !g.interior[e] {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        let opts = SeamOptions::default();
        let mut x = Exec::new(&mesh, &g, &prob, &opts);
        for e in 0..g.len() {
            x.cut[e] = prob[e] >= 0.5;
        }
        x.prune();
        let id = |a: u32, b: u32| g.edges.iter().position(|&e| e == [a, b]).unwrap();
        assert!(!x.cut[id(1, 13)], "the dangling cut is pruned");
        assert!(x.cut[id(36, 37)], "the ring stays");
        let all: Vec<u32> = (0..g.faces.len() as u32).collect();
        assert_eq!(x.components(&all).len(), 2);
        // the whole executor: two pieces, each a disk after its strip seam (it prefers the likely edges)
        let cut = execute(&mesh, &g, &prob, 0.5, &opts);
        assert_eq!(cut.charts.len(), 2);
        let layout = cut_layout(&mesh, None, &cut);
        let c = charts::from_layout(&mesh, &layout, Connectivity::Edge);
        assert!(
            c.iter().all(|c| c.topology == Topology::Disk),
            "{:?}",
            c.iter().map(|c| &c.topology).collect::<Vec<_>>()
        );
    }

    #[test]
    fn two_sided_faces_on_a_non_manifold_edge_stay_apart_in_the_layout() {
        // A and B are the same triangle both ways round (a two-sided card); C shares their edge 0-1, so that
        // edge has three faces; A and B share 1-2 and 2-0 alone (interior edges)
        // (D, touching vertex 2 alone, keeps the cut 2-0 from being pruned)
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(0.5, -1.0, 0.3),
            Vec3::new(-1.0, 2.0, 0.0),
            Vec3::new(0.0, 3.0, 0.5),
        ];
        let tris = [[0, 1, 2], [0, 2, 1], [1, 0, 3], [2, 4, 5]];
        let mesh = Mesh::from_triangles(&p, &tris, None).unwrap();
        let g = EdgeGraph::new(&mesh, &[0, 1, 2, 3]);
        // 2-0 is cut, 1-2 not: A and B form one chart across 1-2, a disk of two triangles (0-1 is cut, as
        // every non-manifold edge)
        let prob: Vec<f32> = (0..g.len())
            .map(|e| if g.edges[e] == [1, 2] { 0.0 } else { 1.0 })
            .collect();
        let cut = execute(&mesh, &g, &prob, 0.5, &SeamOptions::default());
        assert!(cut.charts.iter().any(|c| c.len() == 2), "{:?}", cut.charts);
        let layout = cut_layout(&mesh, None, &cut);
        for c in charts::from_layout(&mesh, &layout, Connectivity::Edge) {
            assert_eq!(c.topology, Topology::Disk, "chart of faces {:?}", c.faces);
        }
    }

    #[test]
    fn faces_without_area_share_their_charts_uv_vertices() {
        // a quad, a face repeating vertex 1, and a collinear sliver on the quad's corner vertices
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
            Vec3::new(0.5, 0.0, 0.0),
        ];
        let tris = [[0, 1, 2], [0, 2, 3], [1, 1, 2], [0, 4, 1]];
        let mesh = Mesh::from_triangles(&p, &tris, None).unwrap();
        let cut = Cut {
            charts: vec![vec![0, 1, 2, 3]],
            slits: Vec::new(),
        };
        let l = cut_layout(&mesh, None, &cut);
        // the repeated corner stays one UV vertex, and both zero-area faces use the quad's UV vertices
        assert_eq!(l.faces[2][0], l.faces[2][1]);
        assert_eq!(l.faces[2][0], l.faces[0][1]);
        assert_eq!(l.faces[2][2], l.faces[0][2]);
        assert_eq!(
            [l.faces[3][0], l.faces[3][2]],
            [l.faces[0][0], l.faces[0][1]]
        );
    }
}
