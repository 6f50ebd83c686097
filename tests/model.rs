//! The learned model: gradients reach every parameter, zero-mean output, overfitting one real chart,
//! f16 round trip, sampler determinism and diversity, MITL gradients, a short training smoke run, and the
//! fused path against the candle graph (one forward pass, and whole sampler runs).

use std::collections::HashMap;
use std::path::Path;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use dreamuv::charts::{self, Connectivity};
use dreamuv::learned::loss::{self, LossWeights};
use dreamuv::learned::net::GraphBatch;
use dreamuv::learned::train::{TrainChart, TrainConfig, Trainer};
use dreamuv::learned::{
    self, features, ChartGraph, Config, FlowNet, Frame, Fused, Prior, Rng, SampleOptions,
    VelocityField,
};
use dreamuv::Model;

/// Usable charts of a fixture, as training samples.
fn fixture_charts(name: &str, cfg: &Config) -> Vec<TrainChart> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures")
        .join(name);
    let a = dreamuv::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
    let layout = a.mesh.uv_layout(0).unwrap();
    charts::from_layout(&a.mesh, &layout, Connectivity::Edge)
        .into_iter()
        .filter(|c| c.len() >= 4 && c.is_flattenable() && c.flipped_faces() == 0)
        .filter_map(|c| {
            let g = cfg.encode(&c.patch().ok()?).ok()?;
            let target = features::target_uv(&g, &c.uv, &c.triangles, cfg.frame)?;
            Some(TrainChart {
                graph: g,
                target,
                tris: c.triangles,
                positions: c.positions,
                artist: c.uv,
            })
        })
        .collect()
}

fn tiny() -> Config {
    Config::preset("tiny").unwrap()
}

#[test]
fn every_parameter_gets_a_gradient_and_output_is_zero_mean_per_chart() {
    let cfg = tiny();
    let charts = fixture_charts("tool_axe.glb", &cfg);
    assert!(charts.len() >= 3);
    let dev = Device::Cpu;
    let varmap = VarMap::new();
    let model = FlowNet::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &dev)).unwrap();
    let graphs: Vec<&ChartGraph> = charts.iter().take(3).map(|c| &c.graph).collect();
    let g = GraphBatch::new(&graphs, &cfg, &dev).unwrap();
    let mut rng = Rng::new(1);
    let x0 = learned::start(&graphs, cfg.prior, cfg.noise_std, &mut rng);
    let x0 = Tensor::from_vec(x0.concat(), (g.n, 2), &dev).unwrap();
    let t = Tensor::from_vec(vec![0.1f32, 0.5, 0.9], 3, &dev).unwrap();
    let v = model.forward(&g, &x0, &t).unwrap();
    // zero mean per chart
    let rows = v.to_vec2::<f32>().unwrap();
    let mut at = 0;
    for gr in &graphs {
        let m = rows[at..at + gr.n]
            .iter()
            .fold([0.0f32; 2], |a, r| [a[0] + r[0], a[1] + r[1]]);
        assert!(
            m[0].abs() / (gr.n as f32) < 1e-5 && m[1].abs() / (gr.n as f32) < 1e-5,
            "chart mean {m:?}"
        );
        at += gr.n;
    }
    let x1: Vec<f32> = charts
        .iter()
        .take(3)
        .flat_map(|c| c.target.iter().flat_map(|p| *p))
        .collect();
    let x1 = Tensor::from_vec(x1, (g.n, 2), &dev).unwrap();
    let w = loss::vertex_weights(&graphs, LossWeights::default(), &dev).unwrap();
    let l = loss::flow_matching(&model, &g, &x0, &x1, &t, &w).unwrap();
    let grads = l.backward().unwrap();
    let data = varmap.data().lock().unwrap();
    assert!(data.len() > 20);
    for (name, var) in data.iter() {
        let gr = grads
            .get(var.as_tensor())
            .unwrap_or_else(|| panic!("{name}: no gradient"));
        let norm = gr
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(
            norm > 0.0 && norm.is_finite(),
            "{name}: gradient norm {norm}"
        );
    }
}

