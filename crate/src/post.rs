//! The validity guarantee: after any flattener, every chart is free of flipped triangles and of
//! self-overlap.
//!
//! Where it sits: between flattening (LSCM, rectification, a learned model) and packing; [`crate::unwrap`]
//! calls [`finalize`] on every flattened chart when [`crate::UnwrapOptions::validate`] is set, and turns each
//! repair into a warning naming the chart.
//!
//! | item | what |
//! |---|---|
//! | [`check`] → [`Validity`] | exact counts: flipped and degenerate triangles, boundary crossings, extra positively oriented loops |
//! | [`finalize`] → [`FinalizeReport`] | detect, then repair in order: interior re-solve, disk fallback |
//! | [`disk_map`] | the fallback itself: outer loop on a circle, holes closed by virtual fans, harmonic interior |
//!
//! **Exact tests.** Every orientation is exact on the f32 UVs themselves: the f64 determinant with Shewchuk's
//! error bound, and an i128 determinant over the coordinates' common power of two when that bound does not
//! decide (see `orient`). A triangle is *flipped* when its orientation is non-zero and
//! opposite to the chart's majority (the sign of the total signed UV area), *degenerate* when it is zero.
//! Boundary segments (every loop, outer and inner; consecutive vertices at one point merged, since a
//! zero-length edge covers nothing) are bucketed in a uniform grid; each pair sharing a cell is tested once
//! (in the cell holding the lower-left corner of their boxes' intersection). Two segments that are not
//! consecutive must not touch at all; two consecutive segments must not fold back onto each other; a loop
//! that collapses to fewer than three points counts as a crossing.
//!
//! **Why these checks suffice.** For a triangulated surface with boundary mapped piecewise linearly, the number
//! of preimages of a generic point `y` equals the sum over triangles covering it, `sum_i w_i(y)` over the
//! boundary loops' winding numbers when every triangle has the majority orientation. If every loop is a simple
//! curve, the loops are pairwise disjoint, and at most one of them winds the majority way (the outer loop; the
//! holes wind the other way), each winding number is 0 or ±1 and at most one is +1, so every point has at most
//! one preimage: the chart does not overlap itself (exact overlap 0). [`Validity::is_valid`] is that condition.
//!
//! **Repairs, in order** ([`finalize`]):
//! 1. *Interior re-solve* (only when the boundary is valid and some triangles flip): the boundary loops keep
//!    their UVs; the vertices within `r` rings of a flipped triangle are re-solved with the fixed-boundary
//!    harmonic map (mean-value weights), `r` = 1, 2, 4, 8, then the whole interior (mean-value, then cotangent
//!    weights); the first valid result is kept. Floater (2003): mean-value weights are positive, so for a disk
//!    whose fixed boundary is a *convex* polygon (strictly convex, or convex with no interior edge joining two
//!    boundary vertices of one straight side) the map is an embedding. For a simple but non-convex boundary there
//!    is no such guarantee (a positive-weight map can fold there), and for a disk with holes the holes' free
//!    vertices get natural boundary conditions that guarantee nothing: hence the check after each solve.
//! 2. *Disk fallback* (the boundary crosses itself, or flips remain): [`disk_map`], whose circle boundary is
//!    strictly convex, so with mean-value weights it is an embedding by Tutte/Floater. It is mirrored when the
//!    input chart was (majority orientation kept) and scaled to the chart's 3D area.
//!
//! Every function takes the chart as a [`Patch`]; one from [`Patch::surface`] is enough (the chart need not
//! flatten), and errors name the patch's chart.
//!
//! ```
//! use dreamuv::post::{check, finalize, FinalizeOptions, Repair};
//! use dreamuv::Patch;
//! use glam::{Vec2, Vec3};
//! // A square of two triangles with one corner dragged across the diagonal: one triangle flips.
//! let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
//! let t = [[0, 1, 2], [0, 2, 3]];
//! let chart = Patch::new(0, &p, &t).unwrap();
//! let mut uv = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::new(0.8, 0.2)];
//! assert!(!check(&chart, &uv).unwrap().is_valid());
//! let r = finalize(&chart, &mut uv, &FinalizeOptions::default()).unwrap();
//! assert_eq!(r.repair, Repair::FellBackToDisk);
//! assert!(r.after.is_valid());
//! ```

use glam::{DVec2, DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::charts::Patch;
use crate::classic::{self, HarmonicWeights};
use crate::{Error, Result};

/// At most this many boundary crossings are counted (the count is "at least" beyond it).
pub const MAX_CROSSINGS: usize = 10_000;

/// Boundaries of at most this many segments are tested pair by pair; longer ones through a grid of cells.
const SMALL_LOOPS: usize = 32;

/// Ring radii of the local interior re-solve, before the whole interior is tried.
const RINGS: [usize; 4] = [1, 2, 4, 8];

/// Exact validity counts of one chart's UVs (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Validity {
    /// Vertices used by a triangle whose UV is not finite (when non-zero, the other counts are not computed).
    pub non_finite: usize,
    /// Triangles with non-zero orientation opposite to the chart's majority.
    pub flipped: usize,
    /// Triangles with exactly zero orientation (no area; they cannot cause overlap).
    pub degenerate: usize,
    /// Pairs of boundary segments that touch where they must not (capped at [`MAX_CROSSINGS`]).
    pub crossings: usize,
    /// Boundary loops winding the majority way beyond the first (0 for a valid layout).
    pub extra_positive_loops: usize,
}

