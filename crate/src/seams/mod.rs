//! Automatic seams: charts for a mesh without UVs, or for the pieces of a layout that cannot be flattened
//! (closed, with handles, non-manifold). [`cut`] places them as [`SeamOptions::mode`] says: **learned** (the
//! default) — the seam model ([`net`]) scores every edge of the [`graph`] and the [`execute`]or cuts along the
//! likely seams, keeping every chart a disk that flattens validly, and hands the charts it cannot settle to the
//! heuristic — or **heuristic**, the rules below. [`train`] (native, `train` feature) trains the model.
//!
//! | module | what |
//! |---|---|
//! | here | [`SeamOptions`], [`SeamMode`], the heuristic [`segment`], [`seam_layout`] |
//! | [`graph`] | [`EdgeGraph`]: edges, wing neighbours, per-edge features, the artists' seams as labels |
//! | [`net`] | [`SeamNet`]: the weights (safetensors, built in with int8 matrices) and the forward pass |
//! | [`execute`] | probabilities → [`Cut`] (charts and the cuts inside them), [`cut`], [`cut_layout`] |
//! | [`sheets`] | two-sided parts: the back side of faces repeated in the opposite order, a sheet of its own |
//! | `train` | the candle trainer behind `dreamuv train-seams`, per-mesh seam scores |
//!
//! The heuristic: [`segment`] grows charts over the mesh's faces in the spirit of xatlas's chart growing: seeds in order of
//! decreasing face area, each chart grown best-first by how far a neighbour's normal deviates from the chart's
//! area-weighted mean normal, with a bonus for faces that share more than one edge with the chart (rounder,
//! straighter boundaries). A face joins only while its normal stays within [`SeamOptions::max_angle`] of the
//! chart's; sharp edges ([`SeamOptions::sharp_angle`]), material (primitive) boundaries and non-manifold or
//! inconsistently oriented edges are never crossed. The normal cone bounds each chart's curvature, so it
//! flattens with little distortion, and a closed surface can never become a single chart.
//!
//! Every chart is then checked to be a disk (or a disk with holes, which LSCM flattens as well); one that is
//! not (a ring around a thin part, a handle) is split by the plane through its centroid across its longest
//! axis, recursively, until every piece is. A single triangle is a disk, so this ends.
//!
//! Last, neighbouring charts merge (smallest first, into the neighbour sharing the most crossable edges) while
//! the union is a disk whose LSCM flattening is valid, stays within [`SeamOptions::merge_distortion`] (area-weighted
//! mean E_conf and E_iso) and needs no larger minimum-area bounding rectangle than its parts apart (5% slack): the
//! normal cone grows charts cautiously, the merge joins what flattens well anyway (a developable strip, a gently
//! curved panel), so there are fewer islands that pack no worse.
//!
//! | item | what |
//! |---|---|
//! | [`SeamOptions`] | the mode, the angles, the chart cap, the learned executor's threshold and bound |
//! | [`segment`] | faces → charts (lists of face ids), each a disk |
//! | [`seam_layout`] | the charts as a [`UvLayout`] whose UV vertices are split along the seams (UVs zero) |
//!
//! ```
//! use glam::Vec3;
//! // a unit cube (12 triangles): one chart per side
//! let p: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32)).collect();
//! let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
//! let tris: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
//! let mesh = dreamuv::Mesh::from_triangles(&p, &tris, None).unwrap();
//! let all: Vec<u32> = (0..12).collect();
//! let charts = dreamuv::seams::segment(&mesh, &all, &Default::default());
//! assert_eq!(charts.len(), 6);
//! ```

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::charts::{classify, submesh, Patch, Topology};
use crate::{Mesh, UvLayout};

pub mod execute;
pub mod graph;
pub mod net;
pub mod sheets;
#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

pub use execute::{cut, cut_layout, Cut};
pub use graph::EdgeGraph;
pub use net::{SeamConfig, SeamNet};

