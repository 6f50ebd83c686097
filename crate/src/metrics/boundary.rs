//! `S_rect`: how straight the layout's boundary runs between its corners.
//!
//! Steps (METRICS.md): scale the layout so the longest side of its bounding box is 1; boundary edges are UV
//! edges used by exactly one triangle; chain them into loops; split each loop at vertices whose turning angle
//! exceeds 45 degrees; fit a line to each chain's vertices by PCA; RMSE of vertex-to-line distances;
//! chain-length-weighted mean over all chains.
//!
//! Robustness: the chaining never fails. Boundary edges are walked as an undirected graph, each edge exactly
//! once; at a vertex with several unused boundary edges (several loops touching, or an edge used by three
//! faces next to it) the walk prefers an edge leaving in the face winding direction, then the one that turns
//! least. A walk that returns to its start is a closed loop; one that runs out of edges is extended backwards
//! from its start as far as it goes and kept as an open path (its two ends are chain ends). Zero-length
//! boundary edges (coincident UVs) are dropped before angles are measured.
//!
//! Chain conventions: a closed loop with at most one corner is a single chain of all its vertices (each once)
//! whose length is the loop's perimeter; otherwise a chain runs from one corner to the next, both included.

use glam::DVec2;

/// Corner threshold: turning angle above 45 degrees.
const CORNER: f64 = std::f64::consts::FRAC_PI_4;

/// Result of [`s_rect_of`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SRect {
    /// Chain-length-weighted mean RMSE; `NaN` without boundary chains of positive length.
    pub value: f64,
    /// Number of chains that entered the mean.
    pub chains: usize,
}

/// A walked boundary path: UV vertex ids in order, and whether it closes on itself (last joins first).
struct Path {
    verts: Vec<u32>,
    closed: bool,
}

/// Boundary edges (used by exactly one face, self-edges skipped) in face winding order, sorted.
fn boundary_edges(faces: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let n = faces.iter().flatten().max().map_or(0, |&v| v as usize + 1);
    // per first use of an edge, how many faces use it
    let mut uses = vec![0u32; 3 * faces.len()];
    crate::mesh::each_edge_use(faces, n, |_, first| uses[first as usize] += 1);
    let mut edges: Vec<(u32, u32)> = (0..3 * faces.len())
        .filter(|&c| uses[c] == 1)
        .map(|c| (faces[c / 3][c % 3], faces[c / 3][(c % 3 + 1) % 3]))
        .collect();
    crate::sort::sort(&mut edges);
    edges
}

/// Walk the boundary edges into closed loops and open paths, each edge used once.
fn walk(edges: &[(u32, u32)], uv: &dyn Fn(u32) -> DVec2) -> Vec<Path> {
    // per vertex, the edges at it in edge order
    let keys = edges
        .iter()
        .map(|&(a, b)| a.max(b) as usize + 1)
        .max()
        .unwrap_or(0);
    let ends = edges
        .iter()
        .enumerate()
        .flat_map(|(i, &(a, b))| [(a as usize, i as u32), (b as usize, i as u32)]);
    let (start, of) = crate::sort::buckets(keys, ends);
    let at = |v: u32| &of[start[v as usize] as usize..start[v as usize + 1] as usize];
    let mut used = vec![false; edges.len()];
    // Choose the next edge at `cur`, arriving from `prev`; `forward` = walking in face winding direction.
    let pick = |used: &[bool], prev: u32, cur: u32, forward: bool| -> Option<usize> {
        let dir_in = uv(cur) - uv(prev);
        let mut best: Option<(bool, f64, usize)> = None;
        for &e in at(cur) {
            let e = e as usize;
            if used[e] {
                continue;
            }
            let (a, b) = edges[e];
            let other = if a == cur { b } else { a };
            // Edge direction agrees with the walk's direction?
            let agrees = if forward { a == cur } else { b == cur };
            let d = uv(other) - uv(cur);
            let turn = dir_in.perp_dot(d).abs().atan2(dir_in.dot(d));
            let turn = if turn.is_finite() {
                turn
            } else {
                f64::INFINITY
            };
            let better = match best {
                None => true,
                Some((ba, bt, _)) => (agrees && !ba) || (agrees == ba && turn < bt),
            };
            if better {
                best = Some((agrees, turn, e));
            }
        }
        best.map(|b| b.2)
    };
    let other_end = |e: usize, v: u32| {
        let (a, b) = edges[e];
        if a == v {
            b
        } else {
            a
        }
    };
    let mut paths = Vec::new();
    for e0 in 0..edges.len() {
        if used[e0] {
            continue;
        }
        used[e0] = true;
        let (start, first) = edges[e0];
        let mut verts = vec![start, first];
        let (mut prev, mut cur) = (start, first);
        let mut closed = false;
        loop {
            if cur == start {
                closed = true;
                verts.pop();
                break;
            }
            let Some(e) = pick(&used, prev, cur, true) else {
                break;
            };
            used[e] = true;
            let next = other_end(e, cur);
            verts.push(next);
            prev = cur;
            cur = next;
        }
        if !closed {
            // Extend backwards from the start.
            let mut back = Vec::new();
            let (mut prev, mut cur) = (first, start);
            while let Some(e) = pick(&used, prev, cur, false) {
                used[e] = true;
                let next = other_end(e, cur);
                back.push(next);
                prev = cur;
                cur = next;
            }
            if !back.is_empty() {
                back.reverse();
                back.extend(verts);
                verts = back;
            }
        }
        paths.push(Path { verts, closed });
    }
    paths
}

