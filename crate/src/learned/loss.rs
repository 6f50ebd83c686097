//! The training losses (native only): the boundary-weighted flow-matching loss (paper eq. 6) and the
//! Model-in-the-Loop loss (eqs. 7-9), on the candle graph ([`FlowNet`]) so they carry gradients.
//!
//! Conventions as in [`super::sampler`]: a layout `x` is `[n, 2]` in chart-normalised units; the OT path is
//! `x_t = (1 - t) x_0 + t x_1` with target velocity `x_1 - x_0`; `t` is one time per chart.
//!
//! | item | what |
//! |---|---|
//! | [`LossWeights`] | boundary and interior vertex weights |
//! | [`vertex_weights`] | the `[n]` weight tensor of a batch |
//! | [`weighted_mse`] | the normalised weighted squared error |
//! | [`flow_matching`] | stage 1: regress `v_θ(x_t, t)` onto `x_1 - x_0` |
//! | [`model_in_the_loop`] | stage 2: an EMA step, then the active model predicts to `t = 1` |

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::features::ChartGraph;
use super::net::{FlowNet, GraphBatch};

/// Boundary weights of the loss (paper: `w_b = 1.0`, `w_* = 0.1`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossWeights {
    /// Weight of boundary vertices.
    pub boundary: f32,
    /// Weight of interior vertices.
    pub interior: f32,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            boundary: 1.0,
            interior: 0.1,
        }
    }
}

/// Per-vertex weights `[n]` from the charts' boundary flags.
pub fn vertex_weights(
    graphs: &[&ChartGraph],
    w: LossWeights,
    dev: &Device,
) -> candle_core::Result<Tensor> {
    let v: Vec<f32> = graphs
        .iter()
        .flat_map(|g| {
            g.boundary
                .iter()
                .map(move |&b| if b > 0.5 { w.boundary } else { w.interior })
        })
        .collect();
    let n = v.len();
    Tensor::from_vec(v, n, dev)
}

/// `Σ_i w_i |a_i - b_i|² / Σ_i w_i` (a normalised form of eq. 6's sum, so the scale does not depend on the
/// batch size).
pub fn weighted_mse(a: &Tensor, b: &Tensor, w: &Tensor) -> candle_core::Result<Tensor> {
    let err = a.sub(b)?.sqr()?.sum(1)?;
    err.mul(w)?.sum_all()?.broadcast_div(&w.sum_all()?)
}

fn lerp(g: &GraphBatch, x0: &Tensor, x1: &Tensor, t: &Tensor) -> candle_core::Result<Tensor> {
    let tv = t.index_select(&g.chart, 0)?.unsqueeze(1)?;
    x0.broadcast_mul(&(tv.ones_like()? - &tv)?)?
        .add(&x1.broadcast_mul(&tv)?)
}

/// Boundary-weighted flow matching (eq. 6): regress `v_θ(x_t, t)` onto `x_1 - x_0`.
pub fn flow_matching(
    model: &FlowNet,
    g: &GraphBatch,
    x0: &Tensor,
    x1: &Tensor,
    t: &Tensor,
    w: &Tensor,
) -> candle_core::Result<Tensor> {
    let xt = lerp(g, x0, x1, t)?;
    let v = model.forward(g, &xt, t)?;
    weighted_mse(&v, &x1.sub(x0)?, w)
}

/// Model-in-the-Loop (eqs. 7-9): the EMA model steps from `t1` to `t2` (no gradient), the active model
/// predicts to `t = 1` from there, and the boundary-weighted loss compares with `x_1`.
#[allow(clippy::too_many_arguments)]
pub fn model_in_the_loop(
    active: &FlowNet,
    ema: &FlowNet,
    g: &GraphBatch,
    x0: &Tensor,
    x1: &Tensor,
    t1: &Tensor,
    t2: &Tensor,
    w: &Tensor,
) -> candle_core::Result<Tensor> {
    let xt1 = lerp(g, x0, x1, t1)?;
    let dt = t2.sub(t1)?.index_select(&g.chart, 0)?.unsqueeze(1)?;
    let v_ema = ema.forward(g, &xt1, t1)?.detach();
    let xt2 = xt1.add(&v_ema.broadcast_mul(&dt)?)?.detach();
    let rest = (t2.ones_like()? - t2)?
        .index_select(&g.chart, 0)?
        .unsqueeze(1)?;
    let x1_hat = xt2.add(&active.forward(g, &xt2, t2)?.broadcast_mul(&rest)?)?;
    weighted_mse(&x1_hat, x1, w)
}