/// Who decides where the seams go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SeamMode {
    /// Hand-set rules: normal cones, sharp edges, distortion-bounded merging ([`segment`]).
    Heuristic,
    /// The seam model trained on the artists' layouts scores every edge; an executor cuts along the likely
    /// seams and keeps every chart a disk that flattens validly ([`execute`]). The default: closer to the
    /// artists' seams than the heuristic on val, with fewer islands that pack better.
    #[default]
    Learned,
}

impl std::str::FromStr for SeamMode {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "heuristic" => Ok(SeamMode::Heuristic),
            "learned" => Ok(SeamMode::Learned),
            _ => Err(format!("unknown seam mode {s:?} (heuristic | learned)")),
        }
    }
}

/// Options for [`segment`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SeamOptions {
    /// Who decides: the learned seam model or the heuristic rules. Default learned.
    pub mode: SeamMode,
    /// Largest angle (degrees) between a face's normal and its chart's mean normal. Default 50; valid (0, 90].
    /// Smaller: flatter charts with less distortion, more of them.
    pub max_angle: f32,
    /// Edges whose faces meet at more than this dihedral angle (degrees) are always seams. Default 70.
    pub sharp_angle: f32,
    /// Never put faces of different primitives (materials) into one chart. Default true.
    pub materials: bool,
    /// Stop growing new charts after this many; the remaining faces become one chart per connected piece
    /// (then split into disks). 0 = no cap. Default 0.
    pub max_charts: usize,
    /// Merge neighbouring charts while the merged chart stays a disk, its LSCM flattening has no flipped
    /// triangle and no boundary crossing, and its area-weighted mean conformal (E_conf) and area (E_iso)
    /// distortion both stay at or below this. Default 1.15; 1 or less: no merging. Fewer, larger islands for a
    /// little distortion.
    pub merge_distortion: f64,
    /// Largest chart, as a fraction of the 3D area of the faces being cut: growing and merging stop there.
    /// Default 0 = no cap; valid (0, 1]. (A single face larger than the cap is still its own chart.)
    pub max_chart_area: f64,
    /// Learned seams: cut edges whose seam probability reaches this. Default 0 = the model's own threshold,
    /// chosen on val; valid (0, 1).
    pub threshold: f32,
    /// Learned seams: a chart is kept when its LSCM flattening is valid and its area-weighted mean E_conf and
    /// E_iso stay at or below this; otherwise it is cut further. Default 2 (chosen on val); valid > 1.
    pub max_distortion: f64,
}

impl Default for SeamOptions {
    fn default() -> Self {
        SeamOptions {
            mode: SeamMode::default(),
            max_angle: 50.0,
            sharp_angle: 70.0,
            materials: true,
            max_charts: 0,
            merge_distortion: 1.15,
            max_chart_area: 0.0,
            threshold: 0.0,
            max_distortion: 2.0,
        }
    }
}

/// Face adjacency of a face subset: per local face, its (neighbour, shared edge) across manifold,
/// consistently oriented edges.
struct Adjacency {
    nbrs: Vec<Vec<u32>>,
}

fn adjacency(mesh: &Mesh, faces: &[u32]) -> Adjacency {
    // directed edge → local faces using it
    let mut edges: HashMap<(u32, u32), Vec<u32>> =
        HashMap::with_capacity_and_hasher(faces.len() * 3, Default::default());
    for (l, &f) in faces.iter().enumerate() {
        let t = mesh.faces[f as usize];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                edges.entry((a, b)).or_default().push(l as u32);
            }
        }
    }
    let mut nbrs = vec![Vec::new(); faces.len()];
    for (&(a, b), fs) in &edges {
        if a > b {
            continue;
        }
        let back = edges.get(&(b, a));
        // manifold and consistently oriented: one face each way
        if let (1, Some(back)) = (fs.len(), back) {
            if back.len() == 1 && fs[0] != back[0] {
                let (x, y) = (fs[0], back[0]);
                nbrs[x as usize].push(y);
                nbrs[y as usize].push(x);
            }
        }
    }
    // the edge map's iteration order differs from run to run: sort, so the same mesh gets the same seams
    for n in &mut nbrs {
        crate::sort::sort(n);
    }
    Adjacency { nbrs }
}

