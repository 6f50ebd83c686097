//! Known-answer tests for [`super::evaluate`] and friends.

use super::*;
use crate::signed_area_2d;

const EPS: f64 = 1e-9;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= EPS * (1.0 + b.abs())
}

macro_rules! assert_close {
    ($a:expr, $b:expr) => {{
        let (a, b) = ($a as f64, $b as f64);
        assert!(close(a, b), "{} = {a}, expected {b}", stringify!($a));
    }};
}

/// The UV layout lifted into 3D unchanged (z = 0): an isometric layout.
fn flat(uv: &[Vec2]) -> Vec<Vec3> {
    uv.iter().map(|p| Vec3::new(p.x, p.y, 0.0)).collect()
}

/// Unit square at `(x, y)`, vertices appended to `uv`, two CCW triangles appended to `f`.
fn add_square(uv: &mut Vec<Vec2>, f: &mut Vec<[u32; 3]>, x: f32, y: f32, s: f32) {
    let b = uv.len() as u32;
    uv.extend([
        Vec2::new(x, y),
        Vec2::new(x + s, y),
        Vec2::new(x + s, y + s),
        Vec2::new(x, y + s),
    ]);
    f.push([b, b + 1, b + 2]);
    f.push([b, b + 2, b + 3]);
}

fn unit_square() -> (Vec<Vec2>, Vec<[u32; 3]>) {
    let (mut uv, mut f) = (Vec::new(), Vec::new());
    add_square(&mut uv, &mut f, 0.0, 0.0, 1.0);
    (uv, f)
}

#[test]
fn unit_square_is_ideal() {
    let (uv, f) = unit_square();
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    assert_eq!(
        (m.faces, m.valid_faces, m.degenerate_uv, m.bad_faces),
        (2, 2, 0, 0)
    );
    assert_close!(m.e_conf, 1.0);
    assert_close!(m.e_conf_median, 1.0);
    assert_close!(m.e_conf_max, 1.0);
    assert_close!(m.e_iso, 1.0);
    assert_close!(m.e_iso_median, 1.0);
    assert_close!(m.e_iso_max, 1.0);
    assert_eq!(m.overlap, 0.0);
    assert_close!(m.pack, 1.0);
    assert_eq!(m.s_rect, 0.0);
    assert_eq!(m.boundary_chains, 4);
    assert_eq!(
        (m.islands, m.flipped, m.flipped_faces, m.mirrored_islands),
        (1, 0.0, 0, 0)
    );
    assert_close!(m.area_3d, 1.0);
    assert_close!(m.area_uv, 1.0);
}

#[test]
fn tilted_scaled_square_is_still_isometric_after_normalisation() {
    // 3D: a square of side 2 in the plane spanned by (1,0,1)/sqrt2 and (0,1,0); UV: the unit square.
    let (uv, f) = unit_square();
    let ea = Vec3::new(1.0, 0.0, 1.0).normalize();
    let p: Vec<Vec3> = uv
        .iter()
        .map(|t| 2.0 * (t.x * ea + t.y * Vec3::Y))
        .collect();
    let m = evaluate(&p, &f, &uv, &f);
    assert!((m.e_conf - 1.0).abs() < 1e-6, "{}", m.e_conf);
    assert!((m.e_iso - 1.0).abs() < 1e-6, "{}", m.e_iso);
    assert!((m.area_3d - 4.0).abs() < 1e-6);
}

#[test]
fn stretch_diag_2_1_has_known_singular_values() {
    // UV = diag(2, 1) times the 3D frame: J (UV -> 3D) = diag(1/2, 1), s1 = 1, s2 = 1/2, E_conf = 2.
    // E_iso: UV area 1 vs 3D area 1/2, so k = sqrt(1/2); s/k = (sqrt2, 1/sqrt2): max(sqrt2, sqrt2) = sqrt2.
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let uv = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::Y];
    let f = [[0, 1, 2]];
    let m = evaluate(&p, &f, &uv, &f);
    assert_close!(m.e_conf, 2.0);
    assert_close!(m.e_conf_max, 2.0);
    assert_close!(m.e_iso, 2f64.sqrt());
    let d = face_distortion(&p, &f, &uv, &f);
    assert_close!(d[0][0], 2.0);
    assert_close!(d[0][1], 2f64.sqrt());

    // A pure shear UV = [[1, 1], [0, 1]] of the unit square: s1 s2 = 1, s1^2 + s2^2 = 3, so
    // s1/s2 = s1^2 = (3 + sqrt5) / 2; area is kept, so E_iso = max(s1, 1/s2) = s1 = sqrt((3 + sqrt5)/2).
    let (sq, f) = unit_square();
    let sheared: Vec<Vec2> = sq.iter().map(|t| Vec2::new(t.x + t.y, t.y)).collect();
    let m = evaluate(&flat(&sq), &f, &sheared, &f);
    let s1sq = (3.0 + 5f64.sqrt()) / 2.0;
    assert!((m.e_conf - s1sq).abs() < 1e-6, "{}", m.e_conf);
    assert!((m.e_iso - s1sq.sqrt()).abs() < 1e-6, "{}", m.e_iso);
}

