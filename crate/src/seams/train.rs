//! Training the seam model (native, `train` feature): a dataset split → one [`SeamSample`] per mesh (its
//! [`EdgeGraph`], features, and the artist's seams as labels) → the candle twin of [`SeamNet`] trained with a
//! weighted binary cross-entropy and AdamW → f16 safetensors that [`SeamNet::from_safetensors`] reads.
//!
//! Labels are the seams of UV set 0 on the welded mesh (`docs/METRICS.md`). Every mesh weighs the same in the
//! loss whatever its size (its edges share a weight of 1), and seam edges are weighted up by the ratio of
//! non-seams to seams, so the model ranks edges the way the per-mesh F1 judges them. Selection: after each
//! epoch the weights are read back as a [`SeamNet`] (the inference path that ships) and scored on the
//! validation split: the median over meshes of the per-edge seam F1 at the best of a few thresholds. The best
//! epoch's weights are kept.
//!
//! | item | what |
//! |---|---|
//! | [`load_split`] | manifest split → samples (on threads) |
//! | [`TrainOptions`] | width, rounds, epochs, learning rate, batch size, seed |
//! | [`train`] | the training run, with a log line per epoch |
//! | [`edge_f1`], [`seam_scores`] | per-mesh precision, recall and F1 (and islands ratio) against the labels |
//! | [`load_split_meshes`] | [`load_split`] with the meshes kept (for scoring an executor) |

use std::collections::HashMap;
use std::path::Path;

use crate::gnn::train::{GraphRef, GraphSample, Selection};

use super::graph::{EdgeGraph, FEATURES};
use super::net::SeamNet;
use crate::{Error, Result};

/// One mesh's edges, features and labels.
#[derive(Debug, Clone)]
pub struct SeamSample {
    /// The file (relative to the dataset).
    pub name: String,
    /// The edge graph over all faces.
    pub graph: EdgeGraph,
    /// `[edges, FEATURES]`.
    pub features: Vec<f32>,
    /// The artist's seams, per edge (`None`: not interior).
    pub labels: Vec<Option<bool>>,
}

impl SeamSample {
    /// The sample of one mesh with UV set 0 (the artist's layout).
    pub fn of_mesh(name: String, mesh: &crate::Mesh) -> Result<SeamSample> {
        let layout = mesh.uv_layout(0)?;
        let all: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let graph = EdgeGraph::new(mesh, &all);
        let features = graph.features(mesh);
        let labels = graph.labels(mesh, &layout);
        Ok(SeamSample {
            name,
            graph,
            features,
            labels,
        })
    }
}

/// The manifest rows of `split` as samples (meshes that fail to load or have no UVs are left out and
/// counted in the second value).
pub fn load_split(dataset: &Path, split: &str, threads: usize) -> Result<(Vec<SeamSample>, usize)> {
    let (kept, failed) = load(dataset, split, threads, |f, m| SeamSample::of_mesh(f, &m))?;
    Ok((kept, failed))
}

/// [`load_split`] keeping each sample's mesh too (what scoring an executor needs).
pub fn load_split_meshes(
    dataset: &Path,
    split: &str,
    threads: usize,
) -> Result<(Vec<(SeamSample, crate::Mesh)>, usize)> {
    load(dataset, split, threads, |f, m| {
        Ok((SeamSample::of_mesh(f, &m)?, m))
    })
}

/// Every file of `split`, read and turned into `make(name, mesh)` on threads; the failures counted.
fn load<R: Send>(
    dataset: &Path,
    split: &str,
    threads: usize,
    make: impl Fn(String, crate::Mesh) -> Result<R> + Sync,
) -> Result<(Vec<R>, usize)> {
    let files = crate::learned::train::split_files(dataset, split)?;
    let parts = crate::learned::train::par_map(&files, threads, |f| {
        std::fs::read(dataset.join(f))
            .map_err(Error::from)
            .and_then(|b| crate::io::load(&b, &Default::default()))
            .and_then(|a| make(f.clone(), a.mesh))
    })?;
    let failed = parts.iter().filter(|p| p.is_err()).count();
    Ok((parts.into_iter().filter_map(|p| p.ok()).collect(), failed))
}

pub use crate::gnn::train::{TrainOptions, Trained};

