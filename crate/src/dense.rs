//! Dense layers on plain row-major `f32` slices: the matrix product both forward-only inference paths (the
//! flow model's [`crate::learned::Fused`] and the seam model's [`crate::seams::SeamNet`]) run on. With the
//! `learned` feature it goes through `gemm` (the kernels candle uses: AVX2/FMA natively, simd128 in wasm);
//! without it, a plain loop over the transposed weights that the compiler vectorises.

/// The tensor `name` of a safetensors file as `f32` (stored as f16 or f32), checked to have `shape` and only
/// finite values: how every forward-only path reads its weights. The error says what is wrong with `name`.
pub(crate) fn read_tensor(
    st: &safetensors::SafeTensors,
    name: &str,
    shape: &[usize],
) -> std::result::Result<Vec<f32>, String> {
    let t = st.tensor(name).map_err(|e| format!("{name}: {e}"))?;
    if t.shape() != shape {
        return Err(format!("{name} has shape {:?}, not {shape:?}", t.shape()));
    }
    let d = t.data();
    let v: Vec<f32> = match t.dtype() {
        safetensors::Dtype::F16 => d
            .chunks_exact(2)
            .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
            .collect(),
        safetensors::Dtype::F32 => d
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        other => return Err(format!("{name} is {other:?}")),
    };
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{name} holds a non-finite value"));
    }
    Ok(v)
}

/// One linear layer, `y = x Wᵀ + b`, `W` as the training side stores it (`[out, in]`, row-major).
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    /// `[out, in]` with gemm, `[in, out]` (transposed) for the loop.
    w: Vec<f32>,
    b: Option<Vec<f32>>,
    pub(crate) inp: usize,
    pub(crate) out: usize,
}

impl Dense {
    /// From `W` (`[out, in]`, row-major) and an optional bias (`[out]`).
    pub(crate) fn new(w: Vec<f32>, b: Option<Vec<f32>>, inp: usize, out: usize) -> Dense {
        debug_assert_eq!(w.len(), inp * out);
        #[cfg(not(feature = "learned"))]
        let w = {
            let mut t = vec![0f32; inp * out];
            for o in 0..out {
                for i in 0..inp {
                    t[i * out + o] = w[o * inp + i];
                }
            }
            t
        };
        Dense { w, b, inp, out }
    }

    /// `x`: `[rows, inp]` → `[rows, out]`.
    pub(crate) fn apply(&self, x: &[f32], rows: usize) -> Vec<f32> {
        debug_assert_eq!(x.len(), rows * self.inp);
        let mut y = vec![0f32; rows * self.out];
        if rows > 0 && self.inp > 0 && self.out > 0 {
            self.product(x, rows, &mut y);
        }
        if let Some(b) = &self.b {
            for row in y.chunks_exact_mut(self.out.max(1)) {
                row.iter_mut().zip(b).for_each(|(v, b)| *v += b);
            }
        }
        y
    }

    #[cfg(feature = "learned")]
    fn product(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        // SAFETY: the pointers cover `rows × inp` (x), `out × inp` (w) and `rows × out` (y) elements, and
        // the strides below index inside them: x and y row-major, w read as its transpose.
        unsafe {
            gemm::gemm(
                rows,
                self.out,
                self.inp,
                y.as_mut_ptr(),
                1,
                self.out as isize,
                false,
                x.as_ptr(),
                1,
                self.inp as isize,
                self.w.as_ptr(),
                self.inp as isize,
                1,
                0.0,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
        }
    }

    #[cfg(not(feature = "learned"))]
    fn product(&self, x: &[f32], _rows: usize, y: &mut [f32]) {
        for (xr, yr) in x.chunks_exact(self.inp).zip(y.chunks_exact_mut(self.out)) {
            for (&xi, w) in xr.iter().zip(self.w.chunks_exact(self.out)) {
                if xi != 0.0 {
                    yr.iter_mut().zip(w).for_each(|(y, w)| *y += xi * w);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Dense;

    #[test]
    fn a_dense_layer_is_x_times_w_transposed_plus_b() {
        // W = [[1, 2, 3], [4, 5, 6]] (2 out, 3 in), b = [10, 20]
        let d = Dense::new(vec![1., 2., 3., 4., 5., 6.], Some(vec![10., 20.]), 3, 2);
        let y = d.apply(&[1., 0., -1., 2., 1., 0.], 2);
        assert_eq!(y, vec![10. - 2., 20. - 2., 10. + 4., 20. + 13.]);
        // no rows, no bias
        assert!(Dense::new(vec![0.; 6], None, 3, 2).apply(&[], 0).is_empty());
    }
}
