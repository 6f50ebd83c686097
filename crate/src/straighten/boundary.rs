//! A chart's boundary as a graph for the boundary model: one node per boundary edge, in loop order, with its
//! features ([`FEATURES`]) measured on a layout of the chart (the flattener's, aligned to its minimum-area box)
//! and on the 3D surface, its neighbours along the loop, and the artist's labels.
//!
//! Labels ([`artist_labels`]): the artist's layout of the chart is rotated to its *best axis frame*, the
//! rotation (mod 90°) under which the most boundary length lies within [`AXIS_TOLERANCE`] of an axis; an edge
//! is then *straight* (on an axis, horizontal or vertical) or *free*. Edges of zero UV length carry no label.
//! Which axis a straight edge takes is not predicted: the executor reads it from the layout's own direction.

use glam::{DVec2, DVec3, Vec2};

use crate::charts::Patch;

/// An edge is on an axis when its direction is within this many degrees of one (labels and the "LSCM
/// share" feature).
pub const AXIS_TOLERANCE: f64 = 3.0;

/// Features per boundary edge.
pub const FEATURES: usize = 30;

/// What each feature is (for reports and tests).
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "dev_edge",
    "dev_chord_1",
    "dev_chord_2",
    "dev_chord_4",
    "dev_chord_8",
    "turn_start",
    "turn_end",
    "max_turn_4",
    "angle_sum_start",
    "angle_sum_end",
    "log_uv_len",
    "log_3d_len",
    "uv_len_share",
    "outer_loop",
    "log_loops",
    "log_triangles",
    "log_boundary_edges",
    "chart_pack",
    "chart_axis_share",
    "chart_aspect",
    "chain_snapped",
    "chain_share",
    "chain_dev",
    "normal_dot_mean",
    "dir_x",
    "dir_y",
    "dir_z",
    "along_long_side",
    "log_stretch",
    "chain_edges",
];

/// Deviation of direction `d` from the nearest axis, in degrees (0 to 45); 45 for a zero vector. The angle
/// of the shorter component over the longer (one arctangent, no angle reduction).
pub fn axis_deviation(d: DVec2) -> f64 {
    if !(d.length_squared() > 0.0) || !d.is_finite() {
        return 45.0;
    }
    let (x, y) = (d.x.abs(), d.y.abs());
    (x.min(y) / x.max(y)).atan().to_degrees()
}

/// The boundary of one chart as a graph.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryGraph {
    /// Per node: its loop (index into the chart's loops) and position in it; the edge runs from vertex
    /// `loops[l][i]` to `loops[l][i + 1]` (cyclically).
    pub at: Vec<(u32, u32)>,
    /// Per node: the edge's two chart vertices, in loop order.
    pub edges: Vec<[u32; 2]>,
    /// Per node: neighbours one and three steps back and ahead along the loop (itself as padding).
    pub nbrs: Vec<[u32; 4]>,
    /// Per node: the proper triangle ([`Patch::proper`]) the edge belongs to (`None` when none has it).
    pub faces: Vec<Option<u32>>,
    /// The loops (chart-local vertices), as the chart has them.
    pub loops: Vec<Vec<u32>>,
}