impl Validity {
    /// No flip, a simple boundary, holes winding against the outer loop: the chart cannot overlap itself.
    pub fn is_valid(&self) -> bool {
        self.non_finite == 0
            && self.flipped == 0
            && self.crossings == 0
            && self.extra_positive_loops == 0
    }

    /// The boundary part of the condition: finite, loops simple, disjoint and wound correctly.
    pub fn boundary_ok(&self) -> bool {
        self.non_finite == 0 && self.crossings == 0 && self.extra_positive_loops == 0
    }
}

/// What [`finalize`] did to a chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Repair {
    /// The chart was valid; its UVs are untouched.
    #[default]
    None,
    /// The boundary was kept and (part of) the interior re-solved.
    InteriorResolved,
    /// The chart was replaced by [`disk_map`].
    FellBackToDisk,
}

/// Options for [`finalize`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FinalizeOptions {
    /// Try the interior re-solve (repair 1) before the disk fallback. Default true.
    pub interior: bool,
    /// Fall back to [`disk_map`] when the chart is still invalid (repair 2). Default true.
    pub disk_fallback: bool,
}

impl FinalizeOptions {
    /// Repair inside the chart's own boundary only (no disk fallback): for layouts whose boundary must stay,
    /// such as a learned sample or a packed island.
    pub const INTERIOR_ONLY: FinalizeOptions = FinalizeOptions {
        interior: true,
        disk_fallback: false,
    };
}

impl Default for FinalizeOptions {
    fn default() -> Self {
        FinalizeOptions {
            interior: true,
            disk_fallback: true,
        }
    }
}

/// The result of [`finalize`] for one chart.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FinalizeReport {
    /// The repair applied.
    pub repair: Repair,
    /// Counts before.
    pub before: Validity,
    /// Counts after (all zero but `degenerate` when the repair succeeded).
    pub after: Validity,
}

impl FinalizeReport {
    /// One line for a warning: what was wrong and what was done (empty for [`Repair::None`] on a valid chart).
    pub fn describe(&self) -> String {
        let what = |v: &Validity| {
            let mut s = Vec::new();
            if v.non_finite > 0 {
                s.push(format!("{} non-finite UVs", v.non_finite));
            }
            if v.flipped > 0 {
                s.push(format!("{} flipped triangles", v.flipped));
            }
            if v.crossings > 0 {
                s.push(format!("{} boundary crossings", v.crossings));
            }
            if v.extra_positive_loops > 0 {
                s.push(format!("{} misoriented loops", v.extra_positive_loops));
            }
            if s.is_empty() {
                "valid".to_string()
            } else {
                s.join(", ")
            }
        };
        let done = match self.repair {
            Repair::None if self.before.is_valid() => return String::new(),
            Repair::None => "left as is",
            Repair::InteriorResolved => "interior re-solved",
            Repair::FellBackToDisk => "replaced by a disk map",
        };
        format!("{}; {done}; now {}", what(&self.before), what(&self.after))
    }
}

/// Exact orientation of three f32 points: the sign (-1, 0, 1) of `(a - c) x (b - c)`.
///
/// The f64 determinant decides whenever it exceeds Shewchuk's forward error bound; otherwise the six
/// coordinates are written as integers times a common power of two and the determinant is evaluated in i128.
/// That is exact unless the coordinates of one triangle differ in magnitude by more than 2^36, where the
/// smallest ones are rounded to 2^-36 of the largest (far below any texel).
fn orient(a: Vec2, b: Vec2, c: Vec2) -> i64 {
    let (ax, ay, bx, by, cx, cy) = (
        a.x as f64, a.y as f64, b.x as f64, b.y as f64, c.x as f64, c.y as f64,
    );
    let l = (ax - cx) * (by - cy);
    let r = (ay - cy) * (bx - cx);
    let det = l - r;
    let bound = 3.330_669_073_875_472e-16 * (l.abs() + r.abs());
    if det > bound {
        return 1;
    }
    if -det > bound {
        return -1;
    }
    if l == 0.0 && r == 0.0 {
        // fl(x - y) = 0 only when x = y, so one factor of each product is exactly zero.
        return 0;
    }
    let v = [a.x, a.y, b.x, b.y, c.x, c.y];
    // f32 = m * 2^e with |m| < 2^24: the exponent of the lowest mantissa bit.
    let exp = |x: f32| -> i32 {
        let bits = x.to_bits();
        let e = ((bits >> 23) & 0xff) as i32;
        if e == 0 {
            -149
        } else {
            e - 150
        }
    };
    let emax = v
        .iter()
        .filter(|x| **x != 0.0)
        .map(|&x| exp(x))
        .max()
        .unwrap_or(0);
    let emin = v
        .iter()
        .filter(|x| **x != 0.0)
        .map(|&x| exp(x))
        .min()
        .unwrap_or(0)
        .max(emax - 36);
    let int = |x: f32| -> i128 {
        // Exact when exp(x) >= emin (a shift left), rounded otherwise.
        let scaled = x as f64 * (-(emin as f64)).exp2();
        scaled.round() as i128
    };
    let [ax, ay, bx, by, cx, cy] = v.map(int);
    let d = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx);
    d.signum() as i64
}

