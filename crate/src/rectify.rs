//! Rectification: straighten a chart's outer boundary into axis-aligned runs, as artists do by hand.
//!
//! Where it sits: after a flattener (`lscm+rectify` = LSCM → scale to area → align → [`rectify`], per chart),
//! before [`crate::post::finalize`] and packing. Input and output are one chart's UVs at 3D scale.
//!
//! The recipe (`docs/DESIGN.md`, "What a first prototype showed"), step by step:
//! 1. **Rotate** the UVs to their minimum-area bounding box ([`crate::classic::align_to_axes`]).
//! 2. **Corners**: the outer loop (the boundary loop of largest |UV area|) is split at vertices whose turning
//!    angle exceeds [`RectifyOptions::corner_angle`]; the pieces between corners are *chains*.
//! 3. **Snap**: a chain whose chord (first to last vertex) lies within [`RectifyOptions::snap_angle`] of an
//!    axis becomes a straight axis-aligned *run* of the same arc length, its vertices spaced along it by
//!    their arc length. Other chains keep their shape and follow their endpoints (each vertex moves by the
//!    endpoints' displacements interpolated by arc length).
//! 4. **Close**: the runs' signed x-extents plus the other chains' chords must sum to zero (and the same for
//!    y). The smallest length-weighted correction `min sum d_k^2 / L_k` (`L_k` the arc length of a run, or the
//!    chord length of another chain) under that constraint changes every length on an axis by the same
//!    relative amount `|r| / sum L_k` (`r` the residual); more than [`RectifyOptions::max_closure`] rejects.
//!    Runs on one axis share their perpendicular coordinate exactly, so the polygon closes exactly.
//! 5. **Re-fill** the interior with the fixed-boundary harmonic map ([`crate::classic::harmonic_with`],
//!    automatic weights, then mean-value weights if that folds); inner loops (holes) are free vertices of that
//!    solve.
//! 6. **Accept** only if the result is [valid](crate::post::Validity::is_valid) (no flipped triangle, boundary
//!    loops simple and disjoint: exact tests), has no more zero-area triangles than the input (unless
//!    [`RectifyOptions::allow_degenerate`]), and its pack (UV area over bounding-box area) beats the input's.
//!    Otherwise the input comes back unchanged with the reason. The pack is bounded before step 5 (a valid
//!    result lies inside its outer loop: at most the loop's area over the loop's box), so a chart that cannot
//!    gain is turned down without the solve.
//!
//! An accepted result is scaled back to the chart's 3D area.
//!
//! ```
//! use dreamuv::rectify::{rectify, RectifyOptions};
//! use dreamuv::Patch;
//! use glam::{Vec2, Vec3};
//! // A 2x1 quad strip whose UV boundary bulges a little: rectified into an exact rectangle.
//! let p: Vec<Vec3> = (0..6).map(|i| Vec3::new((i % 3) as f32, (i / 3) as f32, 0.0)).collect();
//! let t = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
//! let mut uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
//! uv[1].y = -0.1;
//! let chart = Patch::new(0, &p, &t).unwrap();
//! let out = rectify(&chart, &uv, &RectifyOptions::default()).unwrap();
//! assert!(out.applied, "{:?}", out.reason);
//! assert_eq!(out.uv[0].y, out.uv[1].y);
//! ```

use glam::{DVec2, Vec2};
use serde::{Deserialize, Serialize};

use crate::charts::Patch;
use crate::classic::{self, HarmonicWeights};
use crate::post;
use crate::{Error, Result};

/// Options for [`rectify`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RectifyOptions {
    /// A boundary vertex is a corner when its turning angle exceeds this (degrees). Default 30. Valid: (0, 180).
    pub corner_angle: f64,
    /// A chain is snapped when its chord is within this angle of an axis (degrees). Default 30. Valid: [0, 45].
    pub snap_angle: f64,
    /// Largest relative length change the closure may apply to the runs of one axis. Default 0.5. Valid: [0, 1).
    pub max_closure: f64,
    /// Accept results with more zero-area triangles than the input (a boundary vertex of degree 2 on a run
    /// flattens its triangle). Default false.
    pub allow_degenerate: bool,
}

impl Default for RectifyOptions {
    fn default() -> Self {
        RectifyOptions {
            corner_angle: 30.0,
            snap_angle: 30.0,
            max_closure: 0.5,
            allow_degenerate: false,
        }
    }
}

