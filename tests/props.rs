//! Property tests of the geometry core (proptest): random charts flatten to finite UVs with every classical
//! flattener; the metrics are invariant under rotation and translation of the UVs (all but the axis-dependent
//! `pack` and `s_rect`, by design) and, where the definition is scale-free, under uniform scale; welding then
//! re-splitting positions is the identity.

use dreamuv::metrics::evaluate;
use dreamuv::{classic, weld_positions, Patch};
use glam::{Vec2, Vec3};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// A random chart: an `nx × ny` grid, jittered in the plane, lifted by a smooth random height field (so it
/// is a disk, curved, and never folded in its parameter domain).
fn chart() -> impl Strategy<Value = (Vec<Vec3>, Vec<[u32; 3]>)> {
    (
        2usize..7,
        2usize..7,
        0.0f32..0.35,
        -1.5f32..1.5,
        -1.5f32..1.5,
        any::<u64>(),
    )
        .prop_map(|(nx, ny, jitter, a, b, seed)| {
            let mut state = seed | 1;
            let mut r = move || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
            };
            let mut p = Vec::new();
            for j in 0..=ny {
                for i in 0..=nx {
                    let inner = i > 0 && j > 0 && i < nx && j < ny;
                    let (dx, dy) = if inner {
                        (r() * jitter, r() * jitter)
                    } else {
                        (0.0, 0.0)
                    };
                    let (x, y) = (i as f32 + dx, j as f32 + dy);
                    let z = a * (0.4 * x).sin() + b * (0.3 * y).cos();
                    p.push(Vec3::new(x, y, z));
                }
            }
            let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
            let mut t = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
            (p, t)
        })
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Each named (before, after) pair is unchanged within 1e-3, relative.
fn unchanged(under: &str, pairs: &[(&str, f64, f64)]) -> Result<(), TestCaseError> {
    for &(name, a, b) in pairs {
        prop_assert!(
            close(a, b, 1e-3),
            "{} changed under {}: {} -> {}",
            name,
            under,
            a,
            b
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn every_flattener_gives_finite_uvs((p, t) in chart()) {
        let patch = Patch::new(0, &p, &t).unwrap();
        for (name, uv) in [
            ("lscm", classic::lscm(&patch)),
            ("abf", classic::abf(&patch)),
            ("harmonic_disk", classic::harmonic_disk(&patch)),
        ] {
            let uv = uv.unwrap_or_else(|e| panic!("{name}: {e}"));
            prop_assert_eq!(uv.len(), p.len());
            prop_assert!(uv.iter().all(|q| q.is_finite()), "{} gave a non-finite UV", name);
        }
    }

    #[test]
    fn metrics_are_invariant_under_rigid_motions_and_scale(
        (p, t) in chart(),
        angle in 0.0f32..std::f32::consts::TAU,
        shift in (-50.0f32..50.0, -50.0f32..50.0),
        scale in 0.05f32..20.0,
    ) {
        let uv = classic::lscm(&Patch::new(0, &p, &t).unwrap()).unwrap();
        let base = evaluate(&p, &t, &uv, &t);
        let (s, c) = angle.sin_cos();
        let moved: Vec<Vec2> = uv
            .iter()
            .map(|q| Vec2::new(c * q.x - s * q.y, s * q.x + c * q.y) + Vec2::new(shift.0, shift.1))
            .collect();
        let m = evaluate(&p, &t, &moved, &t);
        unchanged("a rigid motion", &[
            ("e_conf", base.e_conf, m.e_conf),
            ("e_conf_median", base.e_conf_median, m.e_conf_median),
            ("e_iso", base.e_iso, m.e_iso),
            ("overlap", base.overlap, m.overlap),
            ("flipped", base.flipped, m.flipped),
        ])?;
        prop_assert_eq!(base.islands, m.islands);
        let scaled: Vec<Vec2> = uv.iter().map(|q| *q * scale).collect();
        let k = evaluate(&p, &t, &scaled, &t);
        unchanged(&format!("uniform scale {scale}"), &[
            ("e_conf", base.e_conf, k.e_conf),
            ("pack", base.pack, k.pack),
            ("s_rect", base.s_rect, k.s_rect),
            ("overlap", base.overlap, k.overlap),
            ("flipped", base.flipped, k.flipped),
        ])?;
    }

    #[test]
    fn welding_then_resplitting_is_the_identity(
        pts in proptest::collection::vec((-3i8..3, -3i8..3, -3i8..3), 1..60),
    ) {
        // a coarse lattice makes duplicates likely; -0.0 and 0.0 weld together
        let p: Vec<Vec3> = pts
            .iter()
            .map(|&(x, y, z)| Vec3::new(x as f32 * 0.5, if y == 0 { -0.0 } else { y as f32 }, z as f32))
            .collect();
        let (ids, unique) = weld_positions(&p);
        prop_assert_eq!(ids.len(), p.len());
        for (i, &id) in ids.iter().enumerate() {
            prop_assert_eq!(unique[id as usize], p[i]);
        }
        // unique really is unique, and every unique position is used
        for (a, pa) in unique.iter().enumerate() {
            prop_assert!(unique[a + 1..].iter().all(|pb| pb != pa));
            prop_assert!(ids.contains(&(a as u32)));
        }
    }
}

/// A GLB of one triangle primitive (positions and u32 indices, no other attribute).
fn glb_of(p: &[Vec3], t: &[[u32; 3]]) -> Vec<u8> {
    let mut bin: Vec<u8> = p
        .iter()
        .flat_map(|q| q.to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    let pos_len = bin.len();
    bin.extend(t.iter().flatten().flat_map(|i| i.to_le_bytes()));
    let (lo, hi) = p
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), q| {
            (a.min(*q), b.max(*q))
        });
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": bin.len() - pos_len}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": p.len(), "type": "VEC3",
             "min": lo.to_array(), "max": hi.to_array()},
            {"bufferView": 1, "componentType": 5125, "count": t.len() * 3, "type": "SCALAR"}
        ]
    });
    let mut js = serde_json::to_vec(&json).unwrap();
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for w in [
        0x4654_6C67u32,
        2,
        total as u32,
        js.len() as u32,
        0x4E4F_534A,
    ] {
        out.extend(w.to_le_bytes());
    }
    out.extend(js);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(bin);
    out
}

