//! Exact overlap: `(sum |A(T_i)| - A(union T_i)) / sum |A(T_i)|` with the union from `i_overlay`.
//!
//! The triangles are snapped to an integer grid first (i_overlay's boolean engine is integer): the layout's
//! bounding box is mapped onto `[0, 2^29]` by a power-of-two scale, which is finer than the f32 spacing of UVs
//! in `[0, 1]` (2^-24), so distinct UV vertices stay distinct and shared ones stay shared. Both the triangle
//! areas and the union area are then computed exactly in integers on that grid, which makes the overlap of a
//! layout without overlaps exactly 0 (no floating-point residue). Every triangle is oriented counter-clockwise,
//! the union is taken with the non-zero fill rule, and the area of each result shape is its outer contour minus
//! its holes.
//!
//! Speed: a layout whose triangles' interiors are pairwise disjoint (every packed unwrap: islands apart, no
//! flips, no self-overlap) has a union of exactly the triangles' summed area, so it is first checked for
//! that: triangles are bucketed in a uniform grid of about one cell per triangle, and each pair whose boxes
//! overlap is tested exactly in integers for a separating edge line (two convex polygons have disjoint
//! interiors exactly when the line through an edge of one has the other weakly on its outside). Only a
//! layout with an overlapping pair (or too many triangles per cell to bucket cheaply) goes on to the union.
//! The union is built divide-and-conquer (batches of spatially close triangles in Z-order, then pairwise
//! merges of the partial unions), so a layout that overlaps everywhere costs about its union's boundary per
//! level rather than all pairwise edge crossings at once. Measured (dev profile, i_overlay at opt-level 3):
//! a clean 20,000-triangle grid about 20 ms, a 20,000-triangle soup of random full-size triangles under 1 s.

use glam::DVec2;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay::{Overlay, ShapeType};
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::i_float::int::point::IntPoint;
use i_overlay::i_shape::int::shape::IntShapes;

/// Grid extent: the bounding box's longest side maps to at most `2^GRID_BITS` units (i_overlay's i32 engine
/// accepts coordinates up to `2^30`).
const GRID_BITS: i32 = 29;

/// Triangles per batch of the divide-and-conquer union.
const LEAF: usize = 16;

