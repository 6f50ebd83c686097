//! Axis alignment: rotate a chart so its minimum-area bounding rectangle is axis-aligned.
//!
//! The minimum-area rectangle has a side on an edge of the convex hull (Freeman & Shapira 1975), so rotating
//! calipers over the hull edges (Andrew's monotone chain, O(n log n), then O(h)) find it. Each hull edge
//! gives a rotation that makes it horizontal; rotations differing by multiples of 90 degrees give the same
//! box, so the angle is reduced into `(-45, 45]` degrees, and among (near-)equal boxes (relative area within
//! `1e-6`) the smallest absolute angle wins, then the positive one: the choice is deterministic.

use glam::{DVec2, Vec2};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Areas within this relative margin of the minimum count as ties.
const TIE_REL: f64 = 1e-6;

/// The counter-clockwise rotation (radians, in `(-pi/4, pi/4]`) that makes the minimum-area bounding
/// rectangle of `points` axis-aligned.
///
/// Non-finite points are ignored; with fewer than two distinct finite points the answer is `0`. For
/// collinear points the rectangle is the segment itself (zero area), made horizontal or vertical.
pub fn min_area_rect_angle(points: &[Vec2]) -> f64 {
    let hull = convex_hull(points);
    let h = hull.len();
    if h < 2 {
        return 0.0;
    }
    let dot = |a: DVec2, b: DVec2| a.dot(b);
    // For every hull edge: (area, reduced angle).
    let mut cands: Vec<(f64, f64)> = Vec::with_capacity(h);
    let (mut j, mut k, mut l) = (0usize, 0usize, 0usize);
    for i in 0..h {
        let e = hull[(i + 1) % h] - hull[i];
        let len = e.length();
        if !(len > 0.0) {
            continue;
        }
        let u = e / len;
        let v = u.perp();
        if i == 0 {
            // Full scans for the first edge, then the calipers only move forward.
            let arg = |f: &dyn Fn(DVec2) -> f64, max: bool| {
                (0..h)
                    .max_by(|&a, &b| {
                        let (fa, fb) = (f(hull[a]), f(hull[b]));
                        if max {
                            fa.total_cmp(&fb)
                        } else {
                            fb.total_cmp(&fa)
                        }
                    })
                    .unwrap_or(0)
            };
            j = arg(&|p| dot(p, u), true);
            k = arg(&|p| dot(p, v), true);
            l = arg(&|p| dot(p, u), false);
        } else {
            let advance = |mut m: usize, f: &dyn Fn(DVec2) -> f64| {
                for _ in 0..h {
                    let nx = (m + 1) % h;
                    if f(hull[nx]) > f(hull[m]) {
                        m = nx;
                    } else {
                        break;
                    }
                }
                m
            };
            j = advance(j, &|p| dot(p, u));
            k = advance(k, &|p| dot(p, v));
            l = advance(l, &|p| -dot(p, u));
        }
        let width = dot(hull[j], u) - dot(hull[l], u);
        let height = dot(hull[k], v) - dot(hull[i], v);
        let area = width.max(0.0) * height.max(0.0);
        cands.push((area, reduce(-u.y.atan2(u.x))));
    }
    pick(&cands)
}

/// Reduce an angle modulo 90 degrees into `(-pi/4, pi/4]`.
fn reduce(a: f64) -> f64 {
    let mut r = a - FRAC_PI_2 * (a / FRAC_PI_2).round();
    if r <= -FRAC_PI_4 {
        r += FRAC_PI_2;
    }
    if r > FRAC_PI_4 {
        r -= FRAC_PI_2;
    }
    r
}

/// Smallest area; among ties the smallest |angle|, then the positive one.
fn pick(cands: &[(f64, f64)]) -> f64 {
    let Some(min) = cands.iter().map(|c| c.0).min_by(f64::total_cmp) else {
        return 0.0;
    };
    let tol = min * TIE_REL + f64::MIN_POSITIVE;
    cands
        .iter()
        .filter(|c| c.0 <= min + tol)
        .map(|c| c.1)
        .min_by(|a, b| a.abs().total_cmp(&b.abs()).then(b.total_cmp(a)))
        .unwrap_or(0.0)
}

