//! `artist_rmse` (protocol A): distance of a method's chart layout from the artist's, up to similarity.

use glam::{DVec2, Vec2};

/// How far a chart's UV layout `method_uv` is from the artist's `artist_uv` (METRICS.md, protocol A).
///
/// Both arrays are indexed by the same triangles `tris`. Only vertices used by a triangle count, and only
/// triangles whose three indices are in range of both arrays and whose corners are finite in both are used
/// (others are ignored). Steps: centre both layouts on their vertex mean; scale each to unit UV area
/// (sum of |triangle area| = 1); reflect the method's layout (u -> -u) when its total signed area has the
/// opposite sign of the artist's, so handedness agrees; rotate it by the best rotation (orthogonal Procrustes,
/// closed form `theta = atan2(sum m x a, sum m . a)`); return the RMSE of vertex positions.
///
/// Invariant to translation, uniform scale and rotation of either layout, and to a mirror image of the method's.
/// `NaN` when no triangle is usable or either layout has zero area.
///
/// ```
/// use dreamuv::metrics::artist_rmse;
/// use glam::Vec2;
/// let artist = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
/// let method: Vec<Vec2> = artist.iter().map(|p| Vec2::new(-3.0 * p.y + 5.0, 3.0 * p.x)).collect();
/// let r = artist_rmse(&method, &artist, &[[0, 1, 2], [0, 2, 3]]);
/// assert!(r < 1e-6);
/// ```
pub fn artist_rmse(method_uv: &[Vec2], artist_uv: &[Vec2], tris: &[[u32; 3]]) -> f64 {
    Reference::new(method_uv, artist_uv, tris).map_or(f64::NAN, |r| r.distance(method_uv))
}

/// The artist's side of [`artist_rmse`], normalised once: the usable triangles and vertices (chosen with the
/// method's layout as it was given) and the artist's centred unit-area layout with its signed area.
struct Reference {
    good: Vec<[u32; 3]>,
    verts: Vec<usize>,
    artist: Vec<DVec2>,
    signed: f64,
}

impl Reference {
    /// `None` where [`artist_rmse`] is NaN whatever the method's layout: no usable triangle, or the artist's
    /// layout has zero area.
    fn new(method_uv: &[Vec2], artist_uv: &[Vec2], tris: &[[u32; 3]]) -> Option<Reference> {
        let n = method_uv.len().min(artist_uv.len());
        let mut used = vec![false; n];
        let mut good: Vec<[u32; 3]> = Vec::with_capacity(tris.len());
        for t in tris {
            if t.iter().all(|&i| {
                (i as usize) < n
                    && method_uv[i as usize].is_finite()
                    && artist_uv[i as usize].is_finite()
            }) {
                good.push(*t);
                for &i in t {
                    used[i as usize] = true;
                }
            }
        }
        let verts: Vec<usize> = (0..n).filter(|&i| used[i]).collect();
        if verts.is_empty() {
            return None;
        }
        let (artist, signed) = normalise(artist_uv, &verts, &good)?;
        Some(Reference {
            good,
            verts,
            artist,
            signed,
        })
    }

    /// The distance of `method_uv` (the layout the reference was made with, or one stretched from it).
    fn distance(&self, method_uv: &[Vec2]) -> f64 {
        let Some((mut m, sm)) = normalise(method_uv, &self.verts, &self.good) else {
            return f64::NAN;
        };
        if (sm < 0.0) != (self.signed < 0.0) {
            for p in &mut m {
                p.x = -p.x;
            }
        }
        let (mut dot, mut cross) = (0.0, 0.0);
        for (p, q) in m.iter().zip(&self.artist) {
            dot += p.dot(*q);
            cross += p.perp_dot(*q);
        }
        let rot = DVec2::from_angle(cross.atan2(dot));
        let ss: f64 = m
            .iter()
            .zip(&self.artist)
            .map(|(p, q)| (rot.rotate(*p) - *q).length_squared())
            .sum();
        (ss / m.len() as f64).sqrt()
    }
}