/// Interleave the bits of two 16-bit values (Z-order), for a spatially coherent triangle order.
fn morton(x: u32, y: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = (v & 0xffff) as u64;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        v = (v | (v << 1)) & 0x5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

/// Twice the signed area of an integer polygon (shoelace, exact).
fn area2(c: &[IntPoint<i32>]) -> i128 {
    let n = c.len();
    let mut s: i128 = 0;
    for i in 0..n {
        let (p, q) = (c[i], c[(i + 1) % n]);
        s += p.x as i128 * q.y as i128 - q.x as i128 * p.y as i128;
    }
    s
}

/// A snapped triangle: its Z-order key and its corners on the grid, counter-clockwise.
type Snapped = (u64, [IntPoint<i32>; 3]);

/// Union area and summed triangle area (both doubled, in grid units²) of the triangles.
fn union_and_sum(tris: &[[DVec2; 3]]) -> (i128, i128) {
    let (snapped, sum) = snap_all(tris);
    if sum == 0 {
        return (0, 0);
    }
    if interiors_disjoint(&snapped) {
        return (sum, sum);
    }
    (union_of(snapped), sum)
}

/// The triangles with area on the grid (see the module docs), and their summed area (doubled).
fn snap_all(tris: &[[DVec2; 3]]) -> (Vec<Snapped>, i128) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for t in tris {
        for p in t {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    let extent = (hi - lo).max_element();
    if !(extent > 0.0 && extent.is_finite()) {
        return (Vec::new(), 0);
    }
    // Largest power of two with extent * scale <= 2^GRID_BITS.
    let scale = ((GRID_BITS as f64) - extent.log2()).floor().exp2();
    let snap = |p: DVec2| {
        let q = ((p - lo) * scale).round();
        IntPoint::new(q.x as i32, q.y as i32)
    };
    let mut snapped: Vec<Snapped> = Vec::with_capacity(tris.len());
    let mut sum: i128 = 0;
    for t in tris {
        let mut c = [snap(t[0]), snap(t[1]), snap(t[2])];
        let a = area2(&c);
        if a == 0 {
            continue;
        }
        if a < 0 {
            c.swap(1, 2);
        }
        sum += a.abs();
        let cx = (c[0].x as i64 + c[1].x as i64 + c[2].x as i64) / 3;
        let cy = (c[0].y as i64 + c[1].y as i64 + c[2].y as i64) / 3;
        snapped.push((morton((cx >> 14) as u32, (cy >> 14) as u32), c));
    }
    (snapped, sum)
}

/// The union's area (doubled, grid units²) of the triangles (grid points, counter-clockwise).
fn union_of(mut snapped: Vec<Snapped>) -> i128 {
    // Divide and conquer: union spatially coherent batches, then merge the partial unions pairwise. Crossings
    // inside a partial union are resolved once and never seen again, so a heavily overlapping layout costs
    // about its union's boundary per level instead of all pairwise edge crossings at once.
    crate::sort::sort_by_key(&mut snapped, |e| e.0);
    let mut parts: Vec<IntShapes<i32>> = snapped
        .chunks(LEAF)
        .map(|chunk| {
            let mut overlay = Overlay::<i32>::new(3 * chunk.len());
            for (_, c) in chunk {
                overlay.add_contour(c, ShapeType::Subject);
            }
            overlay.overlay(OverlayRule::Subject, FillRule::NonZero)
        })
        .collect();
    while parts.len() > 1 {
        let mut merged = Vec::with_capacity(parts.len().div_ceil(2));
        let mut it = parts.into_iter();
        while let Some(a) = it.next() {
            match it.next() {
                None => merged.push(a),
                Some(b) => {
                    let cap = a.iter().chain(&b).flatten().map(Vec::len).sum();
                    let mut overlay = Overlay::<i32>::new(cap);
                    for contour in a.iter().chain(&b).flatten() {
                        overlay.add_contour(contour, ShapeType::Subject);
                    }
                    merged.push(overlay.overlay(OverlayRule::Subject, FillRule::NonZero));
                }
            }
        }
        parts = merged;
    }
    let shapes = parts.pop().unwrap_or_default();
    let mut union: i128 = 0;
    for shape in &shapes {
        for (k, contour) in shape.iter().enumerate() {
            let a = area2(contour).abs();
            if k == 0 {
                union += a;
            } else {
                union -= a;
            }
        }
    }
    union
}

/// Twice the signed area of the triangle `p q r` (positive counter-clockwise), exact for grid points.
fn orient(p: IntPoint<i32>, q: IntPoint<i32>, r: IntPoint<i32>) -> i64 {
    (q.x as i64 - p.x as i64) * (r.y as i64 - p.y as i64)
        - (q.y as i64 - p.y as i64) * (r.x as i64 - p.x as i64)
}

/// Whether the line through an edge of `t` (counter-clockwise) has all of `u` weakly on its outside.
fn separates(t: &[IntPoint<i32>; 3], u: &[IntPoint<i32>; 3]) -> bool {
    (0..3).any(|k| {
        let (p, q) = (t[k], t[(k + 1) % 3]);
        u.iter().all(|&r| orient(p, q, r) <= 0)
    })
}

/// Grid cells a triangle's box covers, on average over the triangles (or over the cells, where those are
/// more), above which [`interiors_disjoint`] gives up: a layout of many large triangles across one another,
/// whose overlap the union finds sooner. Its square is the bound on the pairs met in the cells per triangle.
const MAX_PER_CELL: usize = 16;

/// Whether the triangles (grid points, counter-clockwise, with area) have pairwise disjoint interiors, so
/// that their union's area is their summed area. `false` also when bucketing them would cost too much.
fn interiors_disjoint(tris: &[Snapped]) -> bool {
    let n = tris.len();
    if n < 2 {
        return true;
    }
    let boxes: Vec<[i32; 4]> = tris
        .iter()
        .map(|(_, c)| {
            let xs = [c[0].x, c[1].x, c[2].x];
            let ys = [c[0].y, c[1].y, c[2].y];
            [
                xs.into_iter().min().unwrap_or(0),
                ys.into_iter().min().unwrap_or(0),
                xs.into_iter().max().unwrap_or(0),
                ys.into_iter().max().unwrap_or(0),
            ]
        })
        .collect();
    let hi = boxes
        .iter()
        .fold(1i64, |m, b| m.max(b[2] as i64).max(b[3] as i64));
    let side = ((n as f64).sqrt().ceil() as i64).clamp(1, 4096);
    let cell = (hi / side + 1).max(1);
    let at = |v: i32| ((v as i64 / cell) as usize).min(side as usize - 1);
    // per cell, the triangles whose boxes touch it
    let cells = (side * side) as usize;
    let span = |b: &[i32; 4]| (at(b[0])..=at(b[2]), at(b[1])..=at(b[3]));
    let total: usize = boxes
        .iter()
        .map(|b| {
            let (xs, ys) = span(b);
            xs.count() * ys.count()
        })
        .sum();
    if total > MAX_PER_CELL * n.max(cells) {
        return false;
    }
    let touching = boxes.iter().enumerate().flat_map(|(i, b)| {
        let (xs, ys) = span(b);
        ys.flat_map(move |y| xs.clone().map(move |x| (y * side as usize + x, i as u32)))
    });
    let (count, members) = crate::sort::buckets(cells, touching);
    // pairs met in the cells: a layout crowded into a few cells (a tiny island beside a huge one) gives up
    let mut budget = MAX_PER_CELL * MAX_PER_CELL * n;
    for c in 0..cells {
        let list = &members[count[c] as usize..count[c + 1] as usize];
        let pairs = list.len() * list.len().saturating_sub(1) / 2;
        if pairs > budget {
            return false;
        }
        budget -= pairs;
        for (k, &i) in list.iter().enumerate() {
            let a = &boxes[i as usize];
            for &j in &list[k + 1..] {
                let b = &boxes[j as usize];
                // boxes that only touch (or miss) cannot overlap inside
                let (lx, ly) = (a[0].max(b[0]), a[1].max(b[1]));
                if lx >= a[2].min(b[2]) || ly >= a[3].min(b[3]) {
                    continue;
                }
                // each pair once: in the cell of its boxes' common corner
                if at(lx) + at(ly) * side as usize != c {
                    continue;
                }
                let (t, u) = (&tris[i as usize].1, &tris[j as usize].1);
                if !separates(t, u) && !separates(u, t) {
                    return false;
                }
            }
        }
    }
    true
}

/// Overlap fraction of a set of UV triangles (orientation ignored); `NaN` when their total area is zero.
pub(crate) fn overlap_of(tris: &[[DVec2; 3]]) -> f64 {
    let (union, sum) = union_and_sum(tris);
    if sum <= 0 {
        return f64::NAN;
    }
    let excess = (sum - union).max(0);
    (excess as f64 / sum as f64).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> [[DVec2; 3]; 2] {
        let (a, b, c, d) = (
            DVec2::new(x, y),
            DVec2::new(x + s, y),
            DVec2::new(x + s, y + s),
            DVec2::new(x, y + s),
        );
        [[a, b, c], [a, c, d]]
    }

    #[test]
    fn union_of_a_square_with_a_hole() {
        // A 3x3 block of unit squares without the middle one: union 8, no overlap; the result has a hole.
        let mut tris = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                if (i, j) != (1, 1) {
                    tris.extend(square(i as f64, j as f64, 1.0));
                }
            }
        }
        let (u, s) = union_and_sum(&tris);
        assert_eq!(u, s, "no overlap");
        assert_eq!(overlap_of(&tris), 0.0);
        // Add a triangle covering the hole exactly, clockwise: it fills the hole without overlap.
        let h = square(1.0, 1.0, 1.0);
        tris.push([h[0][0], h[0][2], h[0][1]]);
        tris.push(h[1]);
        assert_eq!(overlap_of(&tris), 0.0);
        // Once more: the middle square is covered twice, 1 of 10 units in excess.
        tris.extend(square(1.0, 1.0, 1.0));
        assert!((overlap_of(&tris) - 0.1).abs() < 1e-15);
    }

    /// The check for disjoint interiors says yes exactly when the union has the triangles' summed area: on
    /// packed grids (shared edges and corners, islands touching), on grids with one triangle moved, turned or
    /// doubled, and on random triangles large and small.
    #[test]
    fn disjoint_interiors_are_found_exactly_when_the_union_is_the_sum() {
        let mut rng = crate::learned::Rng::new(5);
        let mut next = move || rng.uniform() as f64;
        let (mut disjoint, mut overlapping) = (0, 0);
        for case in 0..300 {
            let mut tris: Vec<[DVec2; 3]> = Vec::new();
            let n = 2 + case % 9;
            if case % 3 < 2 {
                // islands: n×n grids of squares side by side, touching at their borders
                for isl in 0..3 {
                    let o = DVec2::new(isl as f64 * n as f64, (case % 4) as f64 * 0.5);
                    for i in 0..n {
                        for j in 0..n {
                            tris.extend(square(o.x + i as f64, o.y + j as f64, 1.0));
                        }
                    }
                }
                let k = (next() * tris.len() as f64) as usize % tris.len();
                match case % 5 {
                    0 => {}
                    1 => tris.push(tris[k]),
                    2 => tris[k][0] += DVec2::new(next() - 0.5, next() - 0.5) * 0.6,
                    3 => {
                        let t = tris[k];
                        tris[k] = [t[0], t[2], t[1]];
                    }
                    _ => tris[k] = tris[k].map(|p| p + DVec2::splat(next() * 2.0)),
                }
            } else {
                let size = if case % 2 == 0 { 0.05 } else { 0.5 };
                for _ in 0..n * 3 {
                    let a = DVec2::new(next(), next());
                    tris.push([
                        a,
                        a + DVec2::new(next(), next()) * size,
                        a + DVec2::new(-next(), next()) * size,
                    ]);
                }
            }
            let (snapped, sum) = snap_all(&tris);
            let fast = interiors_disjoint(&snapped);
            let union = union_of(snapped);
            assert!(union <= sum, "case {case}");
            assert_eq!(fast, union == sum, "case {case}: union {union}, sum {sum}");
            if fast {
                disjoint += 1;
            } else {
                overlapping += 1;
            }
        }
        assert!(
            disjoint > 50 && overlapping > 50,
            "{disjoint} disjoint, {overlapping} overlapping"
        );
    }

    /// A tiny grid of 20,000 triangles in one corner of a huge triangle's box: every small triangle in one
    /// cell is too many pairs, so the union decides, and the overlap is still exact (none).
    #[test]
    fn a_crowded_layout_goes_to_the_union() {
        let mut tris: Vec<[DVec2; 3]> = Vec::new();
        for i in 0..100 {
            for j in 0..100 {
                tris.extend(square(i as f64 * 1e-4, j as f64 * 1e-4, 1e-4));
            }
        }
        let far = DVec2::splat(10.0);
        tris.push([far, far + DVec2::X, far + DVec2::Y]);
        let (snapped, sum) = snap_all(&tris);
        assert!(!interiors_disjoint(&snapped), "too crowded to bucket");
        assert_eq!(union_of(snapped), sum);
        assert_eq!(overlap_of(&tris), 0.0);
    }

    #[test]
    fn empty_and_degenerate() {
        assert!(overlap_of(&[]).is_nan());
        let z = DVec2::ZERO;
        assert!(overlap_of(&[[z, DVec2::X, 2.0 * DVec2::X]]).is_nan());
    }
}