/// Convex hull of the finite points, counter-clockwise, without collinear points.
fn convex_hull(points: &[Vec2]) -> Vec<DVec2> {
    let mut p: Vec<DVec2> = points
        .iter()
        .filter(|q| q.is_finite())
        .map(|q| q.as_dvec2())
        .collect();
    crate::sort::sort_by(&mut p, |a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * p.len());
    for &q in &p {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    let lower = hull.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    hull.pop();
    hull
}

/// Rotate `uv` about its centroid so its minimum-area bounding rectangle is axis-aligned.
///
/// The rotation is [`min_area_rect_angle`] (the smallest one that aligns the box). All finite points count
/// (the flatteners place unused vertices inside the chart's hull, so they do not change the box); non-finite
/// points are left as they are.
pub fn align_to_axes(uv: &mut [Vec2]) {
    let r = min_area_rect_angle(uv);
    if r == 0.0 {
        return;
    }
    let (mut c, mut cnt) = (DVec2::ZERO, 0usize);
    for p in uv.iter().filter(|p| p.is_finite()) {
        c += p.as_dvec2();
        cnt += 1;
    }
    if cnt == 0 {
        return;
    }
    let c = c / cnt as f64;
    let rot = DVec2::from_angle(r);
    for p in uv.iter_mut().filter(|p| p.is_finite()) {
        *p = (c + rot.rotate(p.as_dvec2() - c)).as_vec2();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bbox_area(p: &[Vec2]) -> f64 {
        let (lo, hi) = p
            .iter()
            .fold((Vec2::MAX, Vec2::MIN), |(l, h), u| (l.min(*u), h.max(*u)));
        let d = (hi - lo).as_dvec2();
        d.x * d.y
    }

    fn rectangle(w: f32, h: f32, angle: f32) -> Vec<Vec2> {
        let rot = Vec2::from_angle(angle);
        let mut p = vec![];
        for i in 0..=4 {
            for j in 0..=3 {
                let q = Vec2::new(w * i as f32 / 4.0, h * j as f32 / 3.0) - Vec2::new(w, h) * 0.5;
                p.push(rot.rotate(q) + Vec2::new(3.0, -1.0));
            }
        }
        p
    }

    #[test]
    fn rotated_rectangle_becomes_axis_aligned() {
        for angle in [0.3f32, -0.7, 1.2, 2.9, -2.0] {
            let mut p = rectangle(4.0, 1.5, angle);
            align_to_axes(&mut p);
            let a = bbox_area(&p);
            assert!((a - 6.0).abs() < 1e-4, "angle {angle}: bbox area {a}");
        }
        // the smallest rotation: a rectangle tilted by 0.3 rad is turned back by 0.3 rad
        let r = min_area_rect_angle(&rectangle(4.0, 1.5, 0.3));
        assert!((r + 0.3).abs() < 1e-6, "{r}");
        let r = min_area_rect_angle(&rectangle(4.0, 1.5, 1.2));
        assert!(
            (r - (std::f64::consts::FRAC_PI_2 - 1.2)).abs() < 1e-6,
            "{r}"
        );
    }

    #[test]
    fn aligned_input_is_untouched_and_ties_are_deterministic() {
        let mut p = rectangle(2.0, 1.0, 0.0);
        let q = p.clone();
        assert!(min_area_rect_angle(&p).abs() < 1e-7);
        align_to_axes(&mut p);
        for (a, b) in p.iter().zip(&q) {
            assert!((*a - *b).length() < 1e-5);
        }
        // a square at 45 degrees: +pi/4 and -pi/4 are equivalent, +pi/4 is chosen
        let d = [Vec2::X, Vec2::Y, -Vec2::X, -Vec2::Y];
        let r = min_area_rect_angle(&d);
        assert!((r - std::f64::consts::FRAC_PI_4).abs() < 1e-7, "{r}");
    }

    #[test]
    fn calipers_agree_with_brute_force() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 33) as f64 / (1u64 << 31) as f64) as f32
        };
        for _ in 0..20 {
            let p: Vec<Vec2> = (0..60)
                .map(|_| Vec2::new(rnd() * 3.0, rnd() + rnd() * 0.5))
                .collect();
            let hull = convex_hull(&p);
            let best = (0..hull.len())
                .map(|i| {
                    let e = hull[(i + 1) % hull.len()] - hull[i];
                    let mut q = p.clone();
                    let rot = DVec2::from_angle(-e.y.atan2(e.x));
                    for x in &mut q {
                        *x = rot.rotate(x.as_dvec2()).as_vec2();
                    }
                    bbox_area(&q)
                })
                .fold(f64::MAX, f64::min);
            let mut q = p.clone();
            align_to_axes(&mut q);
            assert!(
                (bbox_area(&q) - best).abs() < 1e-4 * best,
                "{} vs {best}",
                bbox_area(&q)
            );
        }
    }

    #[test]
    fn degenerate_point_sets_do_not_panic() {
        assert_eq!(min_area_rect_angle(&[]), 0.0);
        assert_eq!(min_area_rect_angle(&[Vec2::ONE]), 0.0);
        assert_eq!(min_area_rect_angle(&[Vec2::NAN, Vec2::INFINITY]), 0.0);
        let mut seg = vec![
            Vec2::ZERO,
            Vec2::new(1.0, 1.0),
            Vec2::new(2.0, 2.0),
            Vec2::NAN,
        ];
        align_to_axes(&mut seg);
        assert!(seg[..3].iter().all(|p| p.is_finite()));
        assert!(bbox_area(&seg[..3]) < 1e-6);
        assert!(seg[3].is_nan());
        let mut same = vec![Vec2::ONE; 5];
        align_to_axes(&mut same);
        assert!(same.iter().all(|p| *p == Vec2::ONE));
    }
}
