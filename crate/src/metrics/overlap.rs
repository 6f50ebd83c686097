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
//! Speed: the union is built divide-and-conquer (batches of spatially close triangles in Z-order, then pairwise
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

/// Union area and summed triangle area (both doubled, in grid units²) of the triangles.
fn union_and_sum(tris: &[[DVec2; 3]]) -> (i128, i128) {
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
        return (0, 0);
    }
    // Largest power of two with extent * scale <= 2^GRID_BITS.
    let scale = ((GRID_BITS as f64) - extent.log2()).floor().exp2();
    let snap = |p: DVec2| {
        let q = ((p - lo) * scale).round();
        IntPoint::new(q.x as i32, q.y as i32)
    };
    let mut snapped: Vec<(u64, [IntPoint<i32>; 3])> = Vec::with_capacity(tris.len());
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
    if sum == 0 {
        return (0, 0);
    }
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
    (union, sum)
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

    #[test]
    fn empty_and_degenerate() {
        assert!(overlap_of(&[]).is_nan());
        let z = DVec2::ZERO;
        assert!(overlap_of(&[[z, DVec2::X, 2.0 * DVec2::X]]).is_nan());
    }
}
