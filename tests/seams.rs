//! Automatic seams and the whole pipeline on meshes without UVs: procedural shapes (cube, capped cylinder, UV
//! sphere, torus, a plate with a hole, a non-manifold fan) and real meshes with their UVs stripped. Every output
//! has no flipped triangle, no overlap (exact, per chart and between islands), every UV inside [0,1] with the
//! requested padding, and charts that are disks.
//!
//! The learned seams (`SeamMode::Learned`) on every fixture and on shapes that stress the executor (open
//! tube, icosphere, torus, non-manifold edges, degenerate faces, disconnected pieces, two materials): every
//! face in one chart, every chart of the cut's layout a disk (or a validly flattening disk with holes), the
//! whole unwrap flip- and overlap-free and deterministic; the seam weights' loader on broken files; property
//! tests on random soups and grids.
//!
//! Learned straightening (`lscm+straighten`) on the fixtures' artist charts: every chart it straightens is
//! valid, its runs exactly straight, and the whole unwrap with it on new seams flip- and overlap-free.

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
/// A sail modelled with its back side (124 of 274 triangles repeat another's vertices in the opposite order):
/// on new seams each side is cut as a surface of its own, so it comes out as a few islands per side (cut
/// face by face along its four-face edges it gave 125), valid, and the back's islands are not flipped.
#[test]
fn a_two_sided_sail_unwraps_side_by_side_into_few_valid_islands() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/two-sided");
    let bytes = std::fs::read(dir.join("hele_fore_sail.glb")).unwrap();
    let asset = dreamuv::io::load(&bytes, &Default::default()).unwrap();
    let mesh = &asset.mesh;
    for mode in [SeamMode::Learned, SeamMode::Heuristic] {
        let opts = UnwrapOptions {
            method: Method::LSCM_RECTIFY,
            reseam: true,
            seams: SeamOptions {
                mode,
                ..Default::default()
            },
            ..Default::default()
        };
        let out = dreamuv::unwrap::unwrap_mesh(mesh, &opts).unwrap();
        assert!(
            out.charts.len() <= 40,
            "{mode:?}: {} charts",
            out.charts.len()
        );
        assert_flip_and_overlap_free(&format!("{mode:?}"), mesh, &out.layout);
        assert!(out.charts.iter().all(|c| c.fallback.is_none()), "{mode:?}");
        // no chart holds both a face and its back
        let charts = charts::from_layout(mesh, &out.layout, Connectivity::Edge);
        for c in &charts {
            let mut seen = std::collections::HashSet::new();
            for &f in &c.faces {
                let mut t = mesh.faces[f as usize];
                t.sort_unstable();
                assert!(
                    seen.insert(t),
                    "{mode:?}: chart {} holds face {f} and its twin",
                    c.id
                );
            }
        }
    }
}

/// `lay` (a layout of `mesh`) has no flipped triangle and no overlap (the metrics of `docs/METRICS.md`).
fn assert_flip_and_overlap_free(what: &str, mesh: &Mesh, lay: &dreamuv::UvLayout) {
    let m = dreamuv::metrics::evaluate(&mesh.positions, &mesh.faces, &lay.uv, &lay.faces);
    assert_eq!(m.flipped, 0.0, "{what}: flipped {m:?}");
    assert_eq!(m.overlap, 0.0, "{what}: overlap {m:?}");
}

/// An open tube modelled two-sided (every face again in the opposite order): each side is a cylinder the
/// learned executor opens with one strip seam, and a side's seam must not cut the other side as well.
#[test]
fn a_two_sided_tube_opens_into_one_island_per_side() {
    let (p, mut t) = grid(20, 8, true, |u, v| {
        Vec3::new((u * TAU).cos(), 2.5 * v, -(u * TAU).sin())
    });
    let back: Vec<[u32; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
    t.extend(back);
    let mesh = Mesh::from_triangles(&p, &t, None).unwrap();
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let cut = seams::cut(&mesh, &all, &learned()).unwrap();
    let layout = seams::cut_layout(&mesh, None, &cut);
    let charts = charts::from_layout(&mesh, &layout, Connectivity::Edge);
    assert_eq!(charts.len(), 2, "{:?}", cut.slits);
    assert_eq!(
        check_unwrap("two-sided tube", &mesh, Method::LSCM_RECTIFY),
        2
    );
}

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
    assert_flip_and_overlap_free(&format!("{name} {method}"), mesh, lay);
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
            if *name == "torus" {
                // a smooth torus is opened into one disk along a meridian and a longitude (each chart is
                // checked to be a valid disk above)
                assert_eq!(charts, 1, "{name}: {charts} charts");
            } else {
                assert!(
                    charts >= 2,
                    "{name}: a closed or folded surface needs seams ({charts} chart)"
                );
            }
        }
    }
    // few, large charts: a cube has one chart per side, a capped cylinder its two caps and its wall, one strip
    // opened by one seam (the learned seams, the default) or a few strips (the heuristic)
    assert_eq!(check_unwrap("cube", &cube(), Method::LSCM), 6);
    let cyl = check_unwrap("capped cylinder", &capped_cylinder(), Method::LSCM);
    assert!((3..=12).contains(&cyl), "capped cylinder: {cyl} charts");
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
        assert_flip_and_overlap_free(name, &asset.mesh, &out.layout);
        assert!(out.charts.iter().all(|c| c.fallback.is_none()), "{name}");
        let glb = dreamuv::io::export_glb(&asset, &out.layout, &Default::default()).unwrap();
        let back = dreamuv::io::load(&glb, &Default::default()).unwrap();
        assert_eq!(back.mesh.faces.len(), asset.mesh.faces.len(), "{name}");
    }
}