/// `p` lies on the closed segment `ab`, given that the three are collinear.
fn within(a: Vec2, b: Vec2, p: Vec2) -> bool {
    a.x.min(b.x) <= p.x && p.x <= a.x.max(b.x) && a.y.min(b.y) <= p.y && p.y <= a.y.max(b.y)
}

/// Closed segments `ab` and `cd` share a point (exact).
fn segments_touch(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && within(c, d, a))
        || (d2 == 0 && within(c, d, b))
        || (d3 == 0 && within(a, b, c))
        || (d4 == 0 && within(a, b, d))
}

/// Consecutive segments `ab`, `bc` overlap beyond their shared vertex (or one has zero length).
fn folds_back(a: Vec2, b: Vec2, c: Vec2) -> bool {
    if a == b || b == c {
        return true;
    }
    if orient(a, b, c) != 0 {
        return false;
    }
    // Collinear: folding back means `a` and `c` lie on the same side of `b`.
    let side = |p: Vec2| {
        if a.x != b.x {
            (p.x - b.x).signum()
        } else {
            (p.y - b.y).signum()
        }
    };
    side(a) == side(c)
}

/// Count boundary crossings of `loops` (capped at [`MAX_CROSSINGS`]).
///
/// Consecutive boundary vertices at the same point (a zero-length edge, e.g. from a zero-length 3D edge)
/// are merged first: such an edge covers nothing. A loop that collapses to fewer than three points counts as
/// one crossing. Pairs of segments are tested whose boxes meet: all pairs for up to [`SMALL_LOOPS`]
/// segments, else through a grid of cells (each pair in the cell holding its boxes' intersection's corner).
fn count_crossings(uv: &[Vec2], loops: &[Vec<u32>]) -> usize {
    count_crossings_with(uv, loops, SMALL_LOOPS)
}

/// [`count_crossings`], pair by pair up to `small` segments.
fn count_crossings_with(uv: &[Vec2], loops: &[Vec<u32>], small: usize) -> usize {
    let mut crossings = 0usize;
    let mut reduced: Vec<Vec<Vec2>> = Vec::with_capacity(loops.len());
    for lp in loops {
        let mut r: Vec<Vec2> = Vec::with_capacity(lp.len());
        for &v in lp {
            let p = uv[v as usize];
            if r.last() != Some(&p) {
                r.push(p);
            }
        }
        while r.len() > 1 && r.first() == r.last() {
            r.pop();
        }
        if r.len() < 3 {
            crossings += 1;
            r.clear();
        }
        reduced.push(r);
    }
    // Segment k: loop `l`, position `i` (from reduced[l][i] to reduced[l][i+1]).
    let mut segs: Vec<(usize, usize, Vec2, Vec2)> =
        Vec::with_capacity(reduced.iter().map(Vec::len).sum());
    for (l, lp) in reduced.iter().enumerate() {
        let n = lp.len();
        for i in 0..n {
            let (a, b) = (lp[i], lp[(i + 1) % n]);
            segs.push((l, i, a, b));
            if folds_back(a, b, lp[(i + 2) % n]) {
                crossings += 1;
            }
        }
    }
    if segs.is_empty() {
        return crossings;
    }
    let bbox = |k: usize| {
        let (_, _, a, b) = segs[k];
        let (a, b) = (a.as_dvec2(), b.as_dvec2());
        ([a.x.min(b.x), a.y.min(b.y)], [a.x.max(b.x), a.y.max(b.y)])
    };
    // where the boxes of two segments meet, the corner of their intersection (the pair's home cell below)
    let meet = |p: usize, q: usize| {
        let ((pl, ph), (ql, qh)) = (bbox(p), bbox(q));
        let il = [pl[0].max(ql[0]), pl[1].max(ql[1])];
        let ih = [ph[0].min(qh[0]), ph[1].min(qh[1])];
        (il[0] <= ih[0] && il[1] <= ih[1]).then_some(il)
    };
    // two segments that are not neighbours along their loop and touch
    let crosses = |p: usize, q: usize| {
        let (lp, ip, lq, iq) = (segs[p].0, segs[p].1, segs[q].0, segs[q].1);
        let n = reduced[lp].len();
        let adjacent = lp == lq && ((ip + 1) % n == iq || (iq + 1) % n == ip);
        !adjacent && segments_touch(segs[p].2, segs[p].3, segs[q].2, segs[q].3)
    };
    if segs.len() <= small {
        // few segments (most charts): every pair once, without the grid
        for p in 0..segs.len() {
            for q in p + 1..segs.len() {
                if meet(p, q).is_some() && crosses(p, q) {
                    crossings += 1;
                    if crossings >= MAX_CROSSINGS {
                        return crossings;
                    }
                }
            }
        }
        return crossings;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for k in 0..segs.len() {
        let (l, h) = bbox(k);
        lo = [lo[0].min(l[0]), lo[1].min(l[1])];
        hi = [hi[0].max(h[0]), hi[1].max(h[1])];
    }
    let g = ((segs.len() as f64).sqrt().ceil() as i64).clamp(1, 1024);
    let size = [0, 1].map(|a| {
        let s = (hi[a] - lo[a]) / g as f64;
        if s > 0.0 {
            s
        } else {
            1.0
        }
    });
    // The same monotone function of a coordinate for insertion and for the pair's home cell.
    let cell =
        |p: [f64; 2]| [0, 1].map(|a| (((p[a] - lo[a]) / size[a]).floor() as i64).clamp(0, g - 1));
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); (g * g) as usize];
    for k in 0..segs.len() {
        let (l, h) = bbox(k);
        let (c0, c1) = (cell(l), cell(h));
        for cy in c0[1]..=c1[1] {
            for cx in c0[0]..=c1[0] {
                cells[(cy * g + cx) as usize].push(k as u32);
            }
        }
    }
    for (ci, list) in cells.iter().enumerate() {
        let (cx, cy) = (ci as i64 % g, ci as i64 / g);
        for x in 0..list.len() {
            for y in x + 1..list.len() {
                let (p, q) = (list[x] as usize, list[y] as usize);
                if meet(p, q).is_some_and(|il| cell(il) == [cx, cy]) && crosses(p, q) {
                    crossings += 1;
                    if crossings >= MAX_CROSSINGS {
                        return crossings;
                    }
                }
            }
        }
    }
    crossings
}