#[test]
fn means_medians_and_maxima_are_area_weighted() {
    // Face A: 3D area 2, UV stretched 2x in u (E_conf 2). Face B: 3D area 1/2, isometric (E_conf 1).
    let p = [
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(10.0, 0.0, 0.0),
        Vec3::new(11.0, 0.0, 0.0),
        Vec3::new(10.0, 1.0, 0.0),
    ];
    let uv = [
        Vec2::ZERO,
        Vec2::new(4.0, 0.0),
        Vec2::new(0.0, 2.0),
        Vec2::new(10.0, 0.0),
        Vec2::new(11.0, 0.0),
        Vec2::new(10.0, 1.0),
    ];
    let f = [[0, 1, 2], [3, 4, 5]];
    let m = evaluate(&p, &f, &uv, &f);
    // mean (2*2 + 0.5*1) / 2.5 = 1.8; median: half the weight (1.25) is reached at A's value 2.
    assert_close!(m.e_conf, 1.8);
    assert_close!(m.e_conf_median, 2.0);
    assert_close!(m.e_conf_max, 2.0);
    // k = sqrt(2.5 / 4.5) = sqrt5/3. A: (s1, s2) = (1, 1/2) -> max(1/k, 2k) = 2k. B: max(1/k, k) = 1/k.
    let k = 5f64.sqrt() / 3.0;
    assert_close!(m.e_iso, (2.0 * 2.0 * k + 0.5 / k) / 2.5);
    assert_close!(m.e_iso_median, 2.0 * k);
    assert_close!(m.e_iso_max, 2.0 * k);
    assert_eq!(m.islands, 2);
    // the sampler's score is the same E_conf and pack, bit for bit
    let [e_conf, pack] = e_conf_and_pack(&p, &f, &uv, &f);
    assert_eq!(
        (e_conf.to_bits(), pack.to_bits()),
        (m.e_conf.to_bits(), m.pack.to_bits())
    );
    assert_close!(pack, (4.0 + 0.5) / (11.0 * 2.0));
}

#[test]
fn two_identical_copies_overlap_half() {
    // sum |A| = 2, union = 1: overlap (2 - 1) / 2 = 1/2. Separate UV vertices: two islands; pack 2 / 1.
    let (mut uv, mut f) = unit_square();
    add_square(&mut uv, &mut f, 0.0, 0.0, 1.0);
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    assert_eq!(m.overlap, 0.5);
    assert_eq!(m.islands, 2);
    assert_close!(m.pack, 2.0);
    assert_eq!(overlap(&uv, &f), 0.5);
}

#[test]
fn half_overlapping_squares() {
    // [0,1]^2 and [0.5,1.5]x[0,1]: sum |A| = 2, union = 1.5, overlap (2 - 1.5) / 2 = 1/4.
    // Pack: 2 / (1.5 * 1).
    let (mut uv, mut f) = unit_square();
    add_square(&mut uv, &mut f, 0.5, 0.0, 1.0);
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    assert_eq!(m.overlap, 0.25);
    assert_close!(m.pack, 2.0 / 1.5);
    // Orientation does not matter: the second square mirrored (clockwise) overlaps just the same.
    let mirrored: Vec<[u32; 3]> = f
        .iter()
        .enumerate()
        .map(|(i, t)| if i >= 2 { [t[0], t[2], t[1]] } else { *t })
        .collect();
    assert_eq!(overlap(&uv, &mirrored), 0.25);
}