impl BoundaryGraph {
    /// The boundary of `chart` (every loop, outer and holes).
    pub fn new(chart: &Patch) -> BoundaryGraph {
        let loops: Vec<Vec<u32>> = chart.loops().to_vec();
        // the proper triangles around each vertex, by counting (`ring[first[v]..first[v + 1]]`)
        let tris = chart.proper();
        let mut first = vec![0u32; chart.positions().len() + 1];
        for t in tris {
            for &v in t {
                first[v as usize + 1] += 1;
            }
        }
        for v in 1..first.len() {
            first[v] += first[v - 1];
        }
        let mut fill = first.clone();
        let mut ring = vec![0u32; 3 * tris.len()];
        for (f, t) in tris.iter().enumerate() {
            for &v in t {
                ring[fill[v as usize] as usize] = f as u32;
                fill[v as usize] += 1;
            }
        }
        // the last triangle (in order) that has edge `e`, as either orientation
        let face = |e: [u32; 2]| {
            ring[first[e[0] as usize] as usize..first[e[0] as usize + 1] as usize]
                .iter()
                .rev()
                .copied()
                .find(|&f| tris[f as usize].contains(&e[1]))
        };
        let mut at = Vec::new();
        let mut edges = Vec::new();
        let mut nbrs = Vec::new();
        for (l, lp) in loops.iter().enumerate() {
            let m = lp.len();
            let base = at.len() as u32;
            for i in 0..m {
                at.push((l as u32, i as u32));
                edges.push([lp[i], lp[(i + 1) % m]]);
                let step = |d: isize| {
                    if (d.unsigned_abs()) * 2 >= m.max(1) && d.unsigned_abs() > 1 {
                        base + i as u32
                    } else {
                        base + (i as isize + d).rem_euclid(m as isize) as u32
                    }
                };
                nbrs.push([step(-1), step(1), step(-3), step(3)]);
            }
        }
        BoundaryGraph {
            at,
            faces: edges.iter().map(|&e| face(e)).collect(),
            edges,
            nbrs,
            loops,
        }
    }

    /// Number of nodes (boundary edges).
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// No boundary.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The loop of largest |area| in `uv`.
    pub fn outer_loop(&self, uv: &[Vec2]) -> usize {
        let area = |lp: &Vec<u32>| -> f64 {
            (0..lp.len())
                .map(|i| {
                    let a = uv[lp[i] as usize].as_dvec2();
                    let b = uv[lp[(i + 1) % lp.len()] as usize].as_dvec2();
                    a.perp_dot(b)
                })
                .sum::<f64>()
                .abs()
        };
        (0..self.loops.len())
            .max_by(|&a, &b| area(&self.loops[a]).total_cmp(&area(&self.loops[b])))
            .unwrap_or(0)
    }

