//! Automatic seams and the whole pipeline on meshes without UVs: procedural shapes (cube, capped cylinder, UV
//! sphere, torus, a plate with a hole, a non-manifold fan) and real meshes with their UVs stripped. Every output
//! has no flipped triangle, no overlap (exact, per chart and between islands), every UV inside [0,1] with the
//! requested padding, and charts that are disks.

use std::f32::consts::TAU;
use std::path::Path;

use dreamuv::charts::{self, Connectivity, Topology};
use dreamuv::seams::{self, SeamOptions};
use dreamuv::{Mesh, Method, UnwrapOptions};
use glam::{Vec2, Vec3};

mod common;

fn cube() -> Mesh {
    let p: Vec<Vec3> = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32))
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A grid of `nu × nv` quads on a parametric surface, `wrap_u`/`wrap_v` closing it.
fn grid(
    nu: u32,
    nv: u32,
    wrap_u: bool,
    f: impl Fn(f32, f32) -> Vec3,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let cols = if wrap_u { nu } else { nu + 1 };
    let mut p = Vec::new();
    for j in 0..=nv {
        for i in 0..cols {
            p.push(f(i as f32 / nu as f32, j as f32 / nv as f32));
        }
    }
    let id = |i: u32, j: u32| j * cols + i % cols;
    let mut t = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (p, t)
}