/// RMSE of the points' distances to their PCA line (the principal axis through the centroid).
fn pca_rmse(pts: &[DVec2]) -> f64 {
    let m = pts.len();
    if m < 3 {
        return 0.0;
    }
    let c = pts.iter().copied().sum::<DVec2>() / m as f64;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = *p - c;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    // Principal direction angle; residuals measured directly (no eigenvalue cancellation).
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let n = DVec2::new(-theta.sin(), theta.cos());
    let ss: f64 = pts.iter().map(|p| (*p - c).dot(n).powi(2)).sum();
    (ss / m as f64).sqrt()
}

fn turn_angle(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let (u, v) = (b - a, c - b);
    u.perp_dot(v).abs().atan2(u.dot(v))
}

fn polyline_length(pts: &[DVec2]) -> f64 {
    pts.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

/// `S_rect` of the triangles `faces` over UV vertices `uv` (f64, already validated: indices in range, finite).
pub(crate) fn s_rect_of(uv: &[DVec2], faces: &[[u32; 3]]) -> SRect {
    let none = SRect {
        value: f64::NAN,
        chains: 0,
    };
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for f in faces {
        for &i in f {
            lo = lo.min(uv[i as usize]);
            hi = hi.max(uv[i as usize]);
        }
    }
    let extent = (hi - lo).max_element();
    if !(extent > 0.0 && extent.is_finite()) {
        return none;
    }
    let pos = |i: u32| (uv[i as usize] - lo) / extent;
    let edges = boundary_edges(faces);
    let paths = walk(&edges, &pos);

    let (mut sum_lr, mut sum_l, mut chains) = (0.0, 0.0, 0usize);
    let mut add_chain = |pts: &[DVec2], len: f64| {
        if len > 0.0 && len.is_finite() {
            sum_lr += len * pca_rmse(pts);
            sum_l += len;
            chains += 1;
        }
    };
    for path in &paths {
        let mut pts: Vec<DVec2> = path.verts.iter().map(|&v| pos(v)).collect();
        pts.dedup();
        if path.closed {
            while pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
        }
        let m = pts.len();
        if m < 2 {
            continue;
        }
        if path.closed {
            let corners: Vec<usize> = (0..m)
                .filter(|&i| turn_angle(pts[(i + m - 1) % m], pts[i], pts[(i + 1) % m]) > CORNER)
                .collect();
            if corners.len() <= 1 {
                let s = corners.first().copied().unwrap_or(0);
                let ring: Vec<DVec2> = (0..m).map(|k| pts[(s + k) % m]).collect();
                let len = polyline_length(&ring) + (ring[0] - ring[m - 1]).length();
                add_chain(&ring, len);
            } else {
                for w in 0..corners.len() {
                    let (s, e) = (corners[w], corners[(w + 1) % corners.len()]);
                    let span = (e + m - s) % m;
                    let chain: Vec<DVec2> = (0..=span).map(|k| pts[(s + k) % m]).collect();
                    add_chain(&chain, polyline_length(&chain));
                }
            }
        } else {
            let mut s = 0;
            for i in 1..m {
                let end = i == m - 1;
                if end || turn_angle(pts[i - 1], pts[i], pts[i + 1]) > CORNER {
                    let chain = &pts[s..=i];
                    add_chain(chain, polyline_length(chain));
                    s = i;
                }
            }
        }
    }
    if sum_l > 0.0 {
        SRect {
            value: sum_lr / sum_l,
            chains,
        }
    } else {
        none
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_of_collinear_and_known_points() {
        let line: Vec<DVec2> = (0..5)
            .map(|i| DVec2::new(i as f64, 2.0 * i as f64))
            .collect();
        assert!(pca_rmse(&line) < 1e-15);
        // (0,0), (1,h), (2,0): principal axis x, residuals -h/3, 2h/3, -h/3 -> RMSE h sqrt(2)/3
        let h = 0.3;
        let r = pca_rmse(&[DVec2::ZERO, DVec2::new(1.0, h), DVec2::new(2.0, 0.0)]);
        assert!((r - h * 2f64.sqrt() / 3.0).abs() < 1e-15);
    }

    #[test]
    fn bow_tie_walks_without_error() {
        // Two triangles touching at vertex 0 (a non-manifold boundary vertex): all 6 edges are walked.
        let uv = [
            DVec2::ZERO,
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(-1.0, 0.0),
            DVec2::new(-1.0, -1.0),
        ];
        let faces = [[0, 1, 2], [0, 3, 4]];
        let edges = boundary_edges(&faces);
        assert_eq!(edges.len(), 6);
        let paths = walk(&edges, &|i| uv[i as usize]);
        let walked: usize = paths
            .iter()
            .map(|p| p.verts.len() - usize::from(!p.closed))
            .sum();
        assert_eq!(walked, 6);
        let s = s_rect_of(&uv, &faces);
        assert_eq!(s.chains, 6);
        assert_eq!(s.value, 0.0);
    }

    #[test]
    fn open_path_from_a_non_manifold_edge() {
        // Three triangles on edge (0,1): it is used 3 times, not a boundary edge; the rest are. Vertices 0 and
        // 1 then have boundary degree 3 and the walk leaves an open path; nothing panics.
        let uv = [
            DVec2::ZERO,
            DVec2::new(1.0, 0.0),
            DVec2::new(0.5, 1.0),
            DVec2::new(0.5, -1.0),
            DVec2::new(0.5, 0.5),
        ];
        let faces = [[0, 1, 2], [1, 0, 3], [0, 1, 4]];
        let edges = boundary_edges(&faces);
        assert_eq!(edges.len(), 6);
        let paths = walk(&edges, &|i| uv[i as usize]);
        let walked: usize = paths
            .iter()
            .map(|p| p.verts.len() - usize::from(!p.closed))
            .sum();
        assert_eq!(walked, 6);
        assert!(s_rect_of(&uv, &faces).value.is_finite());
    }
}