#[test]
fn zig_zag_boundary_has_known_s_rect() {
    // A 4x1 rectangle whose bottom edge zig-zags: (0,0) (1,h) (2,0) (3,h) (4,0), h = 1/4.
    // Turns: 2 atan(h) = 28 degrees at the zig-zag vertices (no corner), 90 + atan(h) at (0,0) and (4,0),
    // 90 at the top corners. Chains: bottom (5 points), right, top (5 collinear points), left.
    // Bottom chain PCA: centroid (2, 2h/5), sxx = 2, syy = 6h^2/25, sxy = 0, so the line is horizontal and the
    // RMSE is h sqrt6 / 5. Scaled by 1/4 (longest box side 4): RMSE h sqrt6 / 20, length sqrt(1 + h^2).
    // The other chains are straight, lengths 1/4 + 1 + 1/4. S_rect = sqrt(1+h^2) h sqrt6/20 / (sqrt(1+h^2) + 1.5).
    let h = 0.25f32;
    let mut uv: Vec<Vec2> = (0..5)
        .map(|i| Vec2::new(i as f32, if i % 2 == 1 { h } else { 0.0 }))
        .collect();
    uv.extend((0..5).map(|k| Vec2::new(4.0 - k as f32, 1.0))); // 5..9: top, right to left; x = k at 9 - k
    let f: Vec<[u32; 3]> = (0..4u32)
        .flat_map(|i| [[i, i + 1, 8 - i], [i, 8 - i, 9 - i]])
        .collect();
    assert!(f.iter().all(|t| signed_area_2d(&uv, t) > 0.0));
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    let h = h as f64;
    let l = (1.0 + h * h).sqrt();
    let expected = l * h * 6f64.sqrt() / 20.0 / (l + 1.5);
    assert_close!(m.s_rect, expected);
    assert_eq!(m.boundary_chains, 4);
    assert_eq!(s_rect(&uv, &f), (m.s_rect, 4));
    assert_close!(m.e_conf, 1.0);
    assert_eq!(m.overlap, 0.0);

    // Known property: with sharp teeth (h = 0.9, turns of 2 atan(0.9) = 84 degrees) every bottom edge is its
    // own 2-vertex chain of RMSE 0: 4 + right + top + left = 7 chains, S_rect = 0.
    let mut sharp = uv.clone();
    for p in sharp.iter_mut().take(5) {
        if p.y > 0.0 {
            p.y = 0.9;
        }
    }
    assert!(f.iter().all(|t| signed_area_2d(&sharp, t) > 0.0));
    let (s, chains) = s_rect(&sharp, &f);
    assert!(s.abs() < 1e-12, "{s}");
    assert_eq!(chains, 7);
}

#[test]
fn two_islands_have_known_pack() {
    // Unit squares at [0,1]^2 and [2,3]x[0,1]: bounding box 3 x 1, pack 2/3.
    let (mut uv, mut f) = unit_square();
    add_square(&mut uv, &mut f, 2.0, 0.0, 1.0);
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    assert_eq!(m.islands, 2);
    assert_close!(m.pack, 2.0 / 3.0);
    assert_eq!(m.overlap, 0.0);
    assert_eq!(m.s_rect, 0.0);
    assert_eq!(m.boundary_chains, 8);
    let (ids, n) = island_ids(&uv, &f);
    assert_eq!((ids, n), (vec![0, 0, 1, 1], 2));
}

#[test]
fn islands_touching_at_one_vertex_are_one_island() {
    // Two triangles sharing only UV vertex 0 (a bow tie): one island (shared vertex), non-manifold boundary
    // vertex; chaining walks both triangles (6 straight chains) instead of failing.
    let uv = [
        Vec2::ZERO,
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(-1.0, 0.0),
        Vec2::new(-1.0, -1.0),
    ];
    let f = [[0, 1, 2], [0, 3, 4]];
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    assert_eq!(m.islands, 1);
    assert_eq!(m.boundary_chains, 6);
    assert_eq!(m.s_rect, 0.0);
    assert_close!(m.pack, 1.0 / 4.0);
}