/// [`chart`] made adversarial: some vertices pulled towards a neighbour (needles) or onto the midpoint of two
/// opposite neighbours (caps), down to 1e-11 of the original distance, and a few faces repeated with the
/// opposite winding (double-sided geometry).
fn adversarial() -> impl Strategy<Value = (Vec<Vec3>, Vec<[u32; 3]>)> {
    (
        chart(),
        proptest::collection::vec((any::<u16>(), 0usize..2, 2i32..12), 1..20),
        proptest::collection::vec(any::<u16>(), 0..3),
    )
        .prop_map(|((mut p, mut t), moves, twins)| {
            let n = p.len();
            for (v, kind, e) in moves {
                let v = v as usize % n;
                let f = 10f32.powi(-e);
                let (a, b) = (p[(v + 1) % n], p[(v + n - 1) % n]);
                p[v] = match kind {
                    0 => a + (p[v] - a) * f,
                    _ => (a + b) * 0.5 + (p[v] - (a + b) * 0.5) * f,
                };
            }
            // double-sided faces: a triangle again with the opposite winding, on the same vertices
            for k in twins {
                let [a, b, c] = t[k as usize % t.len()];
                t.push([a, c, b]);
            }
            (p, t)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Needles and caps through the whole pipeline (new seams of both modes, two methods), the GLB export and
    /// the import again: no flipped and no mirrored island in the layout or in the file, whose UVs are the
    /// layout's bit for bit.
    #[test]
    fn slivers_never_flip_in_the_written_file((p, t) in adversarial()) {
        use dreamuv::io::{export_glb, load, ExportOptions};
        use dreamuv::seams::SeamMode;
        use dreamuv::unwrap::{unwrap_mesh, Method, UnwrapOptions};
        let asset = load(&glb_of(&p, &t), &Default::default()).unwrap();
        for mode in [SeamMode::Learned, SeamMode::Heuristic] {
            for method in [Method::LSCM_ALIGN, Method::LSCM_RECTIFY] {
                let mut opts = UnwrapOptions { method, ..Default::default() };
                opts.seams.mode = mode;
                let out = unwrap_mesh(&asset.mesh, &opts).unwrap();
                let m = evaluate(&asset.mesh.positions, &asset.mesh.faces, &out.layout.uv, &out.layout.faces);
                prop_assert_eq!((m.flipped_faces, m.mirrored_islands), (0, 0), "{:?} {}: {:?}", mode, method, out.warnings);
                let back = load(&export_glb(&asset, &out.layout, &ExportOptions::default()).unwrap(), &Default::default()).unwrap();
                let l = back.mesh.uv_layout(0).unwrap();
                prop_assert_eq!(back.mesh.faces.len(), asset.mesh.faces.len());
                for (f, (a, b)) in l.faces.iter().zip(&out.layout.faces).enumerate() {
                    for k in 0..3 {
                        prop_assert_eq!(l.uv[a[k] as usize], out.layout.uv[b[k] as usize], "face {} corner {}", f, k);
                    }
                }
                let w = evaluate(&back.mesh.positions, &back.mesh.faces, &l.uv, &l.faces);
                prop_assert_eq!((w.flipped_faces, w.mirrored_islands), (0, 0));
            }
        }
    }
}