fn trainer(cfg: TrainConfig, tag: &str) -> (Trainer, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("dreamuv-model-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    (Trainer::new(cfg, &dir, false).unwrap(), dir)
}

fn rms(a: &[[f32; 2]], b: &[[f32; 2]]) -> f32 {
    (a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum::<f32>()
        / a.len() as f32)
        .sqrt()
}

#[test]
fn overfits_one_real_chart_and_samples_land_on_it() {
    for prior in [Prior::Lscm, Prior::Straight, Prior::Noise] {
        let model = Config {
            prior,
            frame: Frame::Prior,
            noise_std: if prior == Prior::Noise { 1.0 } else { 0.3 },
            ..tiny()
        };
        let cfg = TrainConfig {
            model: model.clone(),
            steps: 2500,
            mitl_steps: 0,
            lr: 1e-2,
            warmup: 20,
            ema_decay: 0.9,
            ..Default::default()
        };
        let charts = fixture_charts("tool_axe.glb", &model);
        let chart = charts.iter().max_by_key(|c| c.graph.n).unwrap();
        let (mut tr, dir) = trainer(cfg, &format!("overfit-{prior:?}"));
        let mut rng = Rng::new(3);
        let mut first = 0.0;
        let mut last = 0.0;
        for s in 0..2500 {
            let (l, _) = tr.train_step(&[chart], &mut rng).unwrap();
            if s < 20 {
                first += l / 20.0;
            }
            if s >= 2450 {
                last += l / 50.0;
            }
        }
        assert!(
            first / last >= 20.0,
            "{prior:?}: loss fell only from {first} to {last}"
        );
        let out = learned::sample(
            &Fused::new(tr.model()).unwrap(),
            &[&chart.graph],
            &SampleOptions {
                steps: 16,
                seed: 9,
                ..Default::default()
            },
            &mut |_, _| {},
        )
        .unwrap();
        let e = rms(&out[0], &chart.target);
        assert!(
            e < 0.1,
            "{prior:?}: sampled layout {e} RMS from the target (chart has unit area)"
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn f16_weights_round_trip_and_the_sampler_is_seeded() {
    let cfg = TrainConfig {
        model: tiny(),
        steps: 30,
        mitl_steps: 0,
        warmup: 5,
        ..Default::default()
    };
    let charts = fixture_charts("han_bixie.glb", &cfg.model);
    let (mut tr, dir) = trainer(cfg, "f16");
    let mut rng = Rng::new(5);
    let refs: Vec<&TrainChart> = charts.iter().collect();
    for _ in 0..30 {
        tr.train_step(&refs[..3], &mut rng).unwrap();
    }
    let bytes = tr
        .export_weights(&HashMap::from([("steps".to_string(), "30".to_string())]))
        .unwrap();
    let f32_model = Model::new(&tr.ema_model().unwrap()).unwrap();
    let f16_model = Model::from_safetensors(&bytes, None).unwrap();
    assert_eq!(f16_model.config(), &tr.cfg.model);
    assert_eq!(
        learned::model::read_metadata(&bytes).unwrap()["steps"],
        "30"
    );
    let graphs: Vec<&ChartGraph> = charts.iter().take(4).map(|c| &c.graph).collect();
    // diversity needs start noise: the automatic temperature of a prior-conditioned model is 0
    let opts = SampleOptions {
        steps: 8,
        seed: 1,
        temperature: Some(1.0),
    };
    let a = f32_model.sample(&graphs, &opts, &mut |_, _| {}).unwrap();
    let b = f16_model.sample(&graphs, &opts, &mut |_, _| {}).unwrap();
    let again = f16_model.sample(&graphs, &opts, &mut |_, _| {}).unwrap();
    let other = f16_model
        .sample(
            &graphs,
            &SampleOptions {
                seed: 2,
                ..opts.clone()
            },
            &mut |_, _| {},
        )
        .unwrap();
    // at temperature 0 the seed does not matter: the start is the prior itself
    let cold = |seed| {
        let o = SampleOptions {
            steps: 8,
            seed,
            temperature: None,
        };
        f16_model.sample(&graphs, &o, &mut |_, _| {}).unwrap()
    };
    assert_eq!(cold(1), cold(2));
    let mut steps_seen = 0;
    f16_model
        .sample(&graphs, &opts, &mut |s, n| {
            assert_eq!(n, 8);
            steps_seen = s;
        })
        .unwrap();
    assert_eq!(steps_seen, 8);
    for i in 0..graphs.len() {
        assert!(
            rms(&a[i], &b[i]) < 1e-2,
            "f16 moved chart {i} by {}",
            rms(&a[i], &b[i])
        );
        assert_eq!(b[i], again[i], "same seed, same layout");
        assert!(
            rms(&b[i], &other[i]) > 1e-3,
            "another seed gives another layout"
        );
    }
    assert!(Model::from_safetensors(b"not weights", None).is_err());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn mitl_gradient_flows_only_into_the_active_model() {
    let cfg = tiny();
    let charts = fixture_charts("tool_axe.glb", &cfg);
    let dev = Device::Cpu;
    let (active_vars, ema_vars) = (VarMap::new(), VarMap::new());
    let active = FlowNet::new(
        &cfg,
        VarBuilder::from_varmap(&active_vars, DType::F32, &dev),
    )
    .unwrap();
    let ema = FlowNet::new(&cfg, VarBuilder::from_varmap(&ema_vars, DType::F32, &dev)).unwrap();
    let graphs: Vec<&ChartGraph> = charts.iter().take(2).map(|c| &c.graph).collect();
    let g = GraphBatch::new(&graphs, &cfg, &dev).unwrap();
    let x0 = learned::start(&graphs, cfg.prior, cfg.noise_std, &mut Rng::new(2));
    let x0 = Tensor::from_vec(x0.concat(), (g.n, 2), &dev).unwrap();
    let x1: Vec<f32> = charts
        .iter()
        .take(2)
        .flat_map(|c| c.target.iter().flat_map(|p| *p))
        .collect();
    let x1 = Tensor::from_vec(x1, (g.n, 2), &dev).unwrap();
    let t1 = Tensor::from_vec(vec![0.2f32, 0.4], 2, &dev).unwrap();
    let t2 = Tensor::from_vec(vec![0.5f32, 0.7], 2, &dev).unwrap();
    let w = loss::vertex_weights(&graphs, LossWeights::default(), &dev).unwrap();
    let l = loss::model_in_the_loop(&active, &ema, &g, &x0, &x1, &t1, &t2, &w).unwrap();
    let grads = l.backward().unwrap();
    for (name, v) in active_vars.data().lock().unwrap().iter() {
        assert!(
            grads.get(v.as_tensor()).is_some(),
            "active {name} has no gradient"
        );
    }
    for (name, v) in ema_vars.data().lock().unwrap().iter() {
        assert!(
            grads.get(v.as_tensor()).is_none(),
            "EMA {name} received a gradient"
        );
    }
}

#[test]
fn short_training_run_lowers_the_loss_checkpoints_and_resumes() {
    let model = tiny();
    let mut charts = fixture_charts("han_bixie.glb", &model);
    charts.extend(fixture_charts("tool_axe.glb", &model));
    let val: Vec<TrainChart> = charts.iter().take(3).cloned().collect();
    let cfg = TrainConfig {
        model,
        steps: 60,
        mitl_steps: 10,
        batch_vertices: 400,
        warmup: 5,
        val_every: 35,
        checkpoint_every: 35,
        ..Default::default()
    };
    let (mut tr, dir) = trainer(cfg.clone(), "smoke");
    let mut logs = Vec::new();
    tr.run(&charts, &val, 5, &mut |e| logs.push(e.clone()))
        .unwrap();
    assert_eq!(tr.step(), 70);
    let fm: Vec<f64> = logs
        .iter()
        .filter(|e| e.stage == "fm")
        .map(|e| e.loss)
        .collect();
    let (head, tail) = (
        fm[..3].iter().sum::<f64>() / 3.0,
        fm[fm.len() - 3..].iter().sum::<f64>() / 3.0,
    );
    assert!(tail < head, "loss did not decrease: {head} -> {tail}");
    assert!(logs.iter().any(|e| e.stage == "mitl"), "stage 2 ran");
    let v = logs.iter().rev().find_map(|e| e.val.clone()).unwrap();
    assert!(v.pack.is_finite() && v.artist_rmse.is_finite() && v.lscm_pack.is_finite());
    let log = std::fs::read_to_string(dir.join("log.jsonl")).unwrap();
    assert_eq!(log.lines().count(), logs.len());
    // resume continues from the checkpoint with the same parameters
    let before: Vec<(String, Tensor)> = tr.params();
    let resumed = Trainer::new(TrainConfig::default(), &dir, true).unwrap();
    assert_eq!(resumed.step(), 70);
    assert_eq!(resumed.cfg, cfg, "resume reads the run's own config");
    for ((n, a), (m, b)) in before.iter().zip(resumed.params().iter()) {
        assert_eq!(n, m);
        let d = a
            .sub(b)
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert_eq!(d, 0.0, "{n} differs after resume");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_model_method_unwraps_a_real_mesh_into_a_valid_packed_layout() {
    let cfg = TrainConfig {
        model: tiny(),
        steps: 20,
        mitl_steps: 0,
        warmup: 5,
        ..Default::default()
    };
    let charts = fixture_charts("han_bixie.glb", &cfg.model);
    let (mut tr, dir) = trainer(cfg, "unwrap");
    let mut rng = Rng::new(8);
    let refs: Vec<&TrainChart> = charts.iter().collect();
    for _ in 0..20 {
        tr.train_step(&refs, &mut rng).unwrap();
    }
    let net = Model::from_safetensors(&tr.export_weights(&HashMap::new()).unwrap(), None).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/han_bixie.glb");
    let asset = dreamuv::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
    let gate = dreamuv::UnwrapOptions::default().model_min_triangles;
    assert_eq!(
        gate, 4,
        "the smallest chart the model flattens is its training minimum"
    );
    for (method, min) in dreamuv::Method::LEARNED
        .into_iter()
        .flat_map(|m| [(m, gate), (m, 1)])
    {
        let opts = dreamuv::UnwrapOptions {
            method,
            samples: 2,
            model_min_triangles: min,
            ..Default::default()
        };
        assert!(
            dreamuv::unwrap::unwrap_mesh(&asset.mesh, &opts).is_err(),
            "the model method without weights is an error"
        );
        let mut stages = Vec::new();
        let out =
            dreamuv::unwrap::unwrap_mesh_with(&asset.mesh, &opts, Some(&net), &mut |s, d, t| {
                stages.push((s.name(), d, t));
                dreamuv::unwrap::Control::Continue
            })
            .unwrap();
        assert!(stages
            .iter()
            .any(|(s, d, t)| *s == "flatten" && d == t && *t > 0));
        assert_eq!(out.charts.len(), 10);
        let (name, classical) = (method.name(), method.classical_substitute().name());
        // charts under the gate get the classical method of the same family; the fixture has some
        assert!(out.charts.iter().any(|c| c.faces == 3));
        for c in &out.charts {
            assert_eq!(
                c.method,
                if c.faces < min {
                    classical.as_str()
                } else if c.faces >= 3 {
                    name.as_str()
                } else {
                    c.method.as_str()
                },
                "chart {} ({} faces, gate {min}): {:?}",
                c.id,
                c.faces,
                c.fallback
            );
            if let Some(v) = &c.validity {
                assert!(
                    v.after.is_valid(),
                    "chart {} invalid after finalize: {:?}",
                    c.id,
                    v
                );
            }
        }
        for p in out
            .layout
            .faces
            .iter()
            .flatten()
            .map(|&i| out.layout.uv[i as usize])
        {
            assert!(p.x >= 0.0 && p.y >= 0.0 && p.x <= 1.0 && p.y <= 1.0);
        }
        let again = dreamuv::unwrap::unwrap_mesh_with(
            &asset.mesh,
            &opts,
            Some(&net),
            &mut dreamuv::unwrap::no_progress,
        )
        .unwrap();
        assert_eq!(out.layout, again.layout, "deterministic for a seed");
    }
    // a mesh of two-triangle charts only: no chart reaches the model, and the flatten stage counts charts
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/acacia_bush_small_1.glb");
    let asset = dreamuv::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
    let opts = dreamuv::UnwrapOptions {
        method: dreamuv::Method::MODEL_RECTIFY,
        ..Default::default()
    };
    let mut flatten = Vec::new();
    let out = dreamuv::unwrap::unwrap_mesh_with(&asset.mesh, &opts, Some(&net), &mut |s, d, t| {
        if s.name() == "flatten" {
            flatten.push((d, t));
        }
        dreamuv::unwrap::Control::Continue
    })
    .unwrap();
    assert!(out
        .charts
        .iter()
        .all(|c| c.faces < gate && c.method == "lscm+rectify"));
    assert_eq!(flatten.last(), Some(&(out.charts.len(), out.charts.len())));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_straight_prior_starts_at_the_straightened_layout_and_every_sample_keeps_its_runs() {
    let cfg = TrainConfig {
        model: Config {
            prior: Prior::Straight,
            ..tiny()
        },
        steps: 10,
        mitl_steps: 0,
        warmup: 5,
        ..Default::default()
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/han_bixie.glb");
    let asset = dreamuv::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
    let layout = asset.mesh.uv_layout(0).unwrap();
    let all: Vec<charts::Chart> = charts::from_layout(&asset.mesh, &layout, Connectivity::Edge)
        .into_iter()
        .filter(|c| c.len() >= 4 && c.is_flattenable())
        .collect();
    let graphs: Vec<ChartGraph> = all
        .iter()
        .map(|c| cfg.model.encode(&c.patch().unwrap()).unwrap())
        .collect();
    // the prior is the straightened layout: each run's vertices share one coordinate exactly
    let shared = |uv: &[[f32; 2]], g: &ChartGraph| {
        g.runs.iter().all(|r| {
            let c = 1 - r.axis;
            r.vertices
                .iter()
                .all(|&v| uv[v as usize][c] == uv[r.vertices[0] as usize][c])
        })
    };
    let with_runs: Vec<usize> = (0..graphs.len())
        .filter(|&i| !graphs[i].runs.is_empty())
        .collect();
    assert!(
        with_runs.len() >= 3,
        "{} charts straightened",
        with_runs.len()
    );
    for &i in &with_runs {
        assert!(shared(&graphs[i].prior, &graphs[i]), "chart {}", all[i].id);
        assert!(graphs[i].runs.iter().all(|r| r.vertices.len() >= 2));
    }
    // a noisy layout gets its runs back on their lines, and nothing else moves
    for &i in &with_runs {
        let g = &graphs[i];
        let noisy: Vec<[f32; 2]> = g
            .prior
            .iter()
            .enumerate()
            .map(|(v, p)| {
                [
                    p[0] + 0.01 * ((v * 7 % 5) as f32 - 2.0),
                    p[1] + 0.01 * ((v * 3 % 7) as f32 - 3.0),
                ]
            })
            .collect();
        assert!(
            !shared(&noisy, g),
            "chart {}: the noise left the runs straight",
            all[i].id
        );
        let mut kept = noisy.clone();
        g.keep_runs(&mut kept);
        assert!(shared(&kept, g), "chart {}", all[i].id);
        let on_runs: std::collections::HashSet<u32> = g
            .runs
            .iter()
            .flat_map(|r| r.vertices.iter().copied())
            .collect();
        for v in 0..g.n {
            if !on_runs.contains(&(v as u32)) {
                assert_eq!(kept[v], noisy[v]);
            }
        }
    }
    // the LSCM prior of the same chart has no runs
    let lscm = features::encode(&all[with_runs[0]].patch().unwrap(), cfg.model.k).unwrap();
    assert!(lscm.runs.is_empty() && lscm.prior != graphs[with_runs[0]].prior);
    // noisy samples of a briefly trained model: the runs are put back on their lines
    let train: Vec<TrainChart> = fixture_charts("han_bixie.glb", &cfg.model);
    let (mut tr, dir) = trainer(cfg, "straight");
    let mut rng = Rng::new(2);
    let refs: Vec<&TrainChart> = train.iter().collect();
    for _ in 0..10 {
        tr.train_step(&refs, &mut rng).unwrap();
    }
    let net = Model::from_safetensors(&tr.export_weights(&HashMap::new()).unwrap(), None).unwrap();
    assert_eq!(net.config().prior, Prior::Straight);
    let chosen: Vec<&charts::Chart> = with_runs.iter().map(|&i| &all[i]).collect();
    let out = dreamuv::unwrap::flatten_charts_model(
        &net,
        &chosen,
        dreamuv::Method::MODEL,
        &Default::default(),
        &SampleOptions {
            temperature: Some(0.02),
            ..Default::default()
        },
        1,
        &mut |_, _| dreamuv::unwrap::Control::Continue,
    )
    .unwrap();
    // whether a chart kept a sample or fell back to its prior, its runs are straight
    for (&i, r) in with_runs.iter().zip(out) {
        let (uv, _) = r.unwrap();
        let uv: Vec<[f32; 2]> = uv.iter().map(|p| p.to_array()).collect();
        assert!(
            shared(&uv, &graphs[i]),
            "chart {}: a run left its line",
            all[i].id
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// The shipped weights (trained, so every layer matters) and several real charts for one batch.
/// The shipped weights as the fused path reads them and as the candle network, with real charts.
fn shipped_model_and_charts() -> (Model, FlowNet, Vec<TrainChart>) {
    let bytes =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/default.safetensors"))
            .unwrap();
    let model = Model::from_safetensors(&bytes, None).unwrap();
    let net = FlowNet::from_safetensors(&bytes, None).unwrap();
    assert_eq!(&net.cfg, model.config());
    let mut charts = fixture_charts("helmet__hele_corinthian_b.glb", model.config());
    charts.extend(fixture_charts("tool_axe.glb", model.config()));
    assert!(charts.len() >= 3);
    (model, net, charts)
}

/// Largest |a - b| and largest |b| over two flat arrays.
fn max_diff_and_scale(a: &[f32], b: &[f32]) -> (f32, f32) {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().map(|v| v.abs()).fold(0f32, f32::max);
    let err = a
        .iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    (err, scale)
}

#[test]
fn the_fused_inference_path_computes_the_candle_model() {
    let (model, net, charts) = shipped_model_and_charts();
    let cfg = model.config().clone();
    let graphs: Vec<&ChartGraph> = charts.iter().map(|c| &c.graph).collect();
    let dev = Device::Cpu;
    let g = GraphBatch::new(&graphs, &cfg, &dev).unwrap();
    let data = learned::BatchData::new(&graphs, &cfg).unwrap();
    let fused = model.fused();
    let mut rng = Rng::new(4);
    let x: Vec<f32> = learned::start(&graphs, cfg.prior, cfg.noise_std, &mut rng).concat();
    let t: Vec<f32> = (0..graphs.len()).map(|i| (i as f32 * 0.37) % 1.0).collect();
    let want = net
        .forward(
            &g,
            &Tensor::from_vec(x.clone(), (g.n, 2), &dev).unwrap(),
            &Tensor::from_vec(t.clone(), graphs.len(), &dev).unwrap(),
        )
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    let got = fused
        .velocity(&fused.embed(&data).unwrap(), &data, &x, &t)
        .unwrap();
    let (err, scale) = max_diff_and_scale(&got, &want);
    assert!(scale > 1e-3, "the velocity is not trivially zero ({scale})");
    assert!(
        err <= 1e-4 * scale.max(1.0),
        "fused vs candle: max |diff| {err} (scale {scale})"
    );
    // the weights read straight from the file are the candle network's, bit for bit
    let copied = Fused::new(&net).unwrap();
    let from_net = copied
        .velocity(&copied.embed(&data).unwrap(), &data, &x, &t)
        .unwrap();
    assert_eq!(
        from_net, got,
        "Fused::from_safetensors and Fused::new(FlowNet) differ"
    );
    // the candle graph through the trait gives the same velocity as its own forward pass
    let through_trait = net
        .velocity(&VelocityField::embed(&net, &data).unwrap(), &data, &x, &t)
        .unwrap();
    assert_eq!(through_trait, want);
}

#[test]
fn sampling_through_the_candle_graph_and_the_fused_path_agree() {
    let (model, net, charts) = shipped_model_and_charts();
    let graphs: Vec<&ChartGraph> = charts.iter().map(|c| &c.graph).collect();
    for temperature in [None, Some(1.0)] {
        let opts = SampleOptions {
            steps: 4,
            seed: 3,
            temperature,
        };
        let mut steps_seen = 0;
        let candle = learned::sample(&net, &graphs, &opts, &mut |s, _| steps_seen = s).unwrap();
        assert_eq!(steps_seen, 4);
        let fused = learned::sample(model.fused(), &graphs, &opts, &mut |_, _| {}).unwrap();
        let via_model = model.sample(&graphs, &opts, &mut |_, _| {}).unwrap();
        assert_eq!(fused, via_model, "Model::sample is the fused path");
        assert_eq!(candle.len(), graphs.len());
        for (i, g) in graphs.iter().enumerate() {
            assert_eq!(candle[i].len(), g.n);
            let (err, scale) = max_diff_and_scale(&fused[i].concat(), &candle[i].concat());
            assert!(scale > 1e-2, "chart {i}: the layout is not trivially zero");
            assert!(
                err <= 1e-4 * scale.max(1.0),
                "chart {i} ({temperature:?}): fused vs candle sample, max |diff| {err} (scale {scale})"
            );
        }
    }
}

/// One unwrap's charts and sampling batches run on rayon's pool (`dreamuv::par`): the layout, the reports
/// and the warnings are the same on one thread and on several, for the default method with the shipped
/// weights on the 10k-vertex temple (several sampling batches), on its own seams and on new ones.
#[test]
fn an_unwrap_is_the_same_on_one_thread_and_on_several() {
    let bytes =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/default.safetensors"))
            .unwrap();
    let model = Model::from_safetensors(&bytes, None).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/bench/rome_vesta.glb");
    let asset = dreamuv::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
    for reseam in [false, true] {
        let opts = dreamuv::UnwrapOptions {
            method: dreamuv::Method::MODEL_RECTIFY,
            reseam,
            ..Default::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                assert_eq!(dreamuv::par::threads(), threads);
                let mut flatten_reports = 0;
                let out = dreamuv::unwrap::unwrap_mesh_with(
                    &asset.mesh,
                    &opts,
                    Some(&model),
                    &mut |s, _, _| {
                        flatten_reports += usize::from(s == dreamuv::unwrap::Stage::Flatten);
                        dreamuv::unwrap::Control::Continue
                    },
                )
                .unwrap();
                (out, flatten_reports)
            })
        };
        let ((one, reports_one), (three, reports_three)) = (run(1), run(3));
        assert!(one.charts.len() > 100, "{} charts", one.charts.len());
        assert_eq!(
            one.layout.uv, three.layout.uv,
            "reseam {reseam}: the layouts differ"
        );
        assert_eq!(one.charts, three.charts);
        assert_eq!(one.warnings, three.warnings);
        assert!(
            reports_one >= 2 && reports_three >= 2,
            "{reports_one} and {reports_three} flatten reports"
        );
    }
}