#[test]
fn mirrored_island_is_counted_but_not_flipped() {
    // The unit square laid out mirrored (u -> -u): every face has negative signed area, the island's total is
    // negative, so no face is against its island's majority. Distortion is unchanged (a reflection).
    let (sq, f) = unit_square();
    let uv: Vec<Vec2> = sq.iter().map(|t| Vec2::new(-t.x, t.y)).collect();
    let m = evaluate(&flat(&sq), &f, &uv, &f);
    assert_eq!(
        (m.mirrored_islands, m.flipped, m.flipped_faces),
        (1, 0.0, 0)
    );
    assert_close!(m.e_conf, 1.0);
    assert_close!(m.e_iso, 1.0);
    assert_eq!(m.overlap, 0.0);
    assert_close!(m.pack, 1.0);

    // Next to a normal island: 2 islands, 1 mirrored, still nothing flipped.
    let (mut uv2, mut f2) = (uv.clone(), f.clone());
    add_square(&mut uv2, &mut f2, 3.0, 0.0, 1.0);
    let (mut p2, mut g2) = (sq.clone(), f.clone());
    add_square(&mut p2, &mut g2, 3.0, 0.0, 1.0);
    let m = evaluate(&flat(&p2), &g2, &uv2, &f2);
    assert_eq!((m.islands, m.mirrored_islands, m.flipped_faces), (2, 1, 0));
}

#[test]
fn one_flipped_triangle_in_an_island() {
    // A strip of 3 unit quads (6 triangles). Face 2's UV corners are listed in the opposite order (same UV
    // triangle, opposite winding against its 3D face): signed area -1/2 against an island total of +2.
    // flipped = 1/6; the island is not mirrored; the UV region, hence overlap, is unchanged.
    let uv: Vec<Vec2> = (0..8)
        .map(|i| Vec2::new((i % 4) as f32, (i / 4) as f32))
        .collect();
    let f: Vec<[u32; 3]> = (0..3u32)
        .flat_map(|i| [[i, i + 1, 5 + i], [i, 5 + i, 4 + i]])
        .collect();
    let mut ft = f.clone();
    ft[2] = [ft[2][0], ft[2][2], ft[2][1]];
    let m = evaluate(&flat(&uv), &f, &uv, &ft);
    assert_eq!(m.flipped_faces, 1);
    assert_close!(m.flipped, 1.0 / 6.0);
    assert_eq!((m.islands, m.mirrored_islands), (1, 0));
    assert_eq!(m.overlap, 0.0);
    assert_eq!(m.valid_faces, 6);
}

#[test]
fn degenerate_faces_are_counted_and_excluded() {
    let (mut uv, mut f) = unit_square();
    let mut p = flat(&uv);
    // Face 2: a real 3D triangle (area 1/2) whose UV is collinear (zero UV area).
    p.push(Vec3::new(2.0, 0.0, 0.0));
    uv.push(Vec2::new(1.0, 0.5));
    f.push([1, 4, 2]);
    // Face 3: a 3D triangle with collinear corners (zero 3D area) but a UV triangle inside the square.
    p.push(Vec3::new(0.5, 0.0, 0.0));
    uv.push(Vec2::new(0.5, 0.5));
    f.push([0, 1, 5]);
    let fuv = f.clone();
    // for face 3 the 3D corners are 0, 1 and the collinear point 5; its UV corner 5 is (0.5, 0.5)
    let m = evaluate(&p, &f, &uv, &fuv);
    assert_eq!(
        (m.faces, m.valid_faces, m.degenerate_uv, m.degenerate_3d),
        (4, 2, 2, 1)
    );
    assert_eq!(m.bad_faces, 0);
    assert_close!(m.e_conf, 1.0);
    assert_close!(m.e_conf_max, 1.0);
    assert_close!(m.e_iso, 1.0);
    // Face 3 lies inside the square: it overlaps (area 1/4 of 1.25 total).
    assert_close!(m.overlap, 0.25 / 1.25);
    let d = face_distortion(&p, &f, &uv, &fuv);
    assert_eq!(d.len(), 4);
    assert!(d[2][0].is_nan() && d[3][1].is_nan());
    assert_close!(d[0][0], 1.0);
    // the degenerate UV face is not counted as flipped either way
    assert_eq!(m.flipped_faces, 0);
    let [e_conf, pack] = e_conf_and_pack(&p, &f, &uv, &fuv);
    assert_eq!(
        (e_conf.to_bits(), pack.to_bits()),
        (m.e_conf.to_bits(), m.pack.to_bits())
    );
}