    /// `[nodes, FEATURES]` features of the boundary on the layout `uv` of `chart` (aligned to its
    /// minimum-area box, at 3D scale).
    pub fn features(&self, chart: &Patch, uv: &[Vec2]) -> Vec<f32> {
        let n = self.len();
        let mut out = Vec::with_capacity(n * FEATURES);
        if n == 0 || uv.len() != chart.positions().len() {
            return out;
        }
        let pos = |v: u32| chart.positions()[v as usize].as_dvec3();
        let q = |v: u32| uv[v as usize].as_dvec2();
        // 3D corner-angle sums (of the boundary vertices, the only ones a feature reads) and the chart's
        // mean normal, from the proper triangles
        let nv = chart.positions().len();
        let mut on_boundary = vec![false; nv];
        for e in &self.edges {
            on_boundary[e[0] as usize] = true;
            on_boundary[e[1] as usize] = true;
        }
        let mut angle = vec![0f64; nv];
        let mut normal_sum = DVec3::ZERO;
        let (mut area3, mut area_uv) = (0f64, 0f64);
        for t in chart.proper() {
            let p = t.map(pos);
            for j in (0..3).filter(|&j| on_boundary[t[j] as usize]) {
                let (a, b, c) = (p[j], p[(j + 1) % 3], p[(j + 2) % 3]);
                let (u, w) = (b - a, c - a);
                let ang = u.cross(w).length().atan2(u.dot(w));
                if ang.is_finite() {
                    angle[t[j] as usize] += ang;
                }
            }
            let nrm = (p[1] - p[0]).cross(p[2] - p[0]);
            normal_sum += nrm;
            area3 += 0.5 * nrm.length();
            area_uv += crate::mesh::signed_area_2d(uv, t).abs();
        }
        let mean_normal = normal_sum.normalize_or_zero();
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for t in chart.proper() {
            for &v in t {
                lo = lo.min(q(v));
                hi = hi.max(q(v));
            }
        }
        let size = (hi - lo).max(DVec2::splat(1e-30));
        let pack = (area_uv / (size.x * size.y)).min(1.0);
        let aspect = size.min_element() / size.max_element();
        let long_axis = if size.x >= size.y { 0 } else { 1 };
        let uv_len: Vec<f64> = self
            .edges
            .iter()
            .map(|e| q(e[0]).distance(q(e[1])))
            .collect();
        let len3: Vec<f64> = self
            .edges
            .iter()
            .map(|e| pos(e[0]).distance(pos(e[1])))
            .collect();
        let total_uv: f64 = uv_len.iter().sum::<f64>().max(1e-30);
        let mean_uv = total_uv / n as f64;
        let mean_3d = (len3.iter().sum::<f64>() / n as f64).max(1e-30);
        let axis_share = self
            .edges
            .iter()
            .zip(&uv_len)
            .filter(|(e, _)| axis_deviation(q(e[1]) - q(e[0])) <= AXIS_TOLERANCE)
            .map(|(_, l)| l)
            .sum::<f64>()
            / total_uv;
        let outer = self.outer_loop(uv);
        let loops = self.loops.len() as f64;
        let chains = self.chains(uv);
        let mut node = 0usize;
        for (l, lp) in self.loops.iter().enumerate() {
            let m = lp.len();
            let perim: f64 = (0..m).map(|i| uv_len[node + i]).sum::<f64>().max(1e-30);
            let vtx = |i: isize| lp[i.rem_euclid(m as isize) as usize];
            let turn = |i: isize| {
                let (a, b, c) = (q(vtx(i - 1)), q(vtx(i)), q(vtx(i + 1)));
                let (d1, d2) = (b - a, c - b);
                d1.perp_dot(d2).atan2(d1.dot(d2))
            };
            let turns: Vec<f64> = (0..m as isize).map(turn).collect();
            for i in 0..m {
                let e = node + i;
                let [a, b] = self.edges[e];
                let d = q(b) - q(a);
                let chord = |k: isize| {
                    let k = k.min((m as isize - 1) / 2).max(0);
                    q(vtx(i as isize + 1 + k)) - q(vtx(i as isize - k))
                };
                let max_turn = (-4..=4)
                    .map(|k| turns[(i as isize + k).rem_euclid(m as isize) as usize].abs())
                    .fold(0f64, f64::max);
                let (chain_snapped, chain_share, chain_dev, chain_edges) = chains[e];
                let d3 = (pos(b) - pos(a)).normalize_or_zero();
                let nrm = self.faces[e]
                    .map(|f| {
                        let t = chart.proper()[f as usize];
                        let p = t.map(pos);
                        (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero()
                    })
                    .unwrap_or(DVec3::ZERO);
                let stretch = if len3[e] > 0.0 && uv_len[e] > 0.0 {
                    (uv_len[e] / len3[e]).ln()
                        - 0.5 * (area_uv.max(1e-300) / area3.max(1e-300)).ln()
                } else {
                    0.0
                };
                let along = d.abs();
                let nearest = if along.x >= along.y { 0 } else { 1 };
                let f: [f64; FEATURES] = [
                    axis_deviation(d) / 45.0,
                    axis_deviation(chord(1)) / 45.0,
                    axis_deviation(chord(2)) / 45.0,
                    axis_deviation(chord(4)) / 45.0,
                    axis_deviation(chord(8)) / 45.0,
                    turns[i] / std::f64::consts::PI,
                    turns[(i + 1) % m] / std::f64::consts::PI,
                    max_turn / std::f64::consts::PI,
                    angle[a as usize] / std::f64::consts::PI - 1.0,
                    angle[b as usize] / std::f64::consts::PI - 1.0,
                    (uv_len[e] / mean_uv.max(1e-30) + 1e-3).ln(),
                    (len3[e] / mean_3d + 1e-3).ln(),
                    uv_len[e] / perim,
                    (l == outer) as u8 as f64,
                    loops.ln_1p(),
                    (chart.proper().len() as f64).ln_1p(),
                    (n as f64).ln_1p(),
                    pack,
                    axis_share,
                    aspect,
                    chain_snapped,
                    chain_share,
                    chain_dev,
                    nrm.dot(mean_normal),
                    d3.x.abs(),
                    d3.y.abs(),
                    d3.z.abs(),
                    (nearest == long_axis) as u8 as f64,
                    stretch.clamp(-5.0, 5.0),
                    chain_edges,
                ];
                out.extend(
                    f.iter()
                        .map(|&v| if v.is_finite() { v as f32 } else { 0.0 }),
                );
            }
            node += m;
        }
        out
    }

    /// Per node, the chain of the loop it lies in when the loop is split at corners of more than 30° (as
    /// [`crate::rectify`] splits it): (whether the chain's chord is within 30° of an axis, its share of the
    /// loop's length, its chord's deviation / 45°, log of its edge count).
    fn chains(&self, uv: &[Vec2]) -> Vec<(f64, f64, f64, f64)> {
        let q = |v: u32| uv[v as usize].as_dvec2();
        let mut out = vec![(0.0, 0.0, 1.0, 0.0); self.len()];
        let mut node = 0usize;
        for lp in &self.loops {
            let m = lp.len();
            let corner: Vec<bool> = (0..m)
                .map(|i| {
                    let (a, b, c) = (q(lp[(i + m - 1) % m]), q(lp[i]), q(lp[(i + 1) % m]));
                    let (d1, d2) = (b - a, c - b);
                    d1.perp_dot(d2).atan2(d1.dot(d2)).abs() > 30f64.to_radians()
                })
                .collect();
            let perim: f64 = (0..m)
                .map(|i| q(lp[i]).distance(q(lp[(i + 1) % m])))
                .sum::<f64>();
            let Some(start) = (0..m).find(|&i| corner[i]) else {
                // no corner: the whole loop is one chain that closes on itself
                for i in 0..m {
                    out[node + i] = (0.0, 1.0, 1.0, (m as f64).ln_1p());
                }
                node += m;
                continue;
            };
            let mut i = start;
            loop {
                // chain from corner i to the next corner
                let mut j = (i + 1) % m;
                let mut len = q(lp[i]).distance(q(lp[j]));
                while !corner[j] {
                    let k = (j + 1) % m;
                    len += q(lp[j]).distance(q(lp[k]));
                    j = k;
                }
                let chord = q(lp[j]) - q(lp[i]);
                let dev = axis_deviation(chord);
                let count = (j + m - i - 1) % m + 1;
                let row = (
                    (dev <= 30.0) as u8 as f64,
                    len / perim.max(1e-30),
                    dev / 45.0,
                    (count as f64).ln_1p(),
                );
                for s in 0..count {
                    out[node + (i + s) % m] = row;
                }
                i = j;
                if i == start {
                    break;
                }
            }
            node += m;
        }
        out
    }
}

/// The rotation (radians, in [0, π/2)) of `uv` under which the most boundary length of `graph` lies within
/// [`AXIS_TOLERANCE`] of an axis (candidates: the directions of the 256 longest boundary edges).
pub fn best_axis_frame(graph: &BoundaryGraph, uv: &[Vec2]) -> f64 {
    let dirs: Vec<(f64, f64)> = graph
        .edges
        .iter()
        .filter_map(|e| {
            let d = uv[e[1] as usize].as_dvec2() - uv[e[0] as usize].as_dvec2();
            let l = d.length();
            (l > 0.0 && l.is_finite()).then(|| (d.y.atan2(d.x).to_degrees().rem_euclid(90.0), l))
        })
        .collect();
    let mut cands: Vec<(f64, f64)> = dirs.clone();
    crate::sort::sort_by(&mut cands, |a, b| b.1.total_cmp(&a.1));
    cands.truncate(256);
    let score = |phi: f64| -> f64 {
        dirs.iter()
            .filter(|(a, _)| {
                let r = (a - phi).rem_euclid(90.0);
                r.min(90.0 - r) <= AXIS_TOLERANCE
            })
            .map(|(_, l)| l)
            .sum()
    };
    let mut best = (0.0f64, f64::NEG_INFINITY);
    for &(phi, _) in &cands {
        let s = score(phi);
        if s > best.1 {
            best = (phi, s);
        }
    }
    best.0.to_radians()
}

/// Per node of `graph`, whether the artist's layout `artist` (one UV per chart vertex) has the edge on an axis
/// of its best frame ([`best_axis_frame`]) within `tolerance` degrees; `None` for edges of zero UV length.
pub fn artist_labels(graph: &BoundaryGraph, artist: &[Vec2], tolerance: f64) -> Vec<Option<bool>> {
    let phi = best_axis_frame(graph, artist);
    let rot = DVec2::from_angle(-phi);
    graph
        .edges
        .iter()
        .map(|e| {
            let d = artist[e[1] as usize].as_dvec2() - artist[e[0] as usize].as_dvec2();
            (d.length_squared() > 0.0 && d.is_finite())
                .then(|| axis_deviation(rot.rotate(d)) <= tolerance)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::testmesh;

    #[test]
    fn a_rotated_rectangle_is_straight_all_round_and_a_disk_is_free() {
        let (p, t) = testmesh::grid(6, 3, 0.0);
        let chart = Patch::new(0, &p, &t).unwrap();
        let g = BoundaryGraph::new(&chart);
        assert_eq!(g.len(), 18);
        let r = Vec2::from_angle(0.3);
        let uv: Vec<Vec2> = p.iter().map(|q| r.rotate(q.truncate())).collect();
        assert!((best_axis_frame(&g, &uv) - 0.3).abs() < 1e-4);
        assert!(artist_labels(&g, &uv, AXIS_TOLERANCE)
            .iter()
            .all(|l| *l == Some(true)));
        let f = g.features(&chart, &uv);
        assert_eq!(f.len(), g.len() * FEATURES);
        assert!(f.iter().all(|v| v.is_finite()));
        // neighbours: one and three steps along the loop
        for (e, nb) in g.nbrs.iter().enumerate() {
            assert!(nb.iter().all(|&o| (o as usize) < g.len()));
            assert_eq!(g.edges[nb[1] as usize][0], g.edges[e][1]);
        }
        // a round disk: few edges are on an axis in any frame
        let (p, t) = testmesh::disk(3, 24);
        let chart = Patch::new(0, &p, &t).unwrap();
        let g = BoundaryGraph::new(&chart);
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let straight = artist_labels(&g, &uv, AXIS_TOLERANCE)
            .iter()
            .filter(|l| **l == Some(true))
            .count();
        assert!(straight * 3 <= g.len(), "{straight} of {}", g.len());
    }

    #[test]
    fn deviation_folds_every_direction_onto_0_to_45_degrees() {
        for (d, want) in [
            (DVec2::new(1.0, 0.0), 0.0),
            (DVec2::new(0.0, -2.0), 0.0),
            (DVec2::new(1.0, 1.0), 45.0),
            (DVec2::new(-1.0, 0.0), 0.0),
        ] {
            assert!((axis_deviation(d) - want).abs() < 1e-9, "{d}");
        }
        assert_eq!(axis_deviation(DVec2::ZERO), 45.0);
        let a = 10f64.to_radians();
        assert!((axis_deviation(DVec2::new(a.cos(), a.sin())) - 10.0).abs() < 1e-9);
        assert!((axis_deviation(DVec2::new(-a.sin(), a.cos())) - 10.0).abs() < 1e-9);
    }
}