/// Exact validity counts of `uv` (one per vertex of the chart) on the chart's proper triangles and boundary
/// loops (see the module docs). The chart may be closed.
///
/// Errors: [`Error::Chart`] naming the chart when `uv` and the chart's positions differ in length.
pub fn check(chart: &Patch, uv: &[Vec2]) -> Result<Validity> {
    require_one_uv_per_vertex(chart, uv)?;
    Ok(check_with_loops(uv, chart.proper(), chart.loops()))
}

/// `uv` has one UV per vertex of `chart`.
fn require_one_uv_per_vertex(chart: &Patch, uv: &[Vec2]) -> Result<()> {
    let n = chart.positions().len();
    if uv.len() != n {
        return Err(chart.err(format!("{} UVs for {n} vertices", uv.len())));
    }
    Ok(())
}

/// Exact orientation of every triangle.
fn orientations(uv: &[Vec2], tris: &[[u32; 3]]) -> Vec<i64> {
    tris.iter()
        .map(|t| orient(uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]))
        .collect()
}

/// The chart's majority orientation: the sign of its total signed UV area (1 when zero).
fn majority(uv: &[Vec2], tris: &[[u32; 3]]) -> i64 {
    if mirrored(uv, tris) {
        -1
    } else {
        1
    }
}

/// [`check`] with the loops already known; `tris` without repeated indices, indices in range.
pub(crate) fn check_with_loops(uv: &[Vec2], tris: &[[u32; 3]], loops: &[Vec<u32>]) -> Validity {
    if tris.iter().flatten().any(|&v| !uv[v as usize].is_finite()) {
        let mut used = vec![false; uv.len()];
        tris.iter().flatten().for_each(|&v| used[v as usize] = true);
        return Validity {
            non_finite: (0..uv.len())
                .filter(|&v| used[v] && !uv[v].is_finite())
                .count(),
            ..Default::default()
        };
    }
    let sign = majority(uv, tris);
    let (flipped, degenerate) = orientation_counts(uv, tris, sign);
    let positive_loops = loops
        .iter()
        .filter(|lp| {
            let a: f64 = (0..lp.len())
                .map(|i| {
                    let (p, q) = (
                        uv[lp[i] as usize].as_dvec2(),
                        uv[lp[(i + 1) % lp.len()] as usize].as_dvec2(),
                    );
                    p.perp_dot(q)
                })
                .sum::<f64>();
            (a > 0.0 && sign > 0) || (a < 0.0 && sign < 0)
        })
        .count();
    Validity {
        non_finite: 0,
        flipped,
        degenerate,
        crossings: count_crossings(uv, loops),
        extra_positive_loops: positive_loops.saturating_sub(1),
    }
}

/// The flipped triangles (against the majority orientation `sign`) and those of zero UV area, exactly.
fn orientation_counts(uv: &[Vec2], tris: &[[u32; 3]], sign: i64) -> (usize, usize) {
    let (mut flipped, mut degenerate) = (0, 0);
    for t in tris {
        match orient(uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]) {
            0 => degenerate += 1,
            x if x == -sign => flipped += 1,
            _ => {}
        }
    }
    (flipped, degenerate)
}