#[test]
fn bad_inputs_do_not_panic() {
    let (uv, f) = unit_square();
    let p = flat(&uv);

    // Empty layout.
    let m = evaluate(&[], &[], &[], &[]);
    assert_eq!((m.faces, m.valid_faces, m.islands), (0, 0, 0));
    assert!(m.e_conf.is_nan() && m.overlap.is_nan() && m.pack.is_nan() && m.s_rect.is_nan());
    assert!(m.flipped.is_nan());

    // NaN UV at a vertex both faces use.
    let mut nan_uv = uv.clone();
    nan_uv[0] = Vec2::new(f32::NAN, 0.0);
    let m = evaluate(&p, &f, &nan_uv, &f);
    assert_eq!(
        (m.valid_faces, m.bad_faces, m.degenerate_uv, m.islands),
        (0, 2, 2, 0)
    );
    assert!(m.e_conf.is_nan() && m.overlap.is_nan());

    // NaN in a vertex only one face uses: the other face is scored normally.
    let mut nan_uv = uv.clone();
    nan_uv[1] = Vec2::splat(f32::NAN);
    let m = evaluate(&p, &f, &nan_uv, &f);
    assert_eq!((m.valid_faces, m.bad_faces, m.islands), (1, 1, 1));
    assert_close!(m.e_conf, 1.0);
    assert_eq!(m.overlap, 0.0);

    // NaN / infinite 3D positions.
    let mut nan_p = p.clone();
    nan_p[3] = Vec3::new(0.0, f32::INFINITY, 0.0);
    let m = evaluate(&nan_p, &f, &uv, &f);
    assert_eq!((m.valid_faces, m.bad_faces, m.degenerate_3d), (1, 1, 1));
    assert_close!(m.pack, 1.0);

    // Indices out of range, and face lists of different lengths.
    let mut f2 = f.clone();
    f2.push([0, 1, 99]);
    let m = evaluate(&p, &f2, &uv, &f2);
    assert_eq!((m.faces, m.valid_faces, m.bad_faces), (3, 2, 1));
    assert_close!(m.e_conf, 1.0);
    let m = evaluate(&p, &f2, &uv, &f);
    assert_eq!((m.faces, m.valid_faces, m.bad_faces), (3, 2, 1));
    let d = face_distortion(&p, &f, &uv, &f2);
    assert_eq!(d.len(), 3);
    assert!(d[2][0].is_nan());

    // Repeated indices (a face with a collapsed corner) and all-NaN data.
    let m = evaluate(&p, &[[0, 0, 1]], &uv, &[[0, 0, 1]]);
    assert_eq!(m.valid_faces, 0);
    let all_nan = vec![Vec2::splat(f32::NAN); 4];
    let m = evaluate(&p, &f, &all_nan, &f);
    assert_eq!(m.islands, 0);
    assert!(overlap(&all_nan, &f).is_nan());
    assert!(s_rect(&all_nan, &f).0.is_nan());
    assert_eq!(island_ids(&all_nan, &f).1, 0);

    // Huge and tiny coordinates still work.
    let big: Vec<Vec2> = uv.iter().map(|t| *t * 1e30).collect();
    let m = evaluate(&p, &f, &big, &f);
    assert_eq!(m.overlap, 0.0);
    assert_close!(m.e_conf, 1.0);
    let tiny: Vec<Vec2> = uv.iter().map(|t| *t * 1e-30).collect();
    let m = evaluate(&p, &f, &tiny, &f);
    assert_eq!(m.overlap, 0.0);
    assert_close!(m.pack, 1.0);
}

#[test]
fn metrics_round_trip_through_json_with_nan() {
    let m = evaluate(&[], &[], &[], &[]);
    let s = serde_json::to_string(&m).unwrap();
    assert!(s.contains("\"e_conf\":null"), "{s}");
    let back: Metrics = serde_json::from_str(&s).unwrap();
    assert!(back.e_conf.is_nan() && back.pack.is_nan());
    let (uv, f) = unit_square();
    let m = evaluate(&flat(&uv), &f, &uv, &f);
    let back: Metrics = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(back, m);
}