impl GraphSample for SeamSample {
    fn graph(&self) -> GraphRef<'_> {
        GraphRef {
            x: &self.features,
            nbrs: &self.graph.nbrs,
            groups: &[],
            labels: &self.labels,
        }
    }
}

/// Per-mesh scores of thresholded seam probabilities against the labels (`docs/METRICS.md`: an empty set
/// counts 1 for its ratio): (precision, recall, F1).
pub fn edge_f1(prob: &[f32], labels: &[Option<bool>], threshold: f32) -> (f64, f64, f64) {
    let (mut tp, mut pred, mut art) = (0usize, 0usize, 0usize);
    for (p, l) in prob.iter().zip(labels) {
        let Some(l) = l else { continue };
        let cut = *p >= threshold;
        tp += (cut && *l) as usize;
        pred += cut as usize;
        art += *l as usize;
    }
    crate::metrics::precision_recall_f1(tp, pred, art)
}

/// Per edge of `graph`, whether `cut` makes it a seam (its faces in different charts, or a cut inside one).
pub fn cut_seams(graph: &EdgeGraph, cut: &super::Cut) -> Vec<bool> {
    let chart: HashMap<u32, usize> = cut
        .charts
        .iter()
        .enumerate()
        .flat_map(|(c, m)| m.iter().map(move |&f| (f, c)))
        .collect();
    let slits: std::collections::HashSet<[u32; 2]> = cut.slits.iter().copied().collect();
    (0..graph.len())
        .map(|e| {
            let [f, g] = graph.edge_faces[e];
            graph.interior[e]
                && (slits.contains(&graph.edges[e])
                    || chart.get(&graph.faces[f as usize]) != chart.get(&graph.faces[g as usize]))
        })
        .collect()
}

/// Islands of a seam set: faces connected across interior edges that are not seams.
pub fn islands(graph: &EdgeGraph, seam: &[bool]) -> usize {
    let mut uf = crate::mesh::UnionFind::new(graph.faces.len());
    for e in 0..graph.len() {
        if graph.interior[e] && !seam[e] {
            let [f, g] = graph.edge_faces[e];
            uf.union(f, g);
        }
    }
    (0..graph.faces.len() as u32)
        .filter(|&f| uf.find(f) == f)
        .count()
}

/// One mesh's scores of a seam set against the artist's: (precision, recall, F1, islands / artist islands).
pub fn seam_scores(graph: &EdgeGraph, seam: &[bool], labels: &[Option<bool>]) -> [f64; 4] {
    let (mut tp, mut pred, mut art) = (0, 0, 0);
    let artist: Vec<bool> = labels.iter().map(|l| *l == Some(true)).collect();
    for e in 0..graph.len() {
        if labels[e].is_some() {
            tp += (seam[e] && artist[e]) as usize;
            pred += seam[e] as usize;
            art += artist[e] as usize;
        }
    }
    let (p, r, f) = crate::metrics::precision_recall_f1(tp, pred, art);
    [
        p,
        r,
        f,
        islands(graph, seam) as f64 / islands(graph, &artist).max(1) as f64,
    ]
}

/// Thresholds tried on val.
pub const THRESHOLDS: [f32; 13] = [
    0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95,
];

/// The median per-mesh F1 of `net` on `samples` at each of [`THRESHOLDS`].
pub fn validate(net: &SeamNet, samples: &[SeamSample]) -> Vec<(f32, f64)> {
    let probs: Vec<Vec<f32>> = samples
        .iter()
        .map(|s| net.probabilities(&s.graph, &s.features))
        .collect();
    THRESHOLDS
        .iter()
        .map(|&t| {
            let f: Vec<f64> = samples
                .iter()
                .zip(&probs)
                .map(|(s, p)| edge_f1(p, &s.labels, t).2)
                .collect();
            (t, crate::metrics::median(&f))
        })
        .collect()
}