/// [`Validity::flipped`] as [`check`] finds it for a patch of these triangles (indices in range; one with a
/// repeated vertex is not flipped), without the boundary loops or the rest of the check.
pub(crate) fn flipped_count(uv: &[Vec2], tris: &[[u32; 3]]) -> usize {
    let proper = || tris.iter().filter(|t| !crate::mesh::repeats_vertex(t));
    if proper().flatten().any(|&v| !uv[v as usize].is_finite()) {
        return 0;
    }
    orientation_counts(uv, tris, majority(uv, tris)).0
}

/// The triangles of zero UV area (exactly, as [`Validity::degenerate`] counts them), without the rest of
/// [`check_with_loops`].
pub(crate) fn degenerate_count(uv: &[Vec2], tris: &[[u32; 3]]) -> usize {
    tris.iter()
        .filter(|t| orient(uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]) == 0)
        .count()
}

/// The flipped triangles' indices (into `tris`), exact as in [`check`].
fn flipped_faces(uv: &[Vec2], tris: &[[u32; 3]]) -> Vec<usize> {
    let o = orientations(uv, tris);
    let sign = majority(uv, tris);
    (0..o.len()).filter(|&f| o[f] == -sign).collect()
}

/// Total signed UV area of `tris` is negative (the chart is laid out mirrored).
fn mirrored(uv: &[Vec2], tris: &[[u32; 3]]) -> bool {
    tris.iter()
        .map(|t| crate::signed_area_2d(uv, t))
        .sum::<f64>()
        < 0.0
}

/// The disk fallback: the longest boundary loop (3D length) on a circle by arc length, counter-clockwise,
/// radius giving the chart's 3D area; every other loop closed by a virtual fan (a vertex at the loop's 3D
/// centroid), so the solve sees a disk; interior harmonic with [`HarmonicWeights::Auto`], and mean-value
/// weights when that result is not [valid](Validity::is_valid).
///
/// With mean-value weights and the strictly convex circle, the filled disk's map is an embedding (Tutte,
/// Floater 2003), so the chart's own triangles neither flip nor overlap (up to rounding on near-degenerate 3D
/// triangles). The result has positive orientation, one UV per vertex of the chart. Errors:
/// [`Error::Chart`] naming the chart for a closed chart (or one whose pieces the circle does not reach);
/// [`Error::Solver`] on numerical failure.
pub fn disk_map(chart: &Patch) -> Result<Vec<Vec2>> {
    chart.require_boundary()?;
    let (positions, tris, loops) = (chart.positions(), chart.proper(), chart.loops());
    let n = positions.len();
    let p = |v: u32| positions[v as usize].as_dvec3();
    let perimeter = |lp: &Vec<u32>| -> f64 {
        (0..lp.len())
            .map(|k| p(lp[k]).distance(p(lp[(k + 1) % lp.len()])))
            .sum()
    };
    let outer = (0..loops.len())
        .max_by(|&a, &b| perimeter(&loops[a]).total_cmp(&perimeter(&loops[b])))
        .ok_or_else(|| Error::Internal("disk map: no boundary loop".into()))?;
    // Close the holes with virtual fans.
    let mut pos: Vec<Vec3> = positions.to_vec();
    let mut all: Vec<[u32; 3]> = tris.to_vec();
    for (l, lp) in loops.iter().enumerate() {
        if l == outer {
            continue;
        }
        let c: DVec3 = lp.iter().map(|&v| p(v)).sum::<DVec3>() / lp.len() as f64;
        let cv = pos.len() as u32;
        pos.push(c.as_vec3());
        for k in 0..lp.len() {
            // The loop runs with the chart on its left: the fan uses its edges reversed.
            all.push([lp[(k + 1) % lp.len()], lp[k], cv]);
        }
    }
    let lp = &loops[outer];
    let total = perimeter(lp);
    let area: f64 = tris.iter().map(|t| crate::tri_area_3d(positions, t)).sum();
    let radius = (area / std::f64::consts::PI).sqrt();
    let radius = if radius > 0.0 && radius.is_finite() {
        radius
    } else {
        1.0
    };
    let mut fixed = Vec::with_capacity(lp.len());
    let mut s = 0.0f64;
    for (k, &v) in lp.iter().enumerate() {
        let frac = if total > 0.0 {
            s / total
        } else {
            k as f64 / lp.len() as f64
        };
        let a = frac * std::f64::consts::TAU;
        fixed.push((v, (DVec2::new(a.cos(), a.sin()) * radius).as_vec2()));
        s += p(v).distance(p(lp[(k + 1) % lp.len()]));
    }
    let mut best: Option<Vec<Vec2>> = None;
    for w in [HarmonicWeights::Auto, HarmonicWeights::MeanValue] {
        let h = classic::harmonic_for(chart.id(), &pos, &all, &fixed, w)?;
        let mut uv = h.uv;
        uv.truncate(n);
        let ok = check_with_loops(&uv, tris, loops).is_valid();
        best = Some(uv);
        if ok || h.weights == HarmonicWeights::MeanValue {
            break;
        }
    }
    best.ok_or_else(|| Error::Internal("disk map: no solve ran".into()))
}