/// Timing of the union on a 20,000-triangle layout: `cargo test -p dreamuv --lib metrics::tests::speed --
/// --ignored --nocapture`. Prints, asserts nothing about time.
#[test]
#[ignore]
fn speed_20k_triangles() {
    let n = 100u32; // 100 x 100 quads = 20,000 triangles
    let mut uv = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            // a gentle wave so edges are not axis aligned
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            uv.push(Vec2::new(
                x + 0.003 * (7.0 * y).sin(),
                y + 0.003 * (5.0 * x).cos(),
            ));
        }
    }
    let mut f = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            f.push([a, a + 1, a + n + 2]);
            f.push([a, a + n + 2, a + n + 1]);
        }
    }
    let p = flat(&uv);
    let t = std::time::Instant::now();
    let o = overlap(&uv, &f);
    let t_overlap = t.elapsed();
    let t = std::time::Instant::now();
    let m = evaluate(&p, &f, &uv, &f);
    let t_eval = t.elapsed();
    // Same count, heavily overlapping: the right half of the grid rotated by 30 degrees onto the left half.
    let (c, s) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
    let folded: Vec<Vec2> = uv
        .iter()
        .map(|q| {
            if q.x > 0.5 {
                let d = *q - Vec2::splat(0.5);
                Vec2::splat(0.5) + Vec2::new(c * d.x - s * d.y, s * d.x + c * d.y)
                    - Vec2::new(0.4, 0.0)
            } else {
                *q
            }
        })
        .collect();
    let t = std::time::Instant::now();
    let o2 = overlap(&folded, &f);
    let t_folded = t.elapsed();
    // Worst case: a soup of 20,000 random triangles spanning the whole square (millions of edge crossings).
    let mut st: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        (st % 10_000) as f32 / 10_000.0
    };
    let soup_uv: Vec<Vec2> = (0..60_000).map(|_| Vec2::new(next(), next())).collect();
    let soup: Vec<[u32; 3]> = (0..20_000u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    let t = std::time::Instant::now();
    let o3 = overlap(&soup_uv, &soup);
    let t_soup = t.elapsed();
    println!(
        "20k triangles: overlap {o} in {t_overlap:?}; evaluate (all metrics) in {t_eval:?}; \
         heavily overlapping layout: overlap {o2:.4} in {t_folded:?}; e_conf {}; \
         20k-triangle random soup: overlap {o3:.4} in {t_soup:?}",
        m.e_conf
    );
    assert_eq!(o, 0.0);
    assert!(o2 > 0.0);
}

/// A wavy `n x n` quad grid over the unit square (no overlaps, no axis-aligned interior edges).
fn wavy_grid(n: u32) -> (Vec<Vec2>, Vec<[u32; 3]>) {
    let mut uv = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            uv.push(Vec2::new(
                x + 0.003 * (7.0 * y).sin(),
                y + 0.003 * (5.0 * x).cos(),
            ));
        }
    }
    let mut f = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            f.push([a, a + 1, a + n + 2]);
            f.push([a, a + n + 2, a + n + 1]);
        }
    }
    (uv, f)
}

#[test]
fn fine_layout_without_overlap_scores_exactly_zero() {
    let (uv, f) = wavy_grid(40);
    assert_eq!(overlap(&uv, &f), 0.0);
    // the same layout twice over: exactly half is excess
    let mut f2 = f.clone();
    f2.extend(f.iter().map(|t| [t[0], t[2], t[1]]));
    assert_eq!(overlap(&uv, &f2), 0.5);
}

#[test]
fn random_triangle_soup_does_not_panic() {
    // Deterministic pseudo-random soup: coincident vertices, slivers, repeated and out-of-range indices.
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let uv: Vec<Vec2> = (0..300)
        .map(|_| {
            let (a, b) = (next() % 17, next() % 13);
            Vec2::new(a as f32 / 16.0, b as f32 / 12.0)
        })
        .collect();
    let p: Vec<Vec3> = (0..300)
        .map(|_| {
            Vec3::new(
                (next() % 100) as f32,
                (next() % 100) as f32,
                (next() % 7) as f32,
            )
        })
        .collect();
    let f: Vec<[u32; 3]> = (0..2000)
        .map(|_| [0, 1, 2].map(|_| (next() % 305) as u32))
        .collect();
    let m = evaluate(&p, &f, &uv, &f);
    assert!(m.overlap > 0.0 && m.overlap < 1.0, "{}", m.overlap);
    assert!(m.s_rect.is_finite() && m.pack.is_finite() && m.flipped.is_finite());
    assert!(m.e_conf >= 1.0 && m.e_conf_max >= m.e_conf_median && m.e_iso >= 1.0);
    assert!(m.valid_faces > 0 && m.bad_faces > 0 && m.islands >= 1);
    let _ = face_distortion(&p, &f, &uv, &f);
    let _ = artist_rmse(&uv, &uv, &f);
}