#[test]
fn learned_straightening_keeps_real_charts_valid_and_straightens_some_exactly() {
    use dreamuv::straighten::{straighten, BoundaryNet};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures");
    let net = BoundaryNet::builtin().unwrap();
    let (mut charts_seen, mut applied) = (0, 0);
    for name in [
        "tool_axe.glb",
        "helmet__hele_corinthian_b.glb",
        "han_bixie.glb",
        "acacia_bush_small_1.glb",
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let mesh = dreamuv::io::load(&bytes, &Default::default()).unwrap().mesh;
        let layout = mesh.uv_layout(0).unwrap();
        for c in charts::from_layout(&mesh, &layout, Connectivity::Edge) {
            if !c.is_flattenable() || c.len() < 4 {
                continue;
            }
            let Ok(lscm) = Method::LSCM_ALIGN.flatten_chart(&c) else {
                continue;
            };
            let patch = c.patch().unwrap();
            let out = straighten(&patch, &lscm, net, &Default::default()).unwrap();
            charts_seen += 1;
            if !out.applied {
                assert_eq!(out.uv, lscm, "{name} chart {}: the input comes back", c.id);
                continue;
            }
            applied += 1;
            let v = dreamuv::post::check(&patch, &out.uv).unwrap();
            assert!(v.is_valid(), "{name} chart {}: {v:?}", c.id);
            for r in &out.runs {
                let k = 1 - r.axis;
                let first = out.uv[r.vertices[0] as usize][k];
                assert!(
                    r.vertices.iter().all(|&x| out.uv[x as usize][k] == first),
                    "{name}: {r:?}"
                );
            }
        }
        // the whole pipeline on new seams with the learned straightening
        let opts = UnwrapOptions {
            method: Method::LSCM_STRAIGHTEN,
            reseam: true,
            ..Default::default()
        };
        let out = dreamuv::unwrap::unwrap_mesh(&mesh, &opts).unwrap();
        assert_flip_and_overlap_free(name, &mesh, &out.layout);
    }
    assert!(
        charts_seen >= 10 && applied * 4 >= charts_seen,
        "{applied} of {charts_seen} straightened"
    );
}