/// Re-solve the interior around the flipped triangles, keeping every boundary vertex: the first valid result
/// of growing ring neighbourhoods, then the whole interior.
fn resolve_interior(chart: &Patch, uv: &[Vec2]) -> Option<Vec<Vec2>> {
    let (positions, tris, loops, used) = (
        chart.positions(),
        chart.proper(),
        chart.loops(),
        chart.used(),
    );
    let n = uv.len();
    let mut boundary = vec![false; n];
    loops
        .iter()
        .flatten()
        .for_each(|&v| boundary[v as usize] = true);
    if !(0..n).any(|v| used[v] && !boundary[v]) {
        return None;
    }
    // Vertex neighbours, for ring growth.
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in tris {
        for k in 0..3 {
            adj[t[k] as usize].push(t[(k + 1) % 3]);
            adj[t[(k + 1) % 3] as usize].push(t[k]);
        }
    }
    let seeds: Vec<u32> = flipped_faces(uv, tris)
        .into_iter()
        .flat_map(|f| tris[f])
        .collect();
    let solve = |free: &[bool], w: HarmonicWeights| -> Option<Vec<Vec2>> {
        let fixed: Vec<(u32, Vec2)> = (0..n as u32)
            .filter(|&v| used[v as usize] && !free[v as usize])
            .map(|v| (v, uv[v as usize]))
            .collect();
        let mut out = classic::harmonic_for(chart.id(), positions, tris, &fixed, w)
            .ok()?
            .uv;
        // Unused vertices keep their UVs.
        for v in 0..n {
            if !used[v] {
                out[v] = uv[v];
            }
        }
        check_with_loops(&out, tris, loops)
            .is_valid()
            .then_some(out)
    };
    // Breadth-first rings from the flipped triangles' vertices.
    let mut dist = vec![usize::MAX; n];
    let mut frontier: Vec<u32> = Vec::new();
    for &v in &seeds {
        if dist[v as usize] != 0 {
            dist[v as usize] = 0;
            frontier.push(v);
        }
    }
    let mut reached = 0usize;
    for &r in &RINGS {
        while reached < r && !frontier.is_empty() {
            let mut next = Vec::new();
            for &v in &frontier {
                for &w in &adj[v as usize] {
                    if dist[w as usize] == usize::MAX {
                        dist[w as usize] = reached + 1;
                        next.push(w);
                    }
                }
            }
            frontier = next;
            reached += 1;
        }
        let free: Vec<bool> = (0..n)
            .map(|v| used[v] && !boundary[v] && dist[v] <= r)
            .collect();
        if !free.iter().any(|&f| f) {
            continue;
        }
        if let Some(out) = solve(&free, HarmonicWeights::MeanValue) {
            return Some(out);
        }
        if frontier.is_empty() {
            break;
        }
    }
    let free: Vec<bool> = (0..n).map(|v| used[v] && !boundary[v]).collect();
    solve(&free, HarmonicWeights::MeanValue).or_else(|| solve(&free, HarmonicWeights::Cotangent))
}

