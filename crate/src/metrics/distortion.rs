//! Per-face distortion: the 2x2 Jacobian of the map UV -> 3D and its singular values.
//!
//! The 3D triangle is written in its own orthonormal frame ([`crate::mesh::local_frame`]: e1 along edge 0->1,
//! e2 = n x e1), so the map between the two triangles is a 2x2 matrix `J = Q * inv(U)`, with `Q` the 3D edge
//! vectors `(p1 - p0, p2 - p0)` and `U` the UV edge vectors `(t1 - t0, t2 - t0)` as columns.

use glam::{DVec2, DVec3};

/// `J = Q * inv(U)` as `[[j00, j01], [j10, j11]]` (row-major); `None` when `U` is singular or the result is not
/// finite.
pub(crate) fn jacobian(p: [DVec3; 3], t: [DVec2; 3]) -> Option<[[f64; 2]; 2]> {
    let (q1, q2) = crate::mesh::local_frame(p[0], p[1], p[2]);
    let (u1, u2) = (t[1] - t[0], t[2] - t[0]);
    let det = u1.perp_dot(u2);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // inv(U) = 1/det [[u2.y, -u2.x], [-u1.y, u1.x]]  (U = [[u1.x, u2.x], [u1.y, u2.y]])
    let inv = [[u2.y / det, -u2.x / det], [-u1.y / det, u1.x / det]];
    let q = [[q1.x, q2.x], [q1.y, q2.y]];
    let mut j = [[0.0; 2]; 2];
    for (r, row) in j.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = q[r][0] * inv[0][c] + q[r][1] * inv[1][c];
        }
    }
    j.iter().flatten().all(|v| v.is_finite()).then_some(j)
}

/// Singular values `(s1, s2)`, `s1 >= s2 >= 0`, of a 2x2 matrix (closed form, no iteration).
///
/// With `E = (a+d)/2, F = (a-d)/2, G = (c+b)/2, H = (c-b)/2`: `s1 = hypot(E,H) + hypot(F,G)`,
/// `s2 = |hypot(E,H) - hypot(F,G)|`.
pub(crate) fn singular_values(j: [[f64; 2]; 2]) -> (f64, f64) {
    let [[a, b], [c, d]] = j;
    let e = 0.5 * (a + d);
    let f = 0.5 * (a - d);
    let g = 0.5 * (c + b);
    let h = 0.5 * (c - b);
    let q = e.hypot(h);
    let r = f.hypot(g);
    (q + r, (q - r).abs())
}

/// `[E_conf, E_iso]` of one face: `s1/s2` and `max(s1/k, k/s2)`, where `k` is the layout's UV scale factor
/// (the UV is scaled by `k` before measuring, which divides the Jacobian by `k`). `None` if undefined.
pub(crate) fn face_values(p: [DVec3; 3], t: [DVec2; 3], k: f64) -> Option<[f64; 2]> {
    let (s1, s2) = singular_values(jacobian(p, t)?);
    if s2 <= 0.0 || !s1.is_finite() {
        return None;
    }
    let conf = s1 / s2;
    let iso = (s1 / k).max(k / s2);
    (conf.is_finite() && iso.is_finite()).then_some([conf, iso])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_values_known() {
        let (s1, s2) = singular_values([[2.0, 0.0], [0.0, 1.0]]);
        assert!((s1 - 2.0).abs() < 1e-15 && (s2 - 1.0).abs() < 1e-15);
        // rotation by 30 degrees times diag(3, 0.5): singular values 3 and 0.5
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (s1, s2) = singular_values([[3.0 * c, -0.5 * s], [3.0 * s, 0.5 * c]]);
        assert!((s1 - 3.0).abs() < 1e-14 && (s2 - 0.5).abs() < 1e-14);
        // a reflection has singular values 1, 1
        let (s1, s2) = singular_values([[0.0, 1.0], [1.0, 0.0]]);
        assert!((s1 - 1.0).abs() < 1e-15 && (s2 - 1.0).abs() < 1e-15);
        // shear [[1, 1], [0, 1]]: s1 s2 = 1, s1^2 + s2^2 = 3
        let (s1, s2) = singular_values([[1.0, 1.0], [0.0, 1.0]]);
        assert!((s1 * s2 - 1.0).abs() < 1e-14 && (s1 * s1 + s2 * s2 - 3.0).abs() < 1e-14);
    }
}