/// The result of [`rectify`].
#[derive(Debug, Clone, PartialEq)]
pub struct RectifyOutcome {
    /// The rectified UVs (at 3D scale), or the input unchanged when not applied.
    pub uv: Vec<Vec2>,
    /// Whether the rectified layout was accepted.
    pub applied: bool,
    /// Why it was not accepted (`None` when applied).
    pub reason: Option<String>,
}

/// One piece of the outer loop between two corners.
struct Chain {
    /// Position in the outer loop of its first corner.
    start: usize,
    /// Cumulative arc length at each of its vertices, first corner to next corner inclusive (0 at the first):
    /// vertex `j` is at position `(start + j) % m` of the outer loop of `m` vertices.
    arc: Vec<f64>,
    /// Chord, last minus first vertex.
    chord: DVec2,
    /// `Some((axis, sign))` when snapped: axis 0 = x, 1 = y; sign of the chord along it.
    snap: Option<(usize, f64)>,
}

impl Chain {
    fn length(&self) -> f64 {
        self.arc.last().copied().unwrap_or(0.0)
    }
    fn on_axis(&self, a: usize) -> bool {
        matches!(self.snap, Some((b, _)) if b == a)
    }
}

/// Pack of one chart: total |UV area| over the area of the bounding box of the used UVs.
fn chart_pack(uv: &[Vec2], tris: &[[u32; 3]]) -> f64 {
    let Some((lo, hi)) = crate::mesh::uv_bounds(tris, uv) else {
        return 0.0;
    };
    let a: f64 = tris
        .iter()
        .map(|t| crate::signed_area_2d(uv, t).abs())
        .sum();
    let d = hi.as_dvec2() - lo.as_dvec2();
    if d.x > 0.0 && d.y > 0.0 && d.is_finite() {
        a / (d.x * d.y)
    } else {
        0.0
    }
}

/// Pack of a closed polygon: |its area| over the area of its bounding box (0 when the box is flat).
fn polygon_pack(pts: &[DVec2]) -> f64 {
    let m = pts.len();
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    let mut a = 0.0f64;
    for i in 0..m {
        lo = lo.min(pts[i]);
        hi = hi.max(pts[i]);
        a += pts[i].perp_dot(pts[(i + 1) % m]);
    }
    let d = hi - lo;
    if d.x > 0.0 && d.y > 0.0 && d.is_finite() {
        0.5 * a.abs() / (d.x * d.y)
    } else {
        0.0
    }
}

/// The rejection for a pack `got` that does not beat the input's `input`.
fn no_gain(got: f64, input: f64) -> String {
    format!("pack {got:.4} does not beat the input's {input:.4}")
}

/// Rectify one chart's UVs (see the module docs for the steps and the acceptance rule).
///
/// `chart` is the chart (a [`Patch::surface`] is enough), `uv` its UVs at 3D scale, one per vertex. Errors:
/// [`Error::InvalidOption`] for options out of range; [`Error::Chart`] naming the chart when `uv` and the
/// chart's positions differ in length, a used UV is not finite, or the chart is closed. Everything else (no
/// corner, nothing to snap, no closure, a folded or self-intersecting result, no gain) is a rejection: `Ok`
/// with `applied: false`.
pub fn rectify(chart: &Patch, uv: &[Vec2], opts: &RectifyOptions) -> Result<RectifyOutcome> {
    rectify_from(chart, uv, opts, true)
}

/// "Does the boundary turn by more than `limit` from `e_in` to `e_out`?", as `|atan2(e_in × e_out, e_in ·
/// e_out)| > limit`, with the arc tangent only where the turn's cosine is within 1e-9 of the limit's (or the
/// edges are too short for it): the same answer, a compare instead of a library call at almost every vertex.
struct Turn {
    limit: f64,
    cos: f64,
}

impl Turn {
    fn new(limit: f64) -> Turn {
        Turn {
            limit,
            cos: limit.cos(),
        }
    }

    #[inline]
    fn exceeded(&self, e_in: DVec2, e_out: DVec2) -> bool {
        let (y, x) = (e_in.perp_dot(e_out), e_in.dot(e_out));
        let r2 = x * x + y * y;
        if r2 > 1e-200 && r2 < 1e200 {
            let c = x / r2.sqrt();
            if c < self.cos - 1e-9 {
                return true;
            }
            if c > self.cos + 1e-9 {
                return false;
            }
        }
        y.atan2(x).abs() > self.limit
    }
}