fn capped_cylinder() -> Mesh {
    let n = 24;
    let (mut p, mut t) = grid(n, 6, true, |u, v| {
        Vec3::new((u * TAU).cos(), (u * TAU).sin(), 3.0 * v)
    });
    let ring = |j: u32| (0..n).map(move |i| j * n + i);
    for (j, z) in [(0u32, 0.0f32), (6, 3.0)] {
        let c = p.len() as u32;
        p.push(Vec3::new(0.0, 0.0, z));
        let r: Vec<u32> = ring(j).collect();
        for i in 0..n as usize {
            let (a, b) = (r[i], r[(i + 1) % n as usize]);
            t.push(if j == 0 { [c, b, a] } else { [c, a, b] });
        }
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

fn uv_sphere() -> Mesh {
    // rings of latitude between the poles, plus the two pole fans
    let (n, m) = (24u32, 12u32);
    let mut p = vec![Vec3::Z, -Vec3::Z];
    for j in 1..m {
        let th = std::f32::consts::PI * j as f32 / m as f32;
        for i in 0..n {
            let ph = TAU * i as f32 / n as f32;
            p.push(Vec3::new(
                th.sin() * ph.cos(),
                th.sin() * ph.sin(),
                th.cos(),
            ));
        }
    }
    let v = |i: u32, j: u32| 2 + (j - 1) * n + i % n;
    let mut t = Vec::new();
    for i in 0..n {
        t.push([0, v(i, 1), v(i + 1, 1)]);
        t.push([1, v(i + 1, m - 1), v(i, m - 1)]);
    }
    for j in 1..m - 1 {
        for i in 0..n {
            t.push([v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
            t.push([v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
        }
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

fn torus() -> Mesh {
    let (nu, nv) = (32u32, 12u32);
    let cols = nu;
    let mut p = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let (a, b) = (TAU * i as f32 / nu as f32, TAU * j as f32 / nv as f32);
            let r = 2.0 + 0.6 * b.cos();
            p.push(Vec3::new(r * a.cos(), r * a.sin(), 0.6 * b.sin()));
        }
    }
    let id = |i: u32, j: u32| (j % nv) * cols + i % nu;
    let mut t = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A flat square plate (both faces, joined by a rim) with a square hole through it.
fn plate_with_hole() -> Mesh {
    // outer square 0..4 at z=0 and z=0.2, inner square hole
    let sq = |r: f32, z: f32| -> Vec<Vec3> {
        [(-r, -r), (r, -r), (r, r), (-r, r)]
            .iter()
            .map(|&(x, y)| Vec3::new(x, y, z))
            .collect()
    };
    let mut p = Vec::new();
    p.extend(sq(2.0, 0.0)); // 0..4 outer bottom
    p.extend(sq(1.0, 0.0)); // 4..8 inner bottom
    p.extend(sq(2.0, 0.2)); // 8..12 outer top
    p.extend(sq(1.0, 0.2)); // 12..16 inner top
    let mut t = Vec::new();
    for i in 0..4u32 {
        let j = (i + 1) % 4;
        // top ring (facing +z) and bottom ring (facing -z)
        t.push([8 + i, 8 + j, 12 + j]);
        t.push([8 + i, 12 + j, 12 + i]);
        t.push([i, 4 + j, j]);
        t.push([i, 4 + i, 4 + j]);
        // outer wall and the hole's wall
        t.push([i, j, 8 + j]);
        t.push([i, 8 + j, 8 + i]);
        t.push([4 + i, 12 + j, 4 + j]);
        t.push([4 + i, 12 + i, 12 + j]);
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// Three quads sharing one edge (a non-manifold fan), plus a dangling triangle.
fn non_manifold_fan() -> Mesh {
    let p = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(-0.5, 0.8, 0.0),
        Vec3::new(-0.5, 0.8, 1.0),
        Vec3::new(-0.5, -0.8, 0.0),
        Vec3::new(-0.5, -0.8, 1.0),
        Vec3::new(2.0, 0.5, 0.0),
    ];
    let t = vec![
        [0, 2, 3],
        [0, 3, 1],
        [0, 1, 5],
        [0, 5, 4],
        [1, 0, 6],
        [1, 6, 7],
        [2, 8, 3],
    ];
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// Unwrap `mesh` with `method` (no UVs: new seams) and check the result: charts are disks, no flip, no
/// overlap at all, every UV in [0,1] with the padding's margin.
fn check_unwrap(name: &str, mesh: &Mesh, method: Method) -> usize {
    let opts = UnwrapOptions {
        method,
        ..Default::default()
    };
    let out = dreamuv::unwrap::unwrap_mesh(mesh, &opts).unwrap();
    let lay = &out.layout;
    assert!(
        out.charts.iter().all(|c| c.fallback.is_none()),
        "{name} {method}: a chart fell back: {:?}",
        out.charts
            .iter()
            .filter(|c| c.fallback.is_some())
            .collect::<Vec<_>>()
    );
    // the padding: 4 texels of 1024 around every island, so no UV closer than half of it to the border
    let margin = 0.5 * opts.pack.padding / opts.pack.resolution as f32;
    for f in &lay.faces {
        for &i in f {
            let q = lay.uv[i as usize];
            assert!(
                q.x >= margin - 1e-6
                    && q.y >= margin - 1e-6
                    && q.x <= 1.0 - margin + 1e-6
                    && q.y <= 1.0 - margin + 1e-6,
                "{name} {method}: uv {q} outside [0,1] minus the padding"
            );
        }
    }
    let m = dreamuv::metrics::evaluate(&mesh.positions, &mesh.faces, &lay.uv, &lay.faces);
    assert_eq!(m.flipped, 0.0, "{name} {method}: flipped {m:?}");
    assert_eq!(m.overlap, 0.0, "{name} {method}: overlap {m:?}");
    // every new chart is a flattenable disk, and valid by the exact checks
    for c in charts::from_layout(mesh, lay, Connectivity::Edge) {
        assert!(
            matches!(c.topology, Topology::Disk | Topology::DiskWithHoles { .. }),
            "{name}: chart {} is {:?}",
            c.id,
            c.topology
        );
        let v = dreamuv::post::check(&c.surface().unwrap(), &c.uv).unwrap();
        assert!(v.is_valid(), "{name} {method}: chart {} {v:?}", c.id);
    }
    out.charts.len()
}

#[test]
fn procedural_meshes_without_uvs_unwrap_validly() {
    let shapes: Vec<(&str, Mesh)> = vec![
        ("cube", cube()),
        ("capped cylinder", capped_cylinder()),
        ("uv sphere", uv_sphere()),
        ("torus", torus()),
        ("plate with a hole", plate_with_hole()),
        ("non-manifold fan", non_manifold_fan()),
    ];
    for (name, mesh) in &shapes {
        for method in [Method::LSCM_ALIGN, Method::LSCM_RECTIFY, Method::HARMONIC] {
            let charts = check_unwrap(name, mesh, method);
            assert!(
                charts >= 2,
                "{name}: a closed or folded surface needs seams ({charts} chart)"
            );
        }
    }
    // few, large charts: a cube has one chart per side, a capped cylinder its two caps and a few wall strips
    assert_eq!(check_unwrap("cube", &cube(), Method::LSCM), 6);
    let cyl = check_unwrap("capped cylinder", &capped_cylinder(), Method::LSCM);
    assert!((4..=12).contains(&cyl), "capped cylinder: {cyl} charts");
    let torus_charts = check_unwrap("torus", &torus(), Method::LSCM);
    assert!(torus_charts <= 40, "torus: {torus_charts} charts");
}

#[test]
fn segment_covers_every_face_once_respects_sharp_edges_and_caps() {
    let mesh = capped_cylinder();
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let charts = seams::segment(&mesh, &all, &SeamOptions::default());
    let mut seen = vec![0; mesh.faces.len()];
    charts.iter().flatten().for_each(|&f| seen[f as usize] += 1);
    assert!(seen.iter().all(|&k| k == 1), "every face exactly once");
    // the 90-degree rim is sharp: no chart mixes cap and wall faces
    let wall = 24 * 6 * 2;
    for c in &charts {
        let caps = c.iter().filter(|&&f| f as usize >= wall).count();
        assert!(
            caps == 0 || caps == c.len(),
            "a chart crosses the rim: {c:?}"
        );
    }
    // a smaller normal cone cuts more charts (before merging)
    let unmerged = |max_angle: f32| SeamOptions {
        max_angle,
        merge_distortion: 1.0,
        ..Default::default()
    };
    let wide = seams::segment(&mesh, &all, &unmerged(50.0));
    let tight = seams::segment(&mesh, &all, &unmerged(20.0));
    assert!(
        tight.len() > wide.len(),
        "{} vs {}",
        tight.len(),
        wide.len()
    );
    // the wall is developable: merging joins the tight cone's strips again, with no more charts than the
    // default, and never across the rim (checked above for the default)
    let merged = seams::segment(
        &mesh,
        &all,
        &SeamOptions {
            max_angle: 20.0,
            ..Default::default()
        },
    );
    assert!(
        merged.len() < tight.len() && merged.len() <= wide.len(),
        "merged {} vs tight {} and wide {}",
        merged.len(),
        tight.len(),
        wide.len()
    );
    assert!(charts.len() <= wide.len());
    // seam_layout splits UV vertices exactly at the chart borders
    let lay = seams::seam_layout(&mesh, None, &charts);
    let found = charts::from_layout(&mesh, &lay, Connectivity::Edge);
    assert_eq!(found.len(), charts.len());
    assert!(lay.uv.iter().all(|&q| q == Vec2::ZERO));
}

#[test]
fn real_meshes_with_their_uvs_stripped_unwrap_validly_and_export() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures");
    for name in [
        "tool_axe.glb",
        "helmet__hele_corinthian_b.glb",
        "han_bixie.glb",
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let asset = dreamuv::io::load(&bytes, &Default::default()).unwrap();
        let opts = UnwrapOptions {
            method: Method::LSCM_RECTIFY,
            reseam: true,
            ..Default::default()
        };
        let out = dreamuv::unwrap::unwrap_mesh(&asset.mesh, &opts).unwrap();
        let m = dreamuv::metrics::evaluate(
            &asset.mesh.positions,
            &asset.mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
        );
        assert_eq!(m.flipped, 0.0, "{name}: {m:?}");
        assert_eq!(m.overlap, 0.0, "{name}: {m:?}");
        assert!(out.charts.iter().all(|c| c.fallback.is_none()), "{name}");
        let glb = dreamuv::io::export_glb(&asset, &out.layout, &Default::default()).unwrap();
        let back = dreamuv::io::load(&glb, &Default::default()).unwrap();
        assert_eq!(back.mesh.faces.len(), asset.mesh.faces.len(), "{name}");
    }
}

/// Every mesh of the dataset's test split with its UVs stripped (`--reseam`) unwraps without error, with no
/// flipped triangle and no overlap, and its GLB passes the Khronos validator. Needs the dataset (set
/// `DREAMUV_DATASET`, default `../shared/datasets/oad` beside the repository) and a few minutes:
/// `cargo test --release --test seams -- --ignored`.
#[test]
#[ignore]
fn every_test_split_mesh_with_its_uvs_stripped_unwraps_validly() {
    let data = std::env::var("DREAMUV_DATASET")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| common::root().join("../shared/datasets/oad"));
    let manifest = std::fs::read_to_string(data.join("manifest.jsonl"))
        .unwrap_or_else(|e| panic!("{}: {e} (set DREAMUV_DATASET)", data.display()));
    let out_dir = std::env::temp_dir().join(format!("dreamuv-reseam-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let mut written = Vec::new();
    for line in manifest.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        if row["split"] != "test" {
            continue;
        }
        let rel = row["path"].as_str().unwrap();
        let bytes = std::fs::read(data.join(rel)).unwrap();
        let asset = dreamuv::io::load(&bytes, &Default::default()).unwrap();
        for method in [Method::LSCM_RECTIFY, Method::LSCM_ALIGN] {
            let opts = UnwrapOptions {
                method,
                reseam: true,
                ..Default::default()
            };
            let out = dreamuv::unwrap::unwrap_mesh(&asset.mesh, &opts)
                .unwrap_or_else(|e| panic!("{rel} {method}: {e}"));
            let m = dreamuv::metrics::evaluate(
                &asset.mesh.positions,
                &asset.mesh.faces,
                &out.layout.uv,
                &out.layout.faces,
            );
            assert_eq!((m.flipped, m.overlap), (0.0, 0.0), "{rel} {method}: {m:?}");
            if method == Method::LSCM_RECTIFY {
                let glb =
                    dreamuv::io::export_glb(&asset, &out.layout, &Default::default()).unwrap();
                let file = out_dir.join(rel.replace('/', "_"));
                std::fs::write(&file, glb).unwrap();
                written.push(file);
            }
        }
    }
    assert!(written.len() > 300, "{} test meshes", written.len());
    for chunk in written.chunks(64) {
        common::validate(chunk);
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn merging_joins_charts_only_within_the_distortion_limit() {
    for (name, mesh) in [("sphere", uv_sphere()), ("torus", torus())] {
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let with = |merge_distortion: f64| {
            let mut charts = seams::segment(
                &mesh,
                &all,
                &SeamOptions {
                    max_angle: 30.0,
                    merge_distortion,
                    ..Default::default()
                },
            );
            charts.iter_mut().for_each(|c| c.sort());
            charts
        };
        let (off, tight, default) = (with(1.0), with(1.02), with(1.15));
        assert!(
            default.len() < off.len() && default.len() <= tight.len() && tight.len() <= off.len(),
            "{name}: {} charts merged, {} at 1.02, {} unmerged",
            default.len(),
            tight.len(),
            off.len()
        );
        // the merged charts as submeshes, through the layout they cut
        let layout = seams::seam_layout(&mesh, None, &default);
        let found = charts::from_layout(&mesh, &layout, Connectivity::Edge);
        assert_eq!(found.len(), default.len());
        for chart in found {
            if off.contains(&chart.faces) {
                continue; // not merged
            }
            let c = &chart.faces;
            let uv = dreamuv::classic::lscm(&chart.patch().unwrap()).unwrap();
            let [conf, iso] = dreamuv::metrics::mean_distortion(
                &chart.positions,
                &chart.triangles,
                &uv,
                &chart.triangles,
            );
            assert!(
                conf <= 1.15 + 1e-9 && iso <= 1.15 + 1e-9,
                "{name}: a merged chart of {} faces flattens at E_conf {conf}, E_iso {iso}",
                c.len()
            );
        }
    }
}

#[test]
fn max_chart_area_caps_every_chart() {
    let mesh = uv_sphere();
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let face_area = |f: u32| {
        let t = mesh.faces[f as usize];
        let p = |k: usize| mesh.positions[t[k] as usize];
        0.5 * (p(1) - p(0)).cross(p(2) - p(0)).length() as f64
    };
    let total: f64 = all.iter().map(|&f| face_area(f)).sum();
    let free = seams::segment(&mesh, &all, &SeamOptions::default());
    let capped = seams::segment(
        &mesh,
        &all,
        &SeamOptions {
            max_chart_area: 0.05,
            ..Default::default()
        },
    );
    let largest = |charts: &[Vec<u32>]| {
        charts
            .iter()
            .map(|c| c.iter().map(|&f| face_area(f)).sum::<f64>())
            .fold(0.0, f64::max)
    };
    assert!(
        largest(&free) > 0.05 * total,
        "the uncapped charts are already small"
    );
    assert!(
        largest(&capped) <= 0.05 * total + 1e-9,
        "largest chart {} of {total}",
        largest(&capped)
    );
    assert!(capped.len() > free.len());
    let mut seen = vec![0; mesh.faces.len()];
    capped.iter().flatten().for_each(|&f| seen[f as usize] += 1);
    assert!(seen.iter().all(|&k| k == 1), "every face exactly once");
}