/// Train on `train`, select on `val` (the median per-mesh F1 at the best of [`THRESHOLDS`], through the
/// shipped f16 inference path); `log` receives each epoch's line, `on_best` the weights of each new best epoch
/// (to keep on disk as a checkpoint); `meta` goes into the weight file (with the config).
pub fn train(
    train: &[SeamSample],
    val: &[SeamSample],
    opts: &TrainOptions,
    meta: &HashMap<String, String>,
    log: &mut dyn FnMut(&str),
    on_best: &mut dyn FnMut(&[u8]),
) -> Result<Trained> {
    if val.is_empty() {
        return Err(Error::InvalidOption {
            name: "data",
            reason: "seam training needs train and val meshes".into(),
        });
    }
    let score = |bytes: &[u8]| {
        Ok(crate::gnn::train::best_threshold(&validate(
            &SeamNet::from_safetensors(bytes)?,
            val,
        )))
    };
    let select = Selection {
        config_key: super::net::CONFIG_KEY,
        score_name: "val_f1_median",
        score: &score,
    };
    crate::gnn::train::train(train, FEATURES, opts, &select, meta, log, on_best)
}

#[cfg(test)]
mod tests {
    use super::super::net::SeamConfig;
    use super::*;
    use crate::gnn::train::{batch, export, Net};
    use candle_core::{DType, Device};
    use candle_nn::{VarBuilder, VarMap};

    #[test]
    fn the_candle_twin_and_the_shipped_inference_agree() {
        // a small real-ish mesh: a 6 x 6 grid folded along a crease
        let mut p = Vec::new();
        for j in 0..6 {
            for i in 0..6 {
                let x = i as f32;
                p.push(glam::Vec3::new(
                    x,
                    j as f32,
                    if i > 2 { (x - 2.0) * 0.8 } else { 0.0 },
                ));
            }
        }
        let mut t = Vec::new();
        for j in 0..5u32 {
            for i in 0..5u32 {
                let v = j * 6 + i;
                t.push([v, v + 1, v + 7]);
                t.push([v, v + 7, v + 6]);
            }
        }
        let uv: Vec<glam::Vec2> = p.iter().map(|q| glam::Vec2::new(q.x, q.y)).collect();
        let mesh = crate::Mesh::from_triangles(&p, &t, Some(&uv)).unwrap();
        let s = SeamSample::of_mesh("grid".into(), &mesh).unwrap();
        let dev = Device::Cpu;
        let varmap = VarMap::new();
        let net = Net::new(
            VarBuilder::from_varmap(&varmap, DType::F32, &dev),
            FEATURES,
            8,
            2,
        )
        .unwrap();
        let mean = vec![0.1f32; FEATURES];
        let std = vec![0.9f32; FEATURES];
        let b = batch(&[s.graph()], &mean, &std, 1.0, &dev).unwrap();
        let logits = net.forward(&b).unwrap().to_vec1::<f32>().unwrap();
        let cfg = SeamConfig {
            hidden: 8,
            rounds: 2,
            threshold: 0.5,
        };
        let meta = HashMap::from([(
            super::super::net::CONFIG_KEY.to_string(),
            serde_json::to_string(&cfg).unwrap(),
        )]);
        let fused = SeamNet::from_safetensors(&export(&varmap, &mean, &std, &meta, false).unwrap())
            .unwrap();
        let p = fused.probabilities(&s.graph, &s.features);
        let mut checked = 0;
        for e in 0..s.graph.len() {
            if s.graph.interior[e] {
                let q = 1.0 / (1.0 + (-logits[e]).exp());
                assert!((p[e] - q).abs() < 1e-4, "edge {e}: {} vs {q}", p[e]);
                checked += 1;
            }
        }
        assert!(checked > 50);
        // and f16 weights stay within f16 rounding
        let f16 =
            SeamNet::from_safetensors(&export(&varmap, &mean, &std, &meta, true).unwrap()).unwrap();
        let q = f16.probabilities(&s.graph, &s.features);
        assert!(p.iter().zip(&q).all(|(a, b)| (a - b).abs() < 2e-2));
    }

    #[test]
    fn f1_counts_an_empty_set_as_one() {
        let labels = [Some(true), Some(false), None, Some(false)];
        assert_eq!(
            edge_f1(&[0.9, 0.1, 0.9, 0.2], &labels, 0.5),
            (1.0, 1.0, 1.0)
        );
        let (p, r, f) = edge_f1(&[0.9, 0.9, 0.0, 0.9], &labels, 0.5);
        assert_eq!((p, r), (1.0 / 3.0, 1.0));
        assert!((f - 0.5).abs() < 1e-12);
        assert_eq!(edge_f1(&[0.1; 4], &[Some(false); 4], 0.5).2, 1.0);
    }
}