/// Make one chart's UVs valid (no flipped triangle, no self-overlap), repairing in the order of the module
/// docs; `uv` is changed in place only when a repair succeeds or the disk fallback runs.
///
/// `uv` has one UV per vertex of `chart`. Errors ([`Error::Chart`] naming the chart): `uv` and the chart's
/// positions differ in length, or the chart is closed (it cannot be repaired here); [`Error::Solver`] when
/// the fallback solve fails.
pub fn finalize(chart: &Patch, uv: &mut [Vec2], opts: &FinalizeOptions) -> Result<FinalizeReport> {
    require_one_uv_per_vertex(chart, uv)?;
    chart.require_boundary()?;
    let (positions, good, loops) = (chart.positions(), chart.proper(), chart.loops());
    let before = check_with_loops(uv, good, loops);
    let mut report = FinalizeReport {
        repair: Repair::None,
        before,
        after: before,
    };
    if before.is_valid() {
        return Ok(report);
    }
    if opts.interior && before.boundary_ok() {
        if let Some(out) = resolve_interior(chart, uv) {
            uv.copy_from_slice(&out);
            report.repair = Repair::InteriorResolved;
            report.after = check_with_loops(uv, good, loops);
            return Ok(report);
        }
    }
    if opts.disk_fallback {
        let was_mirrored = before.non_finite == 0 && mirrored(uv, good);
        let mut out = disk_map(chart)?;
        if was_mirrored {
            out.iter_mut().for_each(|p| p.x = -p.x);
        }
        classic::scale_to_area(&mut out, positions, good);
        uv.copy_from_slice(&out);
        report.repair = Repair::FellBackToDisk;
        report.after = check_with_loops(uv, good, loops);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::boundary_loops;
    use crate::metrics;

    /// The chart (id 0) of `p` and `t`, surface checks only.
    fn chart<'a>(p: &'a [Vec3], t: &'a [[u32; 3]]) -> Patch<'a> {
        Patch::surface(0, p, t).unwrap()
    }

    /// An `nx x ny` grid of unit cells in the plane (z = 0), two triangles per cell, counter-clockwise.
    pub(crate) fn grid(nx: usize, ny: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        let mut p = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                p.push(Vec3::new(i as f32, j as f32, 0.0));
            }
        }
        let mut t = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                t.push([a, b, c]);
                t.push([a, c, d]);
            }
        }
        (p, t)
    }

    fn flat_uv(p: &[Vec3]) -> Vec<Vec2> {
        p.iter().map(|q| q.truncate()).collect()
    }

    #[test]
    fn a_flat_grid_is_valid_and_untouched() {
        let (p, t) = grid(5, 4);
        let mut uv = flat_uv(&p);
        let v = check(&chart(&p, &t), &uv).unwrap();
        assert!(v.is_valid(), "{v:?}");
        assert_eq!(v.degenerate, 0);
        let r = finalize(&chart(&p, &t), &mut uv, &FinalizeOptions::default()).unwrap();
        assert_eq!(r.repair, Repair::None);
        assert_eq!(uv, flat_uv(&p));
        assert!(r.describe().is_empty());
        // mirrored layouts are valid too (the majority orientation is the reference)
        let m: Vec<Vec2> = uv.iter().map(|q| Vec2::new(-q.x, q.y)).collect();
        assert!(check(&chart(&p, &t), &m).unwrap().is_valid());
    }

    #[test]
    fn folded_interior_vertex_is_re_solved() {
        let (p, t) = grid(6, 6);
        let mut uv = flat_uv(&p);
        // Drag interior vertex (3, 3) past its neighbour (5, 3)'s column: its fan folds over.
        let v = 3 * 7 + 3;
        uv[v] = Vec2::new(4.6, 3.2);
        let before = check(&chart(&p, &t), &uv).unwrap();
        assert!(before.flipped > 0 && before.crossings == 0, "{before:?}");
        let boundary_before: Vec<Vec2> = uv.clone();
        let r = finalize(&chart(&p, &t), &mut uv, &FinalizeOptions::default()).unwrap();
        assert_eq!(r.repair, Repair::InteriorResolved, "{r:?}");
        assert_eq!(r.after.flipped, 0);
        assert!(r.after.is_valid());
        assert!(r.describe().contains("flipped"), "{}", r.describe());
        // The boundary is kept exactly, and a flat grid re-solves to itself.
        let loops = boundary_loops(&t, p.len()).unwrap();
        for &b in loops.iter().flatten() {
            assert_eq!(uv[b as usize], boundary_before[b as usize]);
        }
        assert!((uv[v] - Vec2::new(3.0, 3.0)).length() < 1e-4, "{}", uv[v]);
        let m = metrics::evaluate(&p, &t, &uv, &t);
        assert_eq!((m.flipped_faces, m.overlap), (0, 0.0));
    }

    #[test]
    fn self_intersecting_boundary_falls_back_to_a_disk() {
        let (p, t) = grid(6, 6);
        let mut uv = flat_uv(&p);
        // Pull the boundary vertex (6, 3) far to the left, across the whole chart.
        uv[3 * 7 + 6] = Vec2::new(-2.0, 3.0);
        let before = check(&chart(&p, &t), &uv).unwrap();
        assert!(before.crossings > 0, "{before:?}");
        let r = finalize(&chart(&p, &t), &mut uv, &FinalizeOptions::default()).unwrap();
        assert_eq!(r.repair, Repair::FellBackToDisk, "{r:?}");
        assert!(r.after.is_valid(), "{r:?}");
        assert_eq!(r.after.flipped, 0);
        let m = metrics::evaluate(&p, &t, &uv, &t);
        assert_eq!((m.flipped_faces, m.overlap), (0, 0.0));
        assert!((m.area_uv - 36.0).abs() < 1e-3, "area {}", m.area_uv);
    }

    #[test]
    fn mirrored_chart_stays_mirrored_after_the_fallback() {
        let (p, t) = grid(4, 4);
        let mut uv: Vec<Vec2> = flat_uv(&p).iter().map(|q| Vec2::new(-q.x, q.y)).collect();
        uv[2 * 5 + 4] = Vec2::new(3.0, 2.0); // boundary vertex (4, 2), mirrored to x = -4, pulled across
        let r = finalize(&chart(&p, &t), &mut uv, &FinalizeOptions::default()).unwrap();
        assert_eq!(r.repair, Repair::FellBackToDisk);
        assert!(r.after.is_valid());
        assert!(mirrored(&uv, &t));
    }

    #[test]
    fn crossings_pair_by_pair_and_through_the_grid_agree() {
        // random star-ish loops (some self-crossing, on a coarse lattice so that points and segments touch
        // and overlap), as one loop and as two, counted both ways
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let mut crossing = 0;
        for case in 0..400 {
            let n = 3 + case % 60;
            let uv: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new((next() % 9) as f32, (next() % 9) as f32))
                .collect();
            let all: Vec<u32> = (0..n as u32).collect();
            let (a, b) = all.split_at(n / 2);
            for loops in [vec![all.clone()], vec![a.to_vec(), b.to_vec()]] {
                let grid = count_crossings_with(&uv, &loops, 0);
                assert_eq!(
                    count_crossings_with(&uv, &loops, usize::MAX),
                    grid,
                    "{uv:?} {loops:?}"
                );
                crossing += usize::from(grid > 0);
            }
        }
        assert!(crossing > 100, "the cases cross ({crossing})");
        // and simple loops cross nowhere either way
        let square: Vec<Vec2> = (0..40)
            .map(|i| {
                let t = i as f32 / 10.0;
                match i / 10 {
                    0 => Vec2::new(t, 0.0),
                    1 => Vec2::new(1.0, t - 1.0),
                    2 => Vec2::new(3.0 - t, 1.0),
                    _ => Vec2::new(0.0, 4.0 - t),
                }
            })
            .collect();
        let lp = vec![(0..40).collect::<Vec<u32>>()];
        assert_eq!(count_crossings_with(&square, &lp, 0), 0);
        assert_eq!(count_crossings_with(&square, &lp, usize::MAX), 0);
    }

    #[test]
    fn crossing_tests_know_their_cases() {
        let s = |x: i64, y: i64| Vec2::new(x as f32, y as f32);
        // proper crossing, touching at an endpoint, collinear overlap, disjoint, parallel
        assert!(segments_touch(s(0, 0), s(2, 2), s(0, 2), s(2, 0)));
        assert!(segments_touch(s(0, 0), s(2, 0), s(1, 0), s(1, 5)));
        assert!(segments_touch(s(0, 0), s(2, 0), s(1, 0), s(3, 0)));
        assert!(!segments_touch(s(0, 0), s(2, 0), s(3, 0), s(4, 0)));
        assert!(!segments_touch(s(0, 0), s(2, 0), s(0, 1), s(2, 1)));
        // consecutive segments: a straight continuation and a right angle are fine, a spike is not
        assert!(!folds_back(s(0, 0), s(1, 0), s(2, 0)));
        // a zero-length boundary edge (two boundary vertices on one point) is merged, not a crossing
        let sn = vec![s(0, 0), s(4, 0), s(4, 0), s(4, 4), s(0, 4)];
        assert_eq!(count_crossings(&sn, &[vec![0, 1, 2, 3, 4]]), 0);
        assert_eq!(count_crossings(&sn, &[vec![1, 2]]), 1);
        // orientation is exact where f64 cancels: a sliver 2^-40 off a line through large coordinates
        let (p, q) = (Vec2::new(1.0, 1.0), Vec2::new(3.0, 3.0));
        let off = Vec2::new(2.0, 2.0 + 2f32.powi(-22));
        assert_eq!(orient(p, q, off), 1);
        assert_eq!(orient(q, p, off), -1);
        assert_eq!(orient(p, q, Vec2::new(2.0, 2.0)), 0);
        let tiny = Vec2::new(1e-30, 1e-30);
        assert_eq!(orient(Vec2::ZERO, tiny, Vec2::new(1e-30, 2e-30)), 1);
        assert!(!folds_back(s(0, 0), s(1, 0), s(1, 1)));
        assert!(folds_back(s(0, 0), s(2, 0), s(1, 0)));
        assert!(folds_back(s(0, 0), s(0, 0), s(1, 0)));
    }

    #[test]
    fn a_hole_winding_the_wrong_way_is_invalid() {
        // A 3x3 grid without its middle cell: an annulus. Mapping it so the hole loop also winds
        // counter-clockwise needs flips; here we only check the loop count on a valid layout and the errors.
        let (p, mut t) = grid(3, 3);
        t.retain(|f| {
            let c = (p[f[0] as usize] + p[f[1] as usize] + p[f[2] as usize]) / 3.0;
            !(c.x > 1.0 && c.x < 2.0 && c.y > 1.0 && c.y < 2.0)
        });
        let uv = flat_uv(&p);
        let v = check(&chart(&p, &t), &uv).unwrap();
        assert!(v.is_valid(), "{v:?}");
        assert!(check(&chart(&p, &t), &uv[..3]).is_err());
        let closed = [[0u32, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]];
        let mut q = vec![Vec2::ZERO; 4];
        let pts = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        assert!(Patch::surface(0, &pts, &closed)
            .and_then(|c| finalize(&c, &mut q, &FinalizeOptions::default()))
            .is_err());
        // A disk map of the annulus is valid, with the hole closed by a fan.
        let d = disk_map(&chart(&p, &t)).unwrap();
        assert!(check(&chart(&p, &t), &d).unwrap().is_valid());
    }
}