fn face_normal_area(mesh: &Mesh, f: u32) -> (DVec3, f64) {
    let t = mesh.faces[f as usize];
    let p = |i: usize| mesh.positions[t[i] as usize].as_dvec3();
    let c = (p(1) - p(0)).cross(p(2) - p(0));
    let len = c.length();
    if len > 0.0 && len.is_finite() {
        (c / len, 0.5 * len)
    } else {
        (DVec3::ZERO, 0.0)
    }
}

/// Split `faces` (mesh face ids) into charts, each edge-connected and a disk (or a disk with holes); see the
/// module docs. Faces are returned in chart order, every input face exactly once. Degenerate faces (zero area)
/// join a neighbouring chart.
pub fn segment(mesh: &Mesh, faces: &[u32], opts: &SeamOptions) -> Vec<Vec<u32>> {
    if faces.is_empty() {
        return Vec::new();
    }
    let max_angle = if opts.max_angle > 0.0 && opts.max_angle <= 90.0 {
        opts.max_angle
    } else {
        SeamOptions::default().max_angle
    };
    let cos_max = (max_angle as f64).to_radians().cos();
    let cos_sharp = (opts.sharp_angle.clamp(0.0, 180.0) as f64)
        .to_radians()
        .cos();
    let adj = adjacency(mesh, faces);
    let na: Vec<(DVec3, f64)> = faces.iter().map(|&f| face_normal_area(mesh, f)).collect();
    let max_area = if opts.max_chart_area > 0.0 && opts.max_chart_area < 1.0 {
        opts.max_chart_area * na.iter().map(|x| x.1).sum::<f64>()
    } else {
        f64::INFINITY
    };
    let prim: Vec<usize> = if opts.materials && mesh.primitives.len() > 1 {
        faces
            .iter()
            .map(|&f| mesh.face_primitive(f as usize))
            .collect()
    } else {
        vec![0; faces.len()]
    };
    let crossable = |a: usize, b: usize| -> bool {
        if prim[a] != prim[b] {
            return false;
        }
        let (na, nb) = (na[a].0, na[b].0);
        // a degenerate face has no normal: it never makes an edge sharp
        na == DVec3::ZERO || nb == DVec3::ZERO || na.dot(nb) >= cos_sharp
    };
    let n = faces.len();
    let mut chart = vec![u32::MAX; n];
    let mut order: Vec<usize> = (0..n).collect();
    crate::sort::sort_by(&mut order, |&a, &b| {
        na[b].1.total_cmp(&na[a].1).then(a.cmp(&b))
    });
    let mut charts: Vec<Vec<u32>> = Vec::new();
    let cap = if opts.max_charts == 0 {
        usize::MAX
    } else {
        opts.max_charts
    };
    for &seed in &order {
        if chart[seed] != u32::MAX || na[seed].1 == 0.0 {
            continue;
        }
        if charts.len() >= cap {
            break;
        }
        let id = charts.len() as u32;
        let mut members = vec![seed as u32];
        chart[seed] = id;
        let mut sum = na[seed].0 * na[seed].1;
        let mut area = na[seed].1;
        let mut heap = BinaryHeap::new();
        let push = |heap: &mut BinaryHeap<_>, f: usize, sum: DVec3, chart: &[u32]| {
            for &g in &adj.nbrs[f] {
                let g = g as usize;
                if chart[g] != u32::MAX || !crossable(f, g) {
                    continue;
                }
                let mean = sum.normalize_or_zero();
                let dev = 1.0 - na[g].0.dot(mean);
                // faces touching the chart along two edges fill notches: rounder, straighter boundaries
                let shared = adj.nbrs[g]
                    .iter()
                    .filter(|&&h| chart[h as usize] == chart[f])
                    .count();
                let cost = (dev - 0.05 * (shared as f64 - 1.0)).max(0.0);
                heap.push(Reverse(((cost as f32).to_bits(), g as u32)));
            }
        };
        push(&mut heap, seed, sum, &chart);
        while let Some(Reverse((_, g))) = heap.pop() {
            let g = g as usize;
            if chart[g] != u32::MAX {
                continue;
            }
            let (ng, ag) = na[g];
            let mean = sum.normalize_or_zero();
            if (ng != DVec3::ZERO && ng.dot(mean) < cos_max) || area + ag > max_area {
                continue;
            }
            chart[g] = id;
            members.push(g as u32);
            sum += ng * ag;
            area += ag;
            push(&mut heap, g, sum, &chart);
        }
        charts.push(members);
    }
    // what is left (degenerate faces, or past the cap): join a neighbouring chart, else its own piece
    loop {
        let mut changed = false;
        for f in 0..n {
            if chart[f] != u32::MAX {
                continue;
            }
            if let Some(&g) = adj.nbrs[f]
                .iter()
                .find(|&&g| chart[g as usize] != u32::MAX && prim[g as usize] == prim[f])
            {
                let c = chart[g as usize];
                chart[f] = c;
                charts[c as usize].push(f as u32);
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    for f in 0..n {
        if chart[f] == u32::MAX {
            // an isolated face (or a whole isolated piece past the cap): grow it without any angle limit
            let id = charts.len() as u32;
            let mut stack = vec![f];
            chart[f] = id;
            let mut members = Vec::new();
            while let Some(g) = stack.pop() {
                members.push(g as u32);
                for &h in &adj.nbrs[g] {
                    if chart[h as usize] == u32::MAX && prim[h as usize] == prim[g] {
                        chart[h as usize] = id;
                        stack.push(h as usize);
                    }
                }
            }
            charts.push(members);
        }
    }
    // confetti: a chart of fewer than MIN_FACES faces joins the neighbouring chart it shares most edges with
    // (never across a sharp or material edge, and only while its normal stays within 90 degrees of that
    // chart's), smallest first
    const MIN_FACES: usize = 3;
    let mut sums: Vec<DVec3> = charts
        .iter()
        .map(|m| m.iter().map(|&f| na[f as usize].0 * na[f as usize].1).sum())
        .collect();
    let mut areas: Vec<f64> = charts
        .iter()
        .map(|m| m.iter().map(|&f| na[f as usize].1).sum())
        .collect();
    let mut by_size: Vec<usize> = (0..charts.len()).collect();
    crate::sort::sort_by_key(&mut by_size, |&c| (charts[c].len(), c));
    for c in by_size {
        if charts[c].is_empty() || charts[c].len() >= MIN_FACES {
            continue;
        }
        let mut shared: HashMap<u32, usize> = HashMap::default();
        for &f in &charts[c] {
            for &g in &adj.nbrs[f as usize] {
                let o = chart[g as usize];
                if o != c as u32 && crossable(f as usize, g as usize) {
                    *shared.entry(o).or_default() += 1;
                }
            }
        }
        let mine = sums[c].normalize_or_zero();
        let best = shared
            .into_iter()
            .filter(|&(o, _)| {
                (mine == DVec3::ZERO || mine.dot(sums[o as usize].normalize_or_zero()) > 0.0)
                    && areas[o as usize] + areas[c] <= max_area
            })
            .max_by_key(|&(o, k)| (k, Reverse(o)));
        if let Some((o, _)) = best {
            let moved = std::mem::take(&mut charts[c]);
            for &f in &moved {
                chart[f as usize] = o;
            }
            let add = sums[c];
            sums[o as usize] += add;
            let add = areas[c];
            areas[o as usize] += add;
            charts[o as usize].extend(moved);
        }
    }
    charts.retain(|m| !m.is_empty());
    // every chart a disk: split the others
    let mut out = Vec::with_capacity(charts.len());
    for members in charts {
        let global: Vec<u32> = members.iter().map(|&l| faces[l as usize]).collect();
        split_to_disks(mesh, global, &mut out, 0);
    }
    if opts.merge_distortion > 1.0 && out.len() > 1 {
        let local: HashMap<u32, usize> = faces.iter().enumerate().map(|(l, &f)| (f, l)).collect();
        let mut pieces: Vec<Vec<usize>> = out
            .iter()
            .map(|c| c.iter().map(|f| local[f]).collect())
            .collect();
        merge_charts(
            mesh,
            faces,
            &adj,
            &crossable,
            &na,
            &mut pieces,
            opts.merge_distortion,
            max_area,
        );
        out = pieces
            .into_iter()
            .filter(|c| !c.is_empty())
            .map(|c| c.into_iter().map(|l| faces[l]).collect())
            .collect();
    }
    out
}

/// A merged chart bigger than this (faces) is not tried: each try is a whole LSCM solve.
const MAX_MERGED_FACES: usize = 4000;
/// Neighbours tried per chart and pass, longest shared boundary first.
const MERGE_TRIES: usize = 4;
/// A merged chart's bounding rectangle may exceed the sum of its parts' by this factor (one island less
/// saves its padding).
const MERGE_RECT_SLACK: f64 = 1.05;

/// Greedy chart merging (local face ids into `faces`): smallest chart first, into the neighbour it shares
/// the most crossable edges with whose union flattens validly within `limit` and packs no worse
/// ([`flatten_stats`]); repeated while anything merges (at most
/// four passes).
fn merge_charts(
    mesh: &Mesh,
    faces: &[u32],
    adj: &Adjacency,
    crossable: &dyn Fn(usize, usize) -> bool,
    na: &[(DVec3, f64)],
    charts: &mut [Vec<usize>],
    limit: f64,
    max_area: f64,
) {
    let mut chart_of = vec![usize::MAX; faces.len()];
    for (c, m) in charts.iter().enumerate() {
        for &l in m {
            chart_of[l] = c;
        }
    }
    let mut areas: Vec<f64> = charts
        .iter()
        .map(|m| m.iter().map(|&l| na[l].1).sum())
        .collect();
    let global = |m: &[usize]| m.iter().map(|&l| faces[l]).collect::<Vec<u32>>();
    let mut flat: Vec<Option<Flat>> = vec![None; charts.len()];
    // unions already found not to flatten well (chart ids only grow by merging: a pair stays rejected until
    // one side changes, so key on both sides' sizes too)
    let mut rejected: HashSet<(usize, usize, usize, usize)> = Default::default();
    for _pass in 0..4 {
        let mut changed = false;
        let mut order: Vec<usize> = (0..charts.len())
            .filter(|&c| !charts[c].is_empty())
            .collect();
        crate::sort::sort_by(&mut order, |&a, &b| {
            areas[a].total_cmp(&areas[b]).then(a.cmp(&b))
        });
        for c in order {
            if charts[c].is_empty() {
                continue;
            }
            let mut shared: HashMap<usize, usize> = HashMap::default();
            for &l in &charts[c] {
                for &g in &adj.nbrs[l] {
                    let o = chart_of[g as usize];
                    if o != c && crossable(l, g as usize) {
                        *shared.entry(o).or_default() += 1;
                    }
                }
            }
            let mut nbrs: Vec<(usize, usize)> = shared.into_iter().collect();
            crate::sort::sort_by_key(&mut nbrs, |&(o, k)| (Reverse(k), o));
            for &(o, _) in nbrs.iter().take(MERGE_TRIES) {
                let n = charts[c].len() + charts[o].len();
                let key = (
                    c.min(o),
                    c.max(o),
                    charts[c.min(o)].len(),
                    charts[c.max(o)].len(),
                );
                if n > MAX_MERGED_FACES || rejected.contains(&key) || areas[c] + areas[o] > max_area
                {
                    continue;
                }
                let [fc, fo] = [c, o].map(|x| {
                    *flat[x].get_or_insert_with(|| flatten_stats(mesh, &global(&charts[x])))
                });
                if !(fc.valid && fo.valid) {
                    continue;
                }
                let union: Vec<u32> = charts[c]
                    .iter()
                    .chain(&charts[o])
                    .map(|&l| faces[l])
                    .collect();
                let fu = flatten_stats(mesh, &union);
                // valid, little distortion, and no more rectangle to pack than the two apart
                if !(fu.valid
                    && fu.conf <= limit
                    && fu.iso <= limit
                    && fu.rect <= (fc.rect + fo.rect) * MERGE_RECT_SLACK)
                {
                    rejected.insert(key);
                    continue;
                }
                flat[o] = Some(fu);
                flat[c] = None;
                let moved = std::mem::take(&mut charts[c]);
                for &l in &moved {
                    chart_of[l] = o;
                }
                charts[o].extend(moved);
                areas[o] += std::mem::take(&mut areas[c]);
                changed = true;
                break;
            }
        }
        if !changed {
            break;
        }
    }
}

/// How a face set (mesh face ids) flattens with LSCM, scaled to its 3D area.
#[derive(Clone, Copy, Debug)]
struct Flat {
    /// A disk with a valid flattening (no flip, no boundary crossing).
    valid: bool,
    /// Area-weighted mean E_conf and E_iso.
    conf: f64,
    iso: f64,
    /// Area of its minimum-area bounding rectangle (what the packer has to place).
    rect: f64,
    /// That rectangle's longer side over its shorter.
    aspect: f64,
}

fn flatten_stats(mesh: &Mesh, faces: &[u32]) -> Flat {
    let (positions, tris) = submesh(mesh, faces);
    flat_of(&positions, &tris, false, true)
}

impl Flat {
    const BAD: Flat = Flat {
        valid: false,
        conf: f64::INFINITY,
        iso: f64::INFINITY,
        rect: f64::INFINITY,
        aspect: f64::INFINITY,
    };
}

/// How a chart (its own vertices and triangles) flattens with LSCM: [`Flat::BAD`] unless it is a disk (or,
/// with `holes`, a disk with holes) whose flattening is valid. Without `rect` the bounding rectangle is not
/// measured (`rect` and `aspect` are infinite), for checks that look at validity and distortion alone.
fn flat_of(positions: &[glam::Vec3], tris: &[[u32; 3]], holes: bool, rect: bool) -> Flat {
    let bad = Flat::BAD;
    let (topology, loops, _) = classify(tris, positions.len());
    match topology {
        Topology::Disk => {}
        Topology::DiskWithHoles { .. } if holes => {}
        _ => return bad,
    }
    let Ok(chart) = Patch::classified(0, positions, tris, loops) else {
        return bad;
    };
    // a flat chart's LSCM is its projection onto its plane, up to a similarity, which none of what follows
    // sees: the projection saves the solve
    let uv = if is_flat(positions, tris) {
        Ok(crate::classic::planar_projection(positions, tris))
    } else {
        crate::classic::lscm(&chart)
    };
    let Ok(mut uv) = uv else {
        return bad;
    };
    match crate::post::check(&chart, &uv) {
        Ok(v)
            if v.non_finite == 0
                && v.flipped == 0
                && v.crossings == 0
                && v.extra_positive_loops == 0 => {}
        _ => return bad,
    }
    crate::classic::scale_to_known_area(&mut uv, positions, tris, chart.area_3d());
    let [conf, iso] = crate::metrics::mean_distortion(positions, tris, &uv, tris);
    if !(conf.is_finite() && iso.is_finite()) {
        return bad;
    }
    if !rect {
        return Flat {
            valid: true,
            conf,
            iso,
            ..bad
        };
    }
    let angle = crate::classic::min_area_rect_angle(&uv);
    let (sn, cs) = angle.sin_cos();
    let (mut lo, mut hi) = (
        glam::DVec2::splat(f64::INFINITY),
        glam::DVec2::splat(f64::NEG_INFINITY),
    );
    for p in &uv {
        let p = p.as_dvec2();
        let q = glam::DVec2::new(cs * p.x - sn * p.y, sn * p.x + cs * p.y);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let e = hi - lo;
    Flat {
        valid: true,
        conf,
        iso,
        rect: e.x * e.y,
        aspect: e.max_element() / e.min_element().max(1e-300),
    }
}

/// Triangles whose unit normals are this close to the first one's (dot product) lie in its plane.
const PLANAR_COS: f64 = 1.0 - 1e-9;

/// Every triangle's normal is that of the first within [`PLANAR_COS`] (none degenerate): the chart is flat,
/// and its projection onto its plane ([`crate::classic::planar_projection`]) is an isometry.
fn is_flat(positions: &[glam::Vec3], tris: &[[u32; 3]]) -> bool {
    let p = |v: u32| positions[v as usize].as_dvec3();
    let normal = |t: &[u32; 3]| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).try_normalize();
    let Some(n) = tris.first().and_then(normal) else {
        return false;
    };
    tris.iter()
        .all(|t| normal(t).is_some_and(|m| m.dot(n) >= PLANAR_COS))
}

/// Push `faces` to `out` if it is a disk (or a disk with holes), else split it in two across its longest axis
/// (and into edge-connected parts) and recurse.
fn split_to_disks(mesh: &Mesh, faces: Vec<u32>, out: &mut Vec<Vec<u32>>, depth: usize) {
    if faces.len() <= 1
        || depth > 48
        || matches!(
            topology_of(mesh, &faces),
            Topology::Disk | Topology::DiskWithHoles { .. }
        )
    {
        out.push(faces);
        return;
    }
    let centroid = |f: u32| -> DVec3 {
        let t = mesh.faces[f as usize];
        (0..3)
            .map(|k| mesh.positions[t[k] as usize].as_dvec3())
            .sum::<DVec3>()
            / 3.0
    };
    let cs: Vec<DVec3> = faces.iter().map(|&f| centroid(f)).collect();
    let (lo, hi) = cs.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), c| (lo.min(*c), hi.max(*c)),
    );
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mut keys: Vec<f64> = cs.iter().map(|c| c[axis]).collect();
    crate::sort::sort_by(&mut keys, f64::total_cmp);
    let mid = keys[keys.len() / 2];
    let (mut a, mut b): (Vec<u32>, Vec<u32>) = (Vec::new(), Vec::new());
    for (i, &f) in faces.iter().enumerate() {
        if cs[i][axis] < mid {
            a.push(f)
        } else {
            b.push(f)
        }
    }
    if a.is_empty() || b.is_empty() {
        // all centroids on one plane value: split by order instead
        let half = faces.len() / 2;
        a = faces[..half].to_vec();
        b = faces[half..].to_vec();
    }
    for part in [a, b] {
        for piece in connected(mesh, &part) {
            split_to_disks(mesh, piece, out, depth + 1);
        }
    }
}

/// Topology of a face set.
fn topology_of(mesh: &Mesh, faces: &[u32]) -> Topology {
    let (positions, tris) = submesh(mesh, faces);
    classify(&tris, positions.len()).0
}

/// Edge-connected parts of a face set (over manifold, consistently oriented edges).
fn connected(mesh: &Mesh, faces: &[u32]) -> Vec<Vec<u32>> {
    let adj = adjacency(mesh, faces);
    let mut seen = vec![false; faces.len()];
    let mut out = Vec::new();
    for s in 0..faces.len() {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        let mut stack = vec![s];
        let mut part = Vec::new();
        while let Some(f) = stack.pop() {
            part.push(faces[f]);
            for &g in &adj.nbrs[f] {
                if !seen[g as usize] {
                    seen[g as usize] = true;
                    stack.push(g as usize);
                }
            }
        }
        out.push(part);
    }
    out
}

/// A layout with new seams: the faces of each of `charts` (lists of mesh face ids) get their own copy of
/// their vertices, so UV vertices split exactly along the new seams (their UVs zero). Every other face keeps
/// its UV vertices of `base` (or, without a base, fresh vertices of its own). Flatten the charts
/// [`crate::charts::from_layout`] finds on it. ([`cut_layout`] with no cuts inside the charts.)
pub fn seam_layout(mesh: &Mesh, base: Option<&UvLayout>, charts: &[Vec<u32>]) -> UvLayout {
    cut_layout(
        mesh,
        base,
        &Cut {
            charts: charts.to_vec(),
            slits: Vec::new(),
        },
    )
}