/// [`rectify`], with step 1 (the rotation to the minimum-area box) only when `rotate`: a caller whose `uv` is
/// [aligned](crate::classic::align_to_axes) already skips a second search for the box.
pub(crate) fn rectify_from(
    chart: &Patch,
    uv: &[Vec2],
    opts: &RectifyOptions,
    rotate: bool,
) -> Result<RectifyOutcome> {
    let bad = |name: &'static str, reason: &str| {
        Err(Error::InvalidOption {
            name,
            reason: reason.into(),
        })
    };
    if !(opts.corner_angle > 0.0 && opts.corner_angle < 180.0) {
        return bad("corner_angle", "must be in (0, 180) degrees");
    }
    if !(opts.snap_angle >= 0.0 && opts.snap_angle <= 45.0) {
        return bad("snap_angle", "must be in [0, 45] degrees");
    }
    if !(opts.max_closure >= 0.0 && opts.max_closure < 1.0) {
        return bad("max_closure", "must be in [0, 1)");
    }
    chart.require_boundary_uv(uv)?;
    let (positions, good, loops) = (chart.positions(), chart.proper(), chart.loops());
    let reject = |reason: String| {
        Ok(RectifyOutcome {
            uv: uv.to_vec(),
            applied: false,
            reason: Some(reason),
        })
    };

    // 1. Rotate to the minimum-area box.
    let rot: std::borrow::Cow<[Vec2]> = if rotate {
        let mut r = uv.to_vec();
        classic::align_to_axes(&mut r);
        r.into()
    } else {
        uv.into()
    };
    let at = |v: u32| rot[v as usize].as_dvec2();

    // 2. Outer loop and corners.
    let loop_area = |lp: &Vec<u32>| -> f64 {
        (0..lp.len())
            .map(|i| at(lp[i]).perp_dot(at(lp[(i + 1) % lp.len()])))
            .sum::<f64>()
            .abs()
    };
    let outer = loops
        .iter()
        .max_by(|a, b| loop_area(a).total_cmp(&loop_area(b)))
        .ok_or_else(|| chart.err("no boundary loop"))?;
    let m = outer.len();
    let pts: Vec<DVec2> = outer.iter().map(|&v| at(v)).collect();
    let corner = Turn::new(opts.corner_angle.to_radians());
    let corners: Vec<usize> = (0..m)
        .filter(|&i| {
            let e_in = pts[i] - pts[(i + m - 1) % m];
            let e_out = pts[(i + 1) % m] - pts[i];
            corner.exceeded(e_in, e_out)
        })
        .collect();
    if corners.is_empty() {
        return reject(format!(
            "no boundary corner sharper than {} degrees",
            opts.corner_angle
        ));
    }

    // 3. Chains, and which of them snap.
    let snap_cos = opts.snap_angle.to_radians().cos();
    let k = corners.len();
    let mut chains: Vec<Chain> = (0..k)
        .map(|c| {
            let (s, e) = (corners[c], corners[(c + 1) % k]);
            let len = if e > s { e - s } else { e + m - s };
            let mut arc = Vec::with_capacity(len + 1);
            let mut acc = 0.0f64;
            for j in 0..=len {
                if j > 0 {
                    acc += pts[(s + j) % m].distance(pts[(s + j - 1) % m]);
                }
                arc.push(acc);
            }
            let chord = pts[e] - pts[s];
            let cl = chord.length();
            let snap = if cl > 0.0 && acc > 0.0 {
                let (ax, ay) = (chord.x.abs() / cl, chord.y.abs() / cl);
                if ax >= snap_cos && ax >= ay {
                    Some((0, chord.x.signum()))
                } else if ay >= snap_cos {
                    Some((1, chord.y.signum()))
                } else {
                    None
                }
            } else {
                None
            };
            Chain {
                start: s,
                arc,
                chord,
                snap,
            }
        })
        .collect();
    if chains.iter().all(|c| c.snap.is_none()) {
        return reject(format!(
            "no boundary chain within {} degrees of an axis",
            opts.snap_angle
        ));
    }
    // Start where the chain before and the chain after are not runs on the same axis, so that the closing
    // corner can take the shared coordinates exactly (see step 4).
    let same_axis =
        |a: &Chain, b: &Chain| matches!((a.snap, b.snap), (Some((x, _)), Some((y, _))) if x == y);
    let Some(start) = (0..k).find(|&c| !same_axis(&chains[(c + k - 1) % k], &chains[c])) else {
        return reject("every boundary run lies on one axis".into());
    };
    chains.rotate_left(start);

    // 4. Closure: the smallest length-weighted correction, per axis.
    let mut vecs: Vec<DVec2> = Vec::with_capacity(k);
    let mut correction = [0.0f64; 2];
    for a in 0..2 {
        let mut r = 0.0f64;
        let mut s = 0.0f64;
        for c in &chains {
            match c.snap {
                Some((b, sign)) if b == a => {
                    r += sign * c.length();
                    s += c.length();
                }
                Some(_) => {}
                None => {
                    r += c.chord[a];
                    s += c.chord.length();
                }
            }
        }
        if r != 0.0 {
            if !(s > 0.0) || !(r.abs() / s <= opts.max_closure) {
                return reject(format!(
                    "closing the boundary needs a {:.0}% length change along {}",
                    100.0 * r.abs() / s,
                    ["x", "y"][a]
                ));
            }
            correction[a] = r / s;
        }
    }
    for c in &chains {
        vecs.push(match c.snap {
            Some((a, sign)) => {
                let l = c.length() * (1.0 - correction[a] * sign);
                let mut v = DVec2::ZERO;
                v[a] = sign * l;
                v
            }
            None => {
                let cl = c.chord.length();
                c.chord - DVec2::new(correction[0], correction[1]) * cl
            }
        });
    }
    // Corner positions: walk the runs; the last corner is the first; runs on one axis share the perpendicular
    // coordinate exactly (adding 0.0 is exact; the closing runs take the first corner's coordinate).
    let mut cp: Vec<DVec2> = Vec::with_capacity(k + 1);
    cp.push(pts[chains[0].start]);
    for j in 0..k {
        let next = cp[j] + vecs[j];
        cp.push(next);
    }
    cp[k] = cp[0];
    if let Some((a, _)) = chains[k - 1].snap {
        let mut j = k - 1;
        while j > 0 && chains[j].on_axis(a) {
            cp[j][1 - a] = cp[0][1 - a];
            j -= 1;
        }
    }
    let mut newpos: Vec<DVec2> = pts.clone();
    for (j, c) in chains.iter().enumerate() {
        let (s, e) = (cp[j], cp[j + 1]);
        let l = c.length();
        let q = c.arc.len() - 1;
        for i in 0..q {
            let pi = (c.start + i) % m;
            let t = if l > 0.0 {
                c.arc[i] / l
            } else {
                i as f64 / q as f64
            };
            newpos[pi] = match c.snap {
                Some((a, _)) => {
                    let mut p = s + (e - s) * t;
                    p[1 - a] = s[1 - a];
                    p
                }
                None => {
                    let (p0, p1) = (pts[c.start], pts[(c.start + q) % m]);
                    pts[pi] + (s - p0) * (1.0 - t) + (e - p1) * t
                }
            };
        }
    }

    // Before the re-fill, the gain it could give: a valid result lies inside its outer loop, so its pack is at
    // most the loop's area over the loop's box. A bound clearly below the input's pack rejects without the
    // solve (near a tie the exact test of step 6 decides).
    let p_in = chart_pack(uv, good);
    let bound = polygon_pack(&newpos);
    if bound * (1.0 + 1e-6) < p_in {
        return reject(no_gain(bound, p_in));
    }

    // 5. Re-fill the interior.
    let fixed: Vec<(u32, Vec2)> = outer
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, newpos[i].as_vec2()))
        .collect();
    let degenerate_before = post::degenerate_count(uv, good);
    let mut last = None;
    for w in [HarmonicWeights::Auto, HarmonicWeights::MeanValue] {
        let h = match classic::harmonic_for(chart.id(), positions, good, &fixed, w) {
            Ok(h) => h,
            Err(e) => return reject(format!("interior re-fill failed: {e}")),
        };
        let v = post::check_with_loops(&h.uv, good, loops);
        let mv = h.weights == HarmonicWeights::MeanValue;
        last = Some((h.uv, v));
        if v.is_valid() || mv {
            break;
        }
    }
    let Some((mut out, v)) = last else {
        return Err(Error::Internal("rectify: no re-fill ran".into()));
    };

    // 6. Accept or reject.
    if v.crossings > 0 || v.extra_positive_loops > 0 {
        return reject(format!(
            "the rectified boundary self-intersects ({} crossings)",
            v.crossings + v.extra_positive_loops
        ));
    }
    if v.flipped > 0 {
        return reject(format!(
            "the re-filled interior has {} flipped triangles",
            v.flipped
        ));
    }
    if !opts.allow_degenerate && v.degenerate > degenerate_before {
        return reject(format!(
            "{} triangles lose their area",
            v.degenerate - degenerate_before
        ));
    }
    let p_out = chart_pack(&out, good);
    if !(p_out > p_in * (1.0 + 1e-9)) {
        return reject(no_gain(p_out, p_in));
    }
    classic::scale_to_known_area(&mut out, positions, good, chart.area_3d());
    Ok(RectifyOutcome {
        uv: out,
        applied: true,
        reason: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::boundary_loops;
    use crate::metrics;
    use glam::Vec3;

    /// The chart (id 0) of `p` and `t`.
    fn chart<'a>(p: &'a [Vec3], t: &'a [[u32; 3]]) -> Patch<'a> {
        Patch::new(0, p, t).unwrap()
    }

    /// Deterministic noise in `[-1, 1)`.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        }
    }

    /// Unit cells `(i, j)` for which `keep(i, j)`, over an `nx x ny` grid: positions (z = 0) and triangles.
    fn cells(
        nx: usize,
        ny: usize,
        keep: impl Fn(usize, usize) -> bool,
    ) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        let p: Vec<Vec3> = (0..=ny)
            .flat_map(|j| (0..=nx).map(move |i| Vec3::new(i as f32, j as f32, 0.0)))
            .collect();
        let mut t = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                if keep(i, j) {
                    let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                    t.push([a, b, c]);
                    t.push([a, c, d]);
                }
            }
        }
        // Drop unused vertices.
        let mut map = vec![u32::MAX; p.len()];
        let mut q = Vec::new();
        for f in &t {
            for &v in f {
                if map[v as usize] == u32::MAX {
                    map[v as usize] = q.len() as u32;
                    q.push(p[v as usize]);
                }
            }
        }
        let t = t.iter().map(|f| f.map(|v| map[v as usize])).collect();
        (q, t)
    }

    /// UVs = positions with every boundary vertex except the corners moved by up to `amp` across its side,
    /// then rotated by `angle` and shifted.
    fn noisy_uv(p: &[Vec3], t: &[[u32; 3]], amp: f32, angle: f32) -> Vec<Vec2> {
        let mut rng = Lcg(11);
        let mut uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let loops = boundary_loops(t, p.len()).unwrap();
        for lp in &loops {
            let m = lp.len();
            for i in 0..m {
                let (a, b, c) = (
                    uv[lp[(i + m - 1) % m] as usize],
                    uv[lp[i] as usize],
                    uv[lp[(i + 1) % m] as usize],
                );
                let (d1, d2) = (b - a, c - b);
                if d1.perp_dot(d2).abs() > 1e-6 {
                    continue; // a corner
                }
                let normal = d1.normalize().perp();
                uv[lp[i] as usize] = b + normal * amp * rng.next();
            }
        }
        let r = Vec2::from_angle(angle);
        uv.iter()
            .map(|q| r.rotate(*q) + Vec2::new(5.0, -2.0))
            .collect()
    }

    fn boundary_edges_axis_aligned(uv: &[Vec2], t: &[[u32; 3]]) -> bool {
        let loops = boundary_loops(t, uv.len()).unwrap();
        loops.iter().all(|lp| {
            (0..lp.len()).all(|i| {
                let (a, b) = (uv[lp[i] as usize], uv[lp[(i + 1) % lp.len()] as usize]);
                a.x == b.x || a.y == b.y
            })
        })
    }

    #[test]
    fn the_turn_test_answers_as_the_arc_tangent() {
        let mut rng = Lcg(7);
        let mut v = || DVec2::new(rng.next() as f64, rng.next() as f64);
        for deg in [1.0f64, 30.0, 45.0, 90.0, 135.0, 179.0] {
            let turn = Turn::new(deg.to_radians());
            let exact = |a: DVec2, b: DVec2| a.perp_dot(b).atan2(a.dot(b)).abs() > deg.to_radians();
            for _ in 0..20_000 {
                let (a, b) = (v(), v());
                assert_eq!(turn.exceeded(a, b), exact(a, b), "{deg} {a} {b}");
            }
            // at and around the limit, and with edges too short or too long for the cosine
            let a = DVec2::new(1.0, 0.0);
            for k in -50..=50 {
                let t = deg.to_radians() + k as f64 * 1e-12;
                let b = DVec2::new(t.cos(), t.sin());
                for s in [1.0, 1e-120, 1e120, -1.0] {
                    assert_eq!(turn.exceeded(a * s, b), exact(a * s, b), "{deg} {k} {s}");
                }
            }
            assert_eq!(turn.exceeded(DVec2::ZERO, a), exact(DVec2::ZERO, a));
            let nan = DVec2::new(f64::NAN, 0.0);
            assert_eq!(turn.exceeded(nan, a), exact(nan, a));
        }
    }

    #[test]
    fn noisy_rectangle_becomes_an_exact_rectangle() {
        let (p, t) = cells(8, 4, |_, _| true);
        let uv = noisy_uv(&p, &t, 0.06, 0.4);
        let m0 = metrics::evaluate(&p, &t, &uv, &t);
        assert!(m0.s_rect > 1e-3 && m0.pack < 0.9, "input {m0:?}");
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(out.applied, "{:?}", out.reason);
        assert!(boundary_edges_axis_aligned(&out.uv, &t));
        let m = metrics::evaluate(&p, &t, &out.uv, &t);
        assert!(m.s_rect < 1e-6, "S_rect {}", m.s_rect);
        assert!(m.pack > 1.0 - 1e-5, "pack {}", m.pack);
        assert_eq!((m.flipped_faces, m.overlap, m.degenerate_uv), (0, 0.0, 0));
        assert!((m.area_uv - 32.0).abs() < 1e-3, "area {}", m.area_uv);
        // The sides keep their arc lengths up to one closure factor per axis: about 8 x 4.
        let (lo, hi) = out
            .uv
            .iter()
            .fold((Vec2::MAX, Vec2::MIN), |(l, h), q| (l.min(*q), h.max(*q)));
        let d = hi - lo;
        let (w, h) = (d.x.max(d.y), d.x.min(d.y));
        assert!((w / h - 2.0).abs() < 0.05, "{w} x {h}");
    }

    #[test]
    fn noisy_l_shape_gets_six_straight_runs() {
        let (p, t) = cells(6, 6, |i, j| i < 3 || j < 3);
        let uv = noisy_uv(&p, &t, 0.06, -0.25);
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(out.applied, "{:?}", out.reason);
        assert!(boundary_edges_axis_aligned(&out.uv, &t));
        let m = metrics::evaluate(&p, &t, &out.uv, &t);
        assert!(m.s_rect < 1e-6, "S_rect {}", m.s_rect);
        assert_eq!((m.flipped_faces, m.overlap), (0, 0.0));
        assert_eq!(m.boundary_chains, 6);
        // An L of three 3x3 squares fills 3/4 of its box.
        assert!((m.pack - 0.75).abs() < 0.02, "pack {}", m.pack);
        let loops = boundary_loops(&t, p.len()).unwrap();
        let distinct_x: std::collections::BTreeSet<u32> = loops[0]
            .iter()
            .map(|&v| out.uv[v as usize].x.to_bits())
            .collect();
        let distinct_y: std::collections::BTreeSet<u32> = loops[0]
            .iter()
            .map(|&v| out.uv[v as usize].y.to_bits())
            .collect();
        // Closed exactly: the vertical runs sit on 3 x-values, the horizontal ones on 3 y-values, plus the
        // vertices spaced along the other axis.
        assert!(distinct_x.len() <= 3 + 12 && distinct_y.len() <= 3 + 12);
    }

    #[test]
    fn a_spike_that_would_fold_onto_itself_is_rejected() {
        // A 20x4 block with a low roof (its top side, through (10, 6), snaps flat: a gain in pack) and a thin
        // spike on its right side, whose two edges snap onto one horizontal line.
        let p: Vec<Vec3> = [
            (0.0, 0.0),
            (20.0, 0.0),
            (20.0, 1.0),
            (24.0, 2.0),
            (20.0, 3.0),
            (20.0, 4.0),
            (10.0, 6.0),
            (0.0, 4.0),
        ]
        .iter()
        .map(|&(x, y)| Vec3::new(x, y, 0.0))
        .collect();
        let t = [
            [0, 1, 2],
            [0, 2, 4],
            [0, 4, 5],
            [0, 5, 6],
            [0, 6, 7],
            [2, 3, 4],
        ];
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(!out.applied);
        assert_eq!(out.uv, uv, "the input comes back unchanged");
        let reason = out.reason.unwrap();
        assert!(reason.contains("self-intersects"), "{reason}");
    }

    #[test]
    fn a_chart_that_cannot_gain_is_turned_down_before_its_solve() {
        // A 6x4 block with a thin spike on its right side: snapped, the spike folds onto one line and the new
        // outer loop (about the block in a box as wide as the spike's) cannot beat the input's pack (28 of 40).
        let p: Vec<Vec3> = [
            (0.0, 0.0),
            (6.0, 0.0),
            (6.0, 1.0),
            (10.0, 2.0),
            (6.0, 3.0),
            (6.0, 4.0),
            (0.0, 4.0),
        ]
        .iter()
        .map(|&(x, y)| Vec3::new(x, y, 0.0))
        .collect();
        let t = [[0, 1, 2], [0, 2, 4], [0, 4, 5], [0, 5, 6], [2, 3, 4]];
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(!out.applied);
        assert_eq!(out.uv, uv);
        // after a solve the crossing would be the reason (it is tested first): this one comes from the bound
        let reason = out.reason.unwrap();
        assert!(
            reason.starts_with("pack 0.5") && reason.ends_with("the input's 0.7000"),
            "{reason}"
        );
    }

    #[test]
    fn the_outer_loop_bounds_the_pack_of_a_valid_result() {
        for (nx, ny, keep) in [(8, 4, None), (6, 6, Some(3))] {
            let (p, t) = cells(nx, ny, |i, j| keep.is_none_or(|k| i < k || j < k));
            let uv = noisy_uv(&p, &t, 0.06, 0.3);
            let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
            assert!(out.applied, "{:?}", out.reason);
            let outer = &boundary_loops(&t, p.len()).unwrap()[0];
            let pts: Vec<DVec2> = outer
                .iter()
                .map(|&v| out.uv[v as usize].as_dvec2())
                .collect();
            let (bound, pack) = (polygon_pack(&pts), chart_pack(&out.uv, &t));
            assert!(
                pack > 0.7 && pack <= bound * (1.0 + 1e-6),
                "{pack} vs {bound}"
            );
        }
    }

    #[test]
    fn shapes_without_corners_or_gain_are_left_alone() {
        // A regular 16-gon fan: no corner sharper than 30 degrees.
        let mut p = vec![Vec3::ZERO];
        p.extend((0..16).map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 16.0;
            Vec3::new(a.cos(), a.sin(), 0.0)
        }));
        let t: Vec<[u32; 3]> = (0..16u32).map(|i| [0, 1 + i, 1 + (i + 1) % 16]).collect();
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(!out.applied);
        assert!(out.reason.unwrap().contains("corner"));
        // An exact rectangle is already perfect: no gain.
        let (p, t) = cells(3, 2, |_, _| true);
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        let out = rectify(&chart(&p, &t), &uv, &RectifyOptions::default()).unwrap();
        assert!(!out.applied);
        assert!(out.reason.unwrap().contains("pack"));
    }

    #[test]
    fn bad_input_is_an_error() {
        let (p, t) = cells(2, 2, |_, _| true);
        let uv: Vec<Vec2> = p.iter().map(|q| q.truncate()).collect();
        assert!(rectify(&chart(&p, &t), &uv[..3], &RectifyOptions::default()).is_err());
        let mut nan = uv.clone();
        nan[0] = Vec2::NAN;
        assert!(rectify(&chart(&p, &t), &nan, &RectifyOptions::default()).is_err());
        let o = RectifyOptions {
            snap_angle: 60.0,
            ..Default::default()
        };
        assert!(matches!(
            rectify(&chart(&p, &t), &uv, &o),
            Err(Error::InvalidOption { .. })
        ));
    }
}
