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
        return f64::NAN;
    }
    // Centred, unit-area copies; returns (points, signed total area) or None for zero area.
    let normalise = |uv: &[Vec2]| -> Option<(Vec<DVec2>, f64)> {
        let mean = verts.iter().map(|&i| uv[i].as_dvec2()).sum::<DVec2>() / verts.len() as f64;
        let (mut abs, mut signed) = (0.0, 0.0);
        for t in &good {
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
    };
    let (Some((mut m, sm)), Some((a, sa))) = (normalise(method_uv), normalise(artist_uv)) else {
        return f64::NAN;
    };
    if (sm < 0.0) != (sa < 0.0) {
        for p in &mut m {
            p.x = -p.x;
        }
    }
    let (mut dot, mut cross) = (0.0, 0.0);
    for (p, q) in m.iter().zip(&a) {
        dot += p.dot(*q);
        cross += p.perp_dot(*q);
    }
    let rot = DVec2::from_angle(cross.atan2(dot));
    let ss: f64 = m
        .iter()
        .zip(&a)
        .map(|(p, q)| (rot.rotate(*p) - *q).length_squared())
        .sum();
    (ss / m.len() as f64).sqrt()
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