/// The vertices `verts` of `uv` centred on their mean and scaled to unit area over the triangles `good`, and
/// the signed total area before scaling; `None` for zero (or non-finite) area.
fn normalise(uv: &[Vec2], verts: &[usize], good: &[[u32; 3]]) -> Option<(Vec<DVec2>, f64)> {
    let mean = verts.iter().map(|&i| uv[i].as_dvec2()).sum::<DVec2>() / verts.len() as f64;
    let (mut abs, mut signed) = (0.0, 0.0);
    for t in good {
        let [a, b, c] = t.map(|i| uv[i as usize].as_dvec2());
        let s = 0.5 * (b - a).perp_dot(c - a);
        abs += s.abs();
        signed += s;
    }
    if !(abs > 0.0 && abs.is_finite()) {
        return None;
    }
    let k = 1.0 / abs.sqrt();
    Some((
        verts
            .iter()
            .map(|&i| (uv[i].as_dvec2() - mean) * k)
            .collect(),
        signed,
    ))
}

/// Largest stretch [`artist_rmse_stretched`] tries, as `ln` of the factor along one axis (the other gets its
/// inverse): 1.5, a factor of 4.5 each way, 20 in the aspect ratio.
pub const MAX_LOG_STRETCH: f64 = 1.5;

/// [`artist_rmse`] once `method_uv` is stretched along its own axes by the factor that brings it closest to
/// the artist's: `u * e^s`, `v * e^-s` (area kept), `s` in `[-MAX_LOG_STRETCH, MAX_LOG_STRETCH]`. Returns the
/// distance and `s`.
///
/// What is left of the distance once a chart's proportions are the artist's: artists size a chart's two
/// directions to the texture they paint into (texel density differs along u and v), which no flattener can
/// know from the surface. Meaningful for layouts aligned to their box (a method with `+align`, `+rectify`,
/// `+straighten`, the learned ones), whose axes are the chart's own. `s` comes from a grid of steps of 0.05
/// refined by golden-section search around the best grid point (the distance need not be unimodal in `s`).
/// `(NaN, 0)` where [`artist_rmse`] is NaN.
///
/// ```
/// use dreamuv::metrics::{artist_rmse, artist_rmse_stretched};
/// use glam::Vec2;
/// let artist = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(2.0, 1.0), Vec2::new(0.0, 1.0)];
/// let method = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]; // a square where the artist has 2:1
/// let t = [[0, 1, 2], [0, 2, 3]];
/// assert!(artist_rmse(&method, &artist, &t) > 0.1);
/// let (r, s) = artist_rmse_stretched(&method, &artist, &t);
/// assert!(r < 1e-4 && (s - 0.5 * 2f64.ln()).abs() < 1e-3);
/// ```
pub fn artist_rmse_stretched(
    method_uv: &[Vec2],
    artist_uv: &[Vec2],
    tris: &[[u32; 3]],
) -> (f64, f64) {
    // the artist's side once; every stretch of a finite layout is finite, so the usable triangles stay the same
    let Some(reference) = Reference::new(method_uv, artist_uv, tris) else {
        return (f64::NAN, 0.0);
    };
    let mut buf = method_uv.to_vec();
    let mut at = |s: f64| {
        let (x, y) = (s.exp() as f32, (-s).exp() as f32);
        for (b, p) in buf.iter_mut().zip(method_uv) {
            *b = Vec2::new(p.x * x, p.y * y);
        }
        reference.distance(&buf)
    };
    let none = at(0.0);
    if !none.is_finite() {
        return (f64::NAN, 0.0);
    }
    const STEP: f64 = 0.05;
    let steps = (MAX_LOG_STRETCH / STEP).round() as i32;
    let (mut best, mut bs) = (none, 0.0);
    for i in (-steps..=steps).filter(|&i| i != 0) {
        let s = f64::from(i) * STEP;
        let r = at(s);
        if r < best {
            (best, bs) = (r, s);
        }
    }
    // golden-section search on [bs - STEP, bs + STEP], kept only where it improves on the grid
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (
        (bs - STEP).max(-MAX_LOG_STRETCH),
        (bs + STEP).min(MAX_LOG_STRETCH),
    );
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (at(c), at(d));
    for _ in 0..20 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = at(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = at(d);
        }
    }
    for (s, r) in [(c, fc), (d, fd)] {
        if r < best {
            (best, bs) = (r, s);
        }
    }
    (best, bs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> (Vec<Vec2>, Vec<[u32; 3]>) {
        // 3x2 quads over a 4x3 vertex grid, with a non-uniform spacing so it has no symmetry.
        let xs = [0.0, 1.0, 1.5, 3.0];
        let ys = [0.0, 0.7, 2.0];
        let uv: Vec<Vec2> = ys
            .iter()
            .flat_map(|&y| xs.iter().map(move |&x| Vec2::new(x, y)))
            .collect();
        let mut t = Vec::new();
        for j in 0..2u32 {
            for i in 0..3u32 {
                let a = j * 4 + i;
                t.push([a, a + 1, a + 5]);
                t.push([a, a + 5, a + 4]);
            }
        }
        (uv, t)
    }

    #[test]
    fn a_stretch_along_the_axes_is_found_and_undone() {
        let (artist, t) = grid();
        // the artist's grid squeezed along u (and rotated: the stretch is along the method's own axes)
        let k = 1.7f32;
        let squeezed: Vec<Vec2> = artist.iter().map(|p| Vec2::new(p.x / k, p.y * k)).collect();
        let (c, s) = (0.3f32.cos(), 0.3f32.sin());
        let artist_rot: Vec<Vec2> = artist
            .iter()
            .map(|p| Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y))
            .collect();
        let plain = artist_rmse(&squeezed, &artist_rot, &t);
        let (r, st) = artist_rmse_stretched(&squeezed, &artist_rot, &t);
        assert!(plain > 0.05, "{plain}");
        assert!(r < 1e-4, "{r}");
        assert!((st - f64::from(k).ln()).abs() < 1e-3, "{st}");
        // nothing to undo: the distance stays 0 at no stretch, and it never exceeds the plain distance
        let (r0, s0) = artist_rmse_stretched(&artist, &artist, &t);
        assert!(r0 < 1e-6 && s0.abs() < 1e-3, "{r0} {s0}");
        let bent: Vec<Vec2> = artist
            .iter()
            .map(|p| Vec2::new(p.x + 0.3 * p.y * p.y, p.y))
            .collect();
        assert!(artist_rmse_stretched(&bent, &artist, &t).0 <= artist_rmse(&bent, &artist, &t));
        // no usable triangle
        let (rn, sn) = artist_rmse_stretched(&artist, &artist, &[]);
        assert!(rn.is_nan() && sn == 0.0);
    }

    #[test]
    fn similarity_and_mirror_give_zero() {
        let (artist, t) = grid();
        let (c, s) = (0.8f32.cos(), 0.8f32.sin());
        let sim: Vec<Vec2> = artist
            .iter()
            .map(|p| 2.5 * Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y) + Vec2::new(-4.0, 7.0))
            .collect();
        assert!(artist_rmse(&sim, &artist, &t) < 1e-6);
        let mirrored: Vec<Vec2> = sim.iter().map(|p| Vec2::new(-p.x, p.y)).collect();
        assert!(artist_rmse(&mirrored, &artist, &t) < 1e-6);
        // and the other way round: the artist's chart mirrored, the method's not
        assert!(artist_rmse(&sim, &mirrored, &t) < 1e-6);
    }

    #[test]
    fn distortion_gives_a_known_positive_value() {
        let (artist, t) = grid();
        let bent: Vec<Vec2> = artist
            .iter()
            .map(|p| Vec2::new(p.x + 0.3 * p.y * p.y, p.y))
            .collect();
        let r = artist_rmse(&bent, &artist, &t);
        assert!(r > 0.01 && r.is_finite(), "{r}");
        // an unused vertex far away changes nothing
        let (mut a2, mut b2) = (artist.clone(), bent.clone());
        a2.push(Vec2::splat(1e6));
        b2.push(Vec2::splat(f32::NAN));
        assert!((artist_rmse(&b2, &a2, &t) - r).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_are_nan() {
        let (artist, t) = grid();
        let flat = vec![Vec2::ZERO; artist.len()];
        assert!(artist_rmse(&flat, &artist, &t).is_nan());
        assert!(artist_rmse(&artist, &artist, &[]).is_nan());
        assert!(artist_rmse(&artist, &artist, &[[0, 1, 99]]).is_nan());
    }
}