/// The dataset sweep: every mesh of the dataset (all 3,390 of every split; `DREAMUV_SWEEP_SPLIT=test` for one
/// split) with its UVs stripped (`--reseam`) unwraps without error with both seam modes (learned and
/// heuristic, `lscm+rectify`), and the file it writes, read back, has no flipped triangle, no mirrored island
/// and no overlap above 1e-8 of its UV area (the layouts with any overlap are counted: f32 rounding of
/// sliver boundaries); every 8th file passes the Khronos validator. Prints its counts. Needs the dataset (set
/// `DREAMUV_DATASET`, default `../shared/datasets/oad` beside the repository) and tens of minutes:
/// `./build.sh sweep` (`cargo test --release --test seams -- --ignored --nocapture`).
#[test]
#[ignore]
fn every_dataset_mesh_with_its_uvs_stripped_unwraps_validly_in_the_written_file() {
    use dreamuv::seams::SeamMode;
    let data = std::env::var("DREAMUV_DATASET")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| common::root().join("../shared/datasets/oad"));
    let split = std::env::var("DREAMUV_SWEEP_SPLIT").unwrap_or_default();
    let manifest = std::fs::read_to_string(data.join("manifest.jsonl"))
        .unwrap_or_else(|e| panic!("{}: {e} (set DREAMUV_DATASET)", data.display()));
    let rows: Vec<String> = manifest
        .lines()
        .filter_map(|l| {
            let row: serde_json::Value = serde_json::from_str(l).ok()?;
            (split.is_empty() || row["split"] == split.as_str())
                .then(|| row["path"].as_str().map(str::to_string))?
        })
        .collect();
    let out_dir = std::env::temp_dir().join(format!("dreamuv-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    #[derive(Default)]
    struct Counts {
        meshes: usize,
        unwraps: usize,
        faces: usize,
        islands: usize,
        flipped: usize,
        mirrored: usize,
        overlapping: usize,
        zero_area: usize,
        problems: Vec<String>,
        written: Vec<std::path::PathBuf>,
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let counts: Vec<Counts> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let (rows, data, out_dir) = (&rows, &data, &out_dir);
                s.spawn(move || {
                    let mut c = Counts::default();
                    for (i, rel) in rows.iter().enumerate().skip(t).step_by(threads) {
                        let bytes = std::fs::read(data.join(rel)).unwrap();
                        let asset = dreamuv::io::load(&bytes, &Default::default())
                            .unwrap_or_else(|e| panic!("{rel}: {e}"));
                        c.meshes += 1;
                        for mode in [SeamMode::Learned, SeamMode::Heuristic] {
                            let mut opts = UnwrapOptions {
                                method: Method::LSCM_RECTIFY,
                                reseam: true,
                                ..Default::default()
                            };
                            opts.seams.mode = mode;
                            let out = match dreamuv::unwrap::unwrap_mesh(&asset.mesh, &opts) {
                                Ok(o) => o,
                                Err(e) => {
                                    c.problems.push(format!("{rel} {mode:?}: {e}"));
                                    continue;
                                }
                            };
                            c.unwraps += 1;
                            c.zero_area += out
                                .warnings
                                .iter()
                                .filter(|w| w.contains("given zero UV area"))
                                .count();
                            let glb =
                                dreamuv::io::export_glb(&asset, &out.layout, &Default::default())
                                    .unwrap();
                            let back = dreamuv::io::load(&glb, &Default::default()).unwrap();
                            let l = back.mesh.uv_layout(0).unwrap();
                            let m = dreamuv::metrics::evaluate(
                                &back.mesh.positions,
                                &back.mesh.faces,
                                &l.uv,
                                &l.faces,
                            );
                            c.faces += m.faces;
                            c.islands += m.islands;
                            c.flipped += m.flipped_faces;
                            c.mirrored += m.mirrored_islands;
                            c.overlapping += (m.overlap > 0.0) as usize;
                            // overlap: rounding slivers may leave a few 1e-10 of the UV area
                            if m.flipped_faces > 0 || m.mirrored_islands > 0 || m.overlap > 1e-8 {
                                c.problems.push(format!(
                                    "{rel} {mode:?}: {} flipped, {} mirrored, overlap {}",
                                    m.flipped_faces, m.mirrored_islands, m.overlap
                                ));
                            }
                            if i % 8 == 0 && mode == SeamMode::Learned {
                                let file = out_dir.join(rel.replace('/', "_"));
                                std::fs::write(&file, glb).unwrap();
                                c.written.push(file);
                            }
                        }
                    }
                    c
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut all = Counts::default();
    for c in counts {
        all.meshes += c.meshes;
        all.unwraps += c.unwraps;
        all.faces += c.faces;
        all.islands += c.islands;
        all.flipped += c.flipped;
        all.mirrored += c.mirrored;
        all.overlapping += c.overlapping;
        all.zero_area += c.zero_area;
        all.problems.extend(c.problems);
        all.written.extend(c.written);
    }
    println!(
        "sweep ({}): {} meshes, {} unwraps (learned and heuristic seams), {} faces, {} islands; in the written \
         files: {} flipped faces, {} mirrored islands, {} layouts with overlap; {} charts with faces given zero \
         UV area",
        if split.is_empty() { "every split" } else { split.as_str() },
        all.meshes,
        all.unwraps,
        all.faces,
        all.islands,
        all.flipped,
        all.mirrored,
        all.overlapping,
        all.zero_area
    );
    assert!(all.problems.is_empty(), "{:#?}", all.problems);
    assert!(all.meshes >= if split.is_empty() { 3000 } else { 100 });
    for chunk in all.written.chunks(64) {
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

// ---------------------------------------------------------------------------------------------------------
// The learned seams end to end: `seams::cut` with `SeamMode::Learned` (the shipped seam model and its
// executor) on every fixture and on shapes that stress it, then the whole unwrap.

use dreamuv::seams::{Cut, SeamMode, SeamNet};
use proptest::prelude::*;

fn learned() -> SeamOptions {
    SeamOptions {
        mode: SeamMode::Learned,
        ..Default::default()
    }
}

/// An open cylinder (no caps): a learned cut must open it with a strip seam or split it.
fn open_tube() -> Mesh {
    let (p, t) = grid(20, 8, true, |u, v| {
        Vec3::new((u * TAU).cos(), 2.5 * v, -(u * TAU).sin())
    });
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A closed icosphere, `levels` times subdivided.
fn icosphere(levels: u32) -> Mesh {
    let g = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: u32, b: u32, p: &mut Vec<Vec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) * 0.5).normalize());
                p.len() as u32 - 1
            })
        };
        let mut next = Vec::new();
        for [a, b, c] in t {
            let (ab, bc, ca) = (m(a, b, &mut p), m(b, c, &mut p), m(c, a, &mut p));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        t = next;
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A flat 8 × 8 grid with a fin standing on an interior line: the line's edges have three faces each.
fn t_junction() -> Mesh {
    let (mut p, mut t) = grid(8, 8, false, |u, v| Vec3::new(8.0 * u, 8.0 * v, 0.0));
    // the fin along x = 4 from y = 2 to y = 6 (grid vertices (4, j) are j * 9 + 4), two rows high
    let base: Vec<u32> = (2..=6).map(|j| j * 9 + 4).collect();
    let mut rows = vec![base.clone()];
    for h in 1..=2 {
        let row: Vec<u32> = (2..=6)
            .map(|j| {
                p.push(Vec3::new(4.0, j as f32, h as f32));
                p.len() as u32 - 1
            })
            .collect();
        rows.push(row);
    }
    for h in 0..2 {
        for i in 0..4 {
            let (a, b) = (rows[h][i], rows[h][i + 1]);
            let (c, d) = (rows[h + 1][i + 1], rows[h + 1][i]);
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A curved grid with degenerate faces mixed in: a sliver whose corners are collinear, faces repeating a
/// vertex, and a face whose corners weld together (two equal positions).
fn with_degenerate_faces() -> Mesh {
    let (mut p, mut t) = grid(6, 6, false, |u, v| {
        Vec3::new(6.0 * u, 6.0 * v, (3.0 * u).sin() * (2.0 * v).cos())
    });
    // collinear: three points on the grid's edge y = 0 (vertices 0, 1 and a new midpoint)
    p.push((p[0] + p[1]) * 0.5);
    let m = p.len() as u32 - 1;
    t.push([0, m, 1]);
    // repeated vertex
    t.push([8, 8, 9]);
    t.push([20, 21, 21]);
    // a copy of vertex 15's position: [15, 15', 16] welds to a repeated vertex
    p.push(p[15]);
    let c = p.len() as u32 - 1;
    t.push([15, c, 16]);
    // all three corners in one place
    t.push([30, 30, 30]);
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// Two pieces that share nothing: a cube and, beside it, a closed icosphere.
fn two_pieces() -> Mesh {
    let (a, b) = (cube(), icosphere(1));
    let mut p = a.positions.clone();
    let mut t = a.faces.clone();
    let n = p.len() as u32;
    p.extend(b.positions.iter().map(|q| *q + Vec3::new(4.0, 0.0, 0.0)));
    t.extend(b.faces.iter().map(|f| f.map(|i| i + n)));
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// A smooth curved sheet whose faces are split into two primitives (materials) down the middle.
fn two_materials() -> Mesh {
    let (p, t) = grid(10, 6, false, |u, v| {
        Vec3::new(10.0 * u, 6.0 * v, (2.0 * u).sin())
    });
    let mut mesh = Mesh::from_triangles(&p, &t, None).unwrap();
    let n = mesh.faces.len();
    let one = mesh.primitives[0].clone();
    mesh.primitives = vec![
        dreamuv::PrimitiveInfo {
            material: Some(0),
            faces: 0..n / 2,
            ..one.clone()
        },
        dreamuv::PrimitiveInfo {
            primitive: 1,
            material: Some(1),
            faces: n / 2..n,
            ..one
        },
    ];
    mesh
}

/// A Möbius strip: one edge line where the strip joins itself is used the same way round by both faces
/// (not consistently orientable).
fn moebius() -> Mesh {
    let (n, w) = (24u32, 2u32);
    let mut p = Vec::new();
    for i in 0..n {
        let a = TAU * i as f32 / n as f32;
        for j in 0..=w {
            let s = j as f32 / w as f32 - 0.5;
            let r = 2.0 + s * (a / 2.0).cos();
            p.push(Vec3::new(r * a.cos(), r * a.sin(), s * (a / 2.0).sin()));
        }
    }
    let id = |i: u32, j: u32| -> u32 {
        if i == n {
            // the strip comes back flipped
            w - j
        } else {
            i * (w + 1) + j
        }
    };
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..w {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    Mesh::from_triangles(&p, &t, None).unwrap()
}

/// Every fixture (the .glb files and the two-primitive .gltf), by name.
fn fixtures() -> Vec<(String, Mesh)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".glb") || n.ends_with(".gltf"))
        .collect();
    names.sort();
    assert!(names.len() >= 4, "fixtures: {names:?}");
    names
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            let asset = dreamuv::io::load(&bytes, &Default::default()).unwrap();
            (n, asset.mesh)
        })
        .collect()
}

/// The procedural shapes the learned seams are checked on, by name.
fn shapes() -> Vec<(&'static str, Mesh)> {
    vec![
        ("cube", cube()),
        ("open tube", open_tube()),
        ("icosphere", icosphere(2)),
        ("uv sphere", uv_sphere()),
        ("torus", torus()),
        ("capped cylinder", capped_cylinder()),
        ("plate with a hole", plate_with_hole()),
        ("non-manifold fan", non_manifold_fan()),
        ("t-junction", t_junction()),
        ("degenerate faces", with_degenerate_faces()),
        ("two pieces", two_pieces()),
        ("two materials", two_materials()),
    ]
}

/// Every face of `faces` in exactly one chart, and no other face; every slit an edge of its chart.
fn check_covers(name: &str, mesh: &Mesh, faces: &[u32], cut: &Cut) {
    let mut seen = vec![0u32; mesh.faces.len()];
    // (empty charts are checked on their own: `learned_cuts_have_no_empty_charts`)
    for c in &cut.charts {
        for &f in c {
            seen[f as usize] += 1;
        }
    }
    let mut wanted = vec![0u32; mesh.faces.len()];
    faces.iter().for_each(|&f| wanted[f as usize] = 1);
    assert_eq!(seen, wanted, "{name}: faces not covered exactly once");
    for &[a, b] in &cut.slits {
        assert!(a < b, "{name}: slit {a}-{b} not ordered");
        assert!(
            cut.charts.iter().any(|c| {
                c.iter().any(|&f| {
                    let t = mesh.faces[f as usize];
                    t.contains(&a) && t.contains(&b)
                })
            }),
            "{name}: slit {a}-{b} is no edge of any chart"
        );
    }
}

/// The cut's charts as [`charts::from_layout`] finds them on its layout: one per chart of the cut, with the
/// same faces.
fn layout_charts(name: &str, mesh: &Mesh, cut: &Cut) {
    let layout = seams::cut_layout(mesh, None, cut);
    assert_eq!(layout.faces.len(), mesh.faces.len());
    let found = charts::from_layout(mesh, &layout, Connectivity::Edge);
    let mut want: Vec<Vec<u32>> = cut
        .charts
        .iter()
        .filter(|c| !c.is_empty())
        .map(|c| {
            let mut c = c.clone();
            c.sort_unstable();
            c
        })
        .collect();
    want.sort();
    let mut got: Vec<Vec<u32>> = found.iter().map(|c| c.faces.clone()).collect();
    got.sort();
    assert_eq!(
        got.len(),
        want.len(),
        "{name}: the layout has {} charts, the cut {}",
        got.len(),
        want.len()
    );
    assert_eq!(got, want, "{name}: the layout's charts are not the cut's");
}

/// A chart whose faces all have zero area (a sliver or a face repeating a vertex): the only chart that may be
/// other than a disk.
fn degenerate_only(mesh: &Mesh, faces: &[u32]) -> bool {
    faces
        .iter()
        .all(|&f| dreamuv::tri_area_3d(&mesh.positions, &mesh.faces[f as usize]) == 0.0)
}

/// Learned cut of the whole mesh: coverage, every chart a disk in its layout, materials never mixed.
fn check_learned_cut(name: &str, mesh: &Mesh) -> (Cut, Vec<usize>) {
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let cut = seams::cut(mesh, &all, &learned()).unwrap_or_else(|e| panic!("{name}: {e}"));
    check_covers(name, mesh, &all, &cut);
    let layout = seams::cut_layout(mesh, None, &cut);
    let mut rings = Vec::new();
    for c in charts::from_layout(mesh, &layout, Connectivity::Edge) {
        // the exceptions: a chart of zero-area faces only, and a disk with holes whose LSCM flattening is
        // valid: the executor keeps those when they pass its check (the plate with a hole's top face, an
        // annulus), and so does the heuristic it hands uncertain charts to
        if degenerate_only(mesh, &c.faces) {
            continue;
        }
        if let Topology::DiskWithHoles { .. } = c.topology {
            let uv = dreamuv::classic::lscm(&c.patch().unwrap()).unwrap();
            let v = dreamuv::post::check(&c.surface().unwrap(), &uv).unwrap();
            assert!(
                v.is_valid(),
                "{name}: chart {} with holes flattens invalidly: {v:?}",
                c.id
            );
            rings.push(c.len());
            continue;
        }
        assert_eq!(
            c.topology,
            Topology::Disk,
            "{name}: chart {} ({} faces) is not a disk",
            c.id,
            c.len()
        );
    }
    if mesh.primitives.len() > 1 {
        for c in cut.charts.iter().filter(|c| !c.is_empty()) {
            let p = mesh.face_primitive(c[0] as usize);
            assert!(
                c.iter().all(|&f| mesh.face_primitive(f as usize) == p),
                "{name}: a chart mixes primitives"
            );
        }
    }
    (cut, rings)
}

/// The whole unwrap with learned seams: no flip, no overlap, the learned seams used (no fallback warning),
/// and the same layout twice.
fn check_learned_unwrap(name: &str, mesh: &Mesh) {
    let opts = UnwrapOptions {
        method: Method::LSCM_RECTIFY,
        reseam: true,
        seams: learned(),
        ..Default::default()
    };
    let out = dreamuv::unwrap::unwrap_mesh(mesh, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(
        !out.warnings.iter().any(|w| w.contains("heuristic seams")),
        "{name}: {:?}",
        out.warnings
    );
    assert_flip_and_overlap_free(name, mesh, &out.layout);
    assert!(out.layout.uv.iter().all(|q| q.is_finite()), "{name}");
    let again = dreamuv::unwrap::unwrap_mesh(mesh, &opts).unwrap();
    assert!(
        again.layout == out.layout,
        "{name}: two learned unwraps differ"
    );
    assert_eq!(again.charts, out.charts, "{name}");
}

#[test]
fn learned_cuts_of_every_fixture_are_disks_and_unwrap_validly() {
    for (name, mesh) in fixtures() {
        let (cut, rings) = check_learned_cut(&name, &mesh);
        println!("{name}: {} charts, with holes: {rings:?}", cut.charts.len());
        if name.ends_with(".glb") {
            assert!(cut.charts.len() >= 2, "{name}: {} charts", cut.charts.len());
        }
        check_learned_unwrap(&name, &mesh);
    }
}

#[test]
fn learned_cuts_of_procedural_shapes_are_disks_and_unwrap_validly() {
    for (name, mesh) in shapes() {
        let (cut, rings) = check_learned_cut(name, &mesh);
        println!("{name}: {} charts, with holes: {rings:?}", cut.charts.len());
        if matches!(name, "icosphere" | "uv sphere" | "cube" | "two pieces") {
            assert!(
                cut.charts.len() >= 2,
                "{name}: a closed surface in one chart"
            );
        }
        // a torus may be one chart: opened into a disk along two loops (check_learned_cut checks the disks)
        check_learned_unwrap(name, &mesh);
    }
}

#[test]
fn learned_cuts_are_deterministic() {
    let all = |m: &Mesh| (0..m.faces.len() as u32).collect::<Vec<_>>();
    for (name, mesh) in shapes()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .chain(fixtures())
    {
        let a = seams::cut(&mesh, &all(&mesh), &learned()).unwrap();
        let b = seams::cut(&mesh, &all(&mesh), &learned()).unwrap();
        assert_eq!(a, b, "{name}");
    }
}

/// The layout of a learned cut has exactly the cut's charts, also where the executor left a chart to the
/// heuristic (whose charts bring their own seams: no edge inside them may become a cut).
#[test]
fn learned_cut_layouts_have_the_cuts_charts() {
    let all = |m: &Mesh| (0..m.faces.len() as u32).collect::<Vec<_>>();
    for (name, mesh) in shapes()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .chain(fixtures())
    {
        let cut = seams::cut(&mesh, &all(&mesh), &learned()).unwrap();
        layout_charts(&name, &mesh, &cut);
    }
}

/// A learned cut lists no empty chart.
#[test]
fn learned_cuts_have_no_empty_charts() {
    let all = |m: &Mesh| (0..m.faces.len() as u32).collect::<Vec<_>>();
    for (name, mesh) in shapes()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .chain(fixtures())
    {
        let cut = seams::cut(&mesh, &all(&mesh), &learned()).unwrap();
        let empty = cut.charts.iter().filter(|c| c.is_empty()).count();
        assert_eq!(
            empty,
            0,
            "{name}: {empty} of {} charts are empty",
            cut.charts.len()
        );
    }
}

#[test]
fn a_subset_of_faces_is_cut_alone() {
    // the sphere's upper half: the cut covers those faces only, and its layout leaves the others alone
    let mesh = uv_sphere();
    let half: Vec<u32> = (0..mesh.faces.len() as u32)
        .filter(|&f| {
            let t = mesh.faces[f as usize];
            t.iter().map(|&v| mesh.positions[v as usize].z).sum::<f32>() > 0.0
        })
        .collect();
    let cut = seams::cut(&mesh, &half, &learned()).unwrap();
    check_covers("upper half", &mesh, &half, &cut);
    let layout = seams::cut_layout(&mesh, None, &cut);
    for c in charts::from_layout(&mesh, &layout, Connectivity::Edge) {
        if c.faces.iter().all(|f| half.binary_search(f).is_ok()) {
            assert_eq!(c.topology, Topology::Disk, "upper half: chart {}", c.id);
        } else {
            // outside the cut: every face on its own fresh vertices
            assert_eq!(c.len(), 1);
        }
    }
}

#[test]
fn an_empty_face_list_gives_an_empty_cut() {
    for mesh in [cube(), Mesh::default()] {
        for opts in [learned(), SeamOptions::default()] {
            let cut = seams::cut(&mesh, &[], &opts).unwrap();
            assert_eq!(cut, Cut::default(), "{:?}", opts.mode);
        }
    }
}

/// A Möbius strip: the edge whose two faces meet the same way round stays cut in the layout too, so every
/// chart is the disk the executor checked, not the non-orientable strip.
#[test]
fn a_moebius_strip_is_cut_into_disks() {
    let (_, rings) = check_learned_cut("moebius", &moebius());
    assert!(rings.is_empty());
}

// ---------------------------------------------------------------------------------------------- weights

static SHIPPED: &[u8] = include_bytes!("../crate/weights/seams.safetensors");

/// Weights as (name, shape, f32 values).
type Tensors = Vec<(String, Vec<usize>, Vec<f32>)>;

/// The shipped weights, int8 matrices multiplied out by their row scales (which are then left out), and
/// their metadata.
fn shipped_tensors() -> (Tensors, std::collections::HashMap<String, String>) {
    let st = safetensors::SafeTensors::deserialize(SHIPPED).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(SHIPPED).unwrap();
    let floats = |t: &safetensors::tensor::TensorView<'_>| -> Vec<f32> {
        match t.dtype() {
            safetensors::Dtype::F16 => t
                .data()
                .chunks_exact(2)
                .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                .collect(),
            safetensors::Dtype::F32 => t
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            d => panic!("{d:?}"),
        }
    };
    let mut out: Tensors = st
        .tensors()
        .into_iter()
        .filter(|(name, _)| !name.ends_with(".scale"))
        .map(|(name, t)| {
            let v: Vec<f32> = match t.dtype() {
                safetensors::Dtype::I8 => {
                    let scale = floats(&st.tensor(&format!("{name}.scale")).unwrap());
                    let cols = t.shape()[1];
                    t.data()
                        .iter()
                        .enumerate()
                        .map(|(k, &q)| q as i8 as f32 * scale[k / cols])
                        .collect()
                }
                _ => floats(&t),
            };
            (name, t.shape().to_vec(), v)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    (out, meta.metadata().clone().unwrap_or_default())
}

/// `tensors` written as f32 safetensors with `meta`.
fn write_f32(tensors: &Tensors, meta: &std::collections::HashMap<String, String>) -> Vec<u8> {
    let bytes: Vec<Vec<u8>> = tensors
        .iter()
        .map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, shape, _), b)| {
            (
                name.clone(),
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                    .unwrap(),
            )
        })
        .collect();
    safetensors::serialize(views, Some(meta.clone())).unwrap()
}

/// `from_safetensors` on `bytes` fails with an error naming the seam weights (and `what`), never panics.
fn rejects(case: &str, bytes: &[u8], what: &str) {
    match SeamNet::from_safetensors(bytes) {
        Ok(_) => panic!("{case}: loaded"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("seam weights"), "{case}: {msg}");
            assert!(msg.contains(what), "{case}: {msg:?} does not say {what:?}");
        }
    }
}

#[test]
fn the_shipped_seam_weights_load_and_an_f32_copy_gives_the_same_cut() {
    let net = SeamNet::builtin().unwrap();
    let c = net.config();
    assert!(
        c.hidden > 0 && c.threshold > 0.0 && c.threshold < 1.0,
        "{c:?}"
    );
    let (tensors, meta) = shipped_tensors();
    let copy = SeamNet::from_safetensors(&write_f32(&tensors, &meta)).unwrap();
    assert_eq!(copy.config(), net.config());
    let mesh = torus();
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let opts = learned();
    assert_eq!(
        seams::execute::learned(&mesh, &all, &opts, &copy),
        seams::cut(&mesh, &all, &opts).unwrap()
    );
}

#[test]
fn seam_weights_that_are_not_valid_are_refused_with_a_clear_error() {
    rejects("empty", &[], "");
    rejects("garbage", b"this is not a safetensors file at all", "");
    rejects("a huge header length", &[0xff; 64], "");
    // every prefix of the shipped file (the header alone, half the tensors, ...)
    let step = (SHIPPED.len() / 97).max(1);
    for n in (0..SHIPPED.len()).step_by(step).chain([SHIPPED.len() - 1]) {
        rejects(&format!("truncated to {n} bytes"), &SHIPPED[..n], "");
    }
    let (tensors, meta) = shipped_tensors();
    let with = |f: &dyn Fn(&mut Tensors, &mut std::collections::HashMap<String, String>)| {
        let (mut t, mut m) = (tensors.clone(), meta.clone());
        f(&mut t, &mut m);
        write_f32(&t, &m)
    };
    // the f32 copy itself loads: what follows fails for what it changes
    SeamNet::from_safetensors(&with(&|_, _| {})).unwrap();
    rejects(
        "no config",
        &with(&|_, m| {
            m.remove("seam_config");
        }),
        "seam_config",
    );
    rejects(
        "a config that is not JSON",
        &with(&|_, m| {
            m.insert("seam_config".into(), "{hidden: ".into());
        }),
        "",
    );
    rejects(
        "hidden 0",
        &with(&|_, m| {
            m.insert("seam_config".into(), r#"{"hidden":0,"rounds":3}"#.into());
        }),
        "implausible",
    );
    rejects(
        "too many rounds",
        &with(&|_, m| {
            m.insert("seam_config".into(), r#"{"hidden":32,"rounds":99}"#.into());
        }),
        "implausible",
    );
    // a config that does not match the tensors
    let c = SeamNet::builtin().unwrap().config().clone();
    rejects(
        "a wider config than the tensors",
        &with(&|_, m| {
            let s = serde_json::json!({"hidden": c.hidden * 2, "rounds": c.rounds, "threshold": c.threshold});
            m.insert("seam_config".into(), s.to_string());
        }),
        "shape",
    );
    rejects(
        "more rounds than tensors",
        &with(&|_, m| {
            let s = serde_json::json!({"hidden": c.hidden, "rounds": c.rounds + 1, "threshold": c.threshold});
            m.insert("seam_config".into(), s.to_string());
        }),
        &format!("round.{}", c.rounds),
    );
    for name in ["enc.0.weight", "input.mean", "head.1.bias"] {
        rejects(
            &format!("no {name}"),
            &with(&|t, _| t.retain(|x| x.0 != name)),
            name,
        );
    }
    rejects(
        "a transposed weight",
        &with(&|t, _| {
            let w = t.iter_mut().find(|x| x.0 == "enc.0.weight").unwrap();
            w.1.reverse();
        }),
        "enc.0.weight has shape",
    );
    rejects(
        "a flattened weight",
        &with(&|t, _| {
            let w = t.iter_mut().find(|x| x.0 == "round.0.a.weight").unwrap();
            w.1 = vec![w.2.len()];
        }),
        "round.0.a.weight has shape",
    );
    rejects(
        "a shorter bias",
        &with(&|t, _| {
            let b = t.iter_mut().find(|x| x.0 == "enc.1.bias").unwrap();
            b.2.pop();
            b.1 = vec![b.2.len()];
        }),
        "enc.1.bias has shape",
    );
    rejects(
        "a NaN",
        &with(&|t, _| t.iter_mut().find(|x| x.0 == "head.0.weight").unwrap().2[3] = f32::NAN),
        "non-finite",
    );
    rejects(
        "a zero deviation",
        &with(&|t, _| t.iter_mut().find(|x| x.0 == "input.std").unwrap().2[0] = 0.0),
        "std",
    );
    // a tensor of another dtype (f64 here), shape right
    let (mut t, m) = (tensors.clone(), meta.clone());
    let bias: Vec<u8> = {
        let b = t.iter().find(|x| x.0 == "enc.0.bias").unwrap();
        b.2.iter().flat_map(|x| (*x as f64).to_le_bytes()).collect()
    };
    let shape = t.iter().find(|x| x.0 == "enc.0.bias").unwrap().1.clone();
    t.retain(|x| x.0 != "enc.0.bias");
    let rest: Vec<Vec<u8>> = t
        .iter()
        .map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let mut views: Vec<(String, safetensors::tensor::TensorView<'_>)> = t
        .iter()
        .zip(&rest)
        .map(|((name, shape, _), b)| {
            (
                name.clone(),
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                    .unwrap(),
            )
        })
        .collect();
    views.push((
        "enc.0.bias".into(),
        safetensors::tensor::TensorView::new(safetensors::Dtype::F64, shape, &bias).unwrap(),
    ));
    rejects(
        "an f64 tensor",
        &safetensors::serialize(views, Some(m)).unwrap(),
        "enc.0.bias is F64",
    );
    // flipping any single byte of the header never panics (it may still load, when the byte is a digit of a
    // number in the metadata, say)
    let header = 8 + u64::from_le_bytes(SHIPPED[..8].try_into().unwrap()) as usize;
    let mut bytes = SHIPPED.to_vec();
    for i in (0..header).step_by((header / 200).max(1)) {
        bytes[i] ^= 0x5a;
        let _ = SeamNet::from_safetensors(&bytes);
        bytes[i] ^= 0x5a;
    }
}

/// A seam net too narrow for its head (width 1) is refused when it loads, not a panic when it infers.
#[test]
fn a_seam_net_of_width_one_is_refused_or_infers() {
    let (tensors, mut meta) = shipped_tensors();
    let c = SeamNet::builtin().unwrap().config().clone();
    let features = tensors.iter().find(|x| x.0 == "input.mean").unwrap().1[0];
    let shape = |name: &str| -> Vec<usize> {
        let (inp, out) = match name {
            n if n.starts_with("enc.0") => (features, 1),
            n if n.starts_with("round.") && n.contains(".a.") => (4, 1),
            n if n.starts_with("head.0") => (1, 0),
            n if n.starts_with("head.1") => (0, 1),
            _ => (1, 1),
        };
        if name.ends_with(".weight") {
            vec![out, inp]
        } else {
            vec![out]
        }
    };
    let narrow: Tensors = tensors
        .iter()
        .map(|(name, s, v)| {
            if name.starts_with("input.") {
                (name.clone(), s.clone(), v.clone())
            } else {
                let s = shape(name);
                let n = s.iter().product();
                (name.clone(), s, vec![0.1; n])
            }
        })
        .collect();
    let s = serde_json::json!({"hidden": 1, "rounds": c.rounds, "threshold": c.threshold});
    meta.insert("seam_config".into(), s.to_string());
    let Ok(net) = SeamNet::from_safetensors(&write_f32(&narrow, &meta)) else {
        return; // refused: fine
    };
    let mesh = cube();
    let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let cut = seams::execute::learned(&mesh, &all, &learned(), &net);
    check_covers("width one", &mesh, &all, &cut);
}

// --------------------------------------------------------------------------------------------- property

/// A random small triangle soup: positions on a coarse lattice (so some weld), faces of random corners (some
/// repeat a vertex, some are used twice or the other way round).
fn soup() -> impl Strategy<Value = Mesh> {
    (
        proptest::collection::vec((-2i8..3, -2i8..3, -2i8..3), 3..24),
        proptest::collection::vec((0usize..24, 0usize..24, 0usize..24), 1..40),
    )
        .prop_map(|(pts, tris)| {
            let p: Vec<Vec3> = pts
                .iter()
                .map(|&(x, y, z)| Vec3::new(x as f32, y as f32 * 0.7, z as f32 * 1.3))
                .collect();
            let n = p.len();
            let t: Vec<[u32; 3]> = tris
                .iter()
                .map(|&(a, b, c)| [(a % n) as u32, (b % n) as u32, (c % n) as u32])
                .collect();
            Mesh::from_triangles(&p, &t, None).unwrap()
        })
}

/// A perturbed grid: jittered, folded by a random height field and optionally wrapped into a tube, with
/// random faces dropped or turned the other way round.
fn perturbed_grid() -> impl Strategy<Value = Mesh> {
    (
        2u32..9,
        2u32..9,
        any::<bool>(),
        0.0f32..0.4,
        -2.0f32..2.0,
        any::<u64>(),
        0u32..5,
        0u32..4,
    )
        .prop_map(|(nu, nv, wrap, jitter, fold, seed, drop, flip)| {
            let mut state = seed | 1;
            let mut r = move || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
            };
            let nu = if wrap { nu.max(3) } else { nu };
            let noise: Vec<f32> = (0..(nu + 1) * (nv + 1) * 3).map(|_| r() * jitter).collect();
            let (p, mut t) = grid(nu, nv, wrap, |u, v| {
                let k = ((v * nv as f32).round() as u32 * (nu + 1) + (u * nu as f32).round() as u32)
                    as usize
                    * 3;
                let (dx, dy, dz) = (noise[k], noise[k + 1], noise[k + 2]);
                if wrap {
                    let a = u * TAU;
                    Vec3::new(a.cos() + dx * 0.2, 2.0 * v + dy * 0.2, -a.sin() + dz * 0.2)
                } else {
                    Vec3::new(
                        u * nu as f32 + dx,
                        v * nv as f32 + dy,
                        fold * (3.0 * u).sin() * v + dz,
                    )
                }
            });
            let n = t.len();
            for k in 0..flip {
                let f = (k as usize * 7 + (seed % 1000) as usize) % n;
                t[f].swap(1, 2);
            }
            for k in 0..drop.min(n as u32 - 1) {
                t.remove((k as usize * 13 + (seed % 997) as usize) % t.len());
            }
            Mesh::from_triangles(&p, &t, None).unwrap()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn learned_cuts_of_triangle_soups_cover_every_face_once(mesh in soup()) {
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let cut = seams::cut(&mesh, &all, &learned()).unwrap();
        check_covers("soup", &mesh, &all, &cut);
        // and the layout it cuts has a UV face for every face
        let layout = seams::cut_layout(&mesh, None, &cut);
        prop_assert_eq!(layout.faces.len(), mesh.faces.len());
        prop_assert!(layout.faces.iter().flatten().all(|&i| (i as usize) < layout.uv.len()));
    }

    #[test]
    fn learned_cuts_of_perturbed_grids_cover_every_face_once(mesh in perturbed_grid()) {
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let cut = seams::cut(&mesh, &all, &learned()).unwrap();
        check_covers("grid", &mesh, &all, &cut);
        let layout = seams::cut_layout(&mesh, None, &cut);
        prop_assert!(layout.faces.iter().flatten().all(|&i| (i as usize) < layout.uv.len()));
    }
}
