//! Dense layers on plain row-major `f32` slices: the matrix product both forward-only inference paths (the
//! flow model's [`crate::learned::Fused`] and the edge networks of [`crate::gnn`]: the seam and boundary
//! models) run on. Natively with the `learned` feature it goes through `gemm` (the kernels candle uses:
//! AVX2/FMA), but for the edge networks' products of few rows; in wasm, and natively without `learned`,
//! through [`blocked`], a register-blocked kernel over the weights in panels of eight outputs (simd128 in
//! wasm: four rows by eight outputs held in eight vector registers, each panel read front to back with no
//! bounds check), a few kilobytes of the browser engine where `gemm` weighs a hundred.

/// The tensor `name` of a safetensors file as `f32` (stored as f16, f32, or int8 with a scale per row),
/// checked to have `shape` and only finite values: how every forward-only path reads its weights. An int8
/// matrix `[rows, cols]` comes with the tensor `{name}.scale` (`[rows]`, f16 or f32): element `(r, c)` is
/// `q[r][c] × scale[r]` ([`quantize_safetensors`] writes them). The error says what is wrong with `name`.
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
        safetensors::Dtype::I8 if shape.len() == 2 => {
            let scale = read_tensor(st, &format!("{name}.scale"), &shape[..1])?;
            d.chunks_exact(shape[1].max(1))
                .zip(&scale)
                .flat_map(|(row, &s)| row.iter().map(move |&q| q as i8 as f32 * s))
                .collect()
        }
        other => return Err(format!("{name} is {other:?}")),
    };
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{name} holds a non-finite value"));
    }
    Ok(v)
}

/// The weights `bytes` (safetensors) with every matrix (a rank-2 tensor named `*.weight`) stored as int8
/// with one f32 scale per row (`{name}.scale`: the row's largest magnitude / 127, each element rounded to the
/// nearest step), the other tensors and the metadata as they were, plus the entries of `meta`: half the
/// size of f16 weights, what the built-in models ship as. [`read_tensor`] reads them back.
pub(crate) fn quantize_safetensors(
    bytes: &[u8],
    meta: &std::collections::HashMap<String, String>,
) -> std::result::Result<Vec<u8>, String> {
    use safetensors::tensor::TensorView;
    use safetensors::Dtype;
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| e.to_string())?;
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| e.to_string())?;
    let mut metadata = header.metadata().clone().unwrap_or_default();
    metadata.extend(meta.iter().map(|(k, v)| (k.clone(), v.clone())));
    let mut names: Vec<String> = st.names().into_iter().map(str::to_string).collect();
    names.sort_unstable();
    // (name, dtype, shape, bytes)
    let mut out: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    for name in names {
        let t = st.tensor(&name).map_err(|e| format!("{name}: {e}"))?;
        let shape = t.shape().to_vec();
        if shape.len() != 2 || !name.ends_with(".weight") || t.dtype() == Dtype::I8 {
            out.push((name, t.dtype(), shape, t.data().to_vec()));
            continue;
        }
        let w = read_tensor(&st, &name, &shape)?;
        let (mut q, mut scale) = (
            Vec::with_capacity(w.len()),
            Vec::with_capacity(shape[0] * 4),
        );
        for row in w.chunks_exact(shape[1].max(1)) {
            let s = row.iter().fold(0f32, |m, v| m.max(v.abs())) / 127.0;
            let s = if s > 0.0 { s } else { 1.0 };
            q.extend(
                row.iter()
                    .map(|v| (v / s).round().clamp(-127.0, 127.0) as i8 as u8),
            );
            scale.extend_from_slice(&s.to_le_bytes());
        }
        out.push((format!("{name}.scale"), Dtype::F32, vec![shape[0]], scale));
        out.push((name, Dtype::I8, shape, q));
    }
    let views: Vec<(String, TensorView<'_>)> = out
        .iter()
        .map(|(n, dt, shape, data)| {
            TensorView::new(*dt, shape.clone(), data)
                .map(|v| (n.clone(), v))
                .map_err(|e| format!("{n}: {e}"))
        })
        .collect::<std::result::Result<_, String>>()?;
    safetensors::serialize(views, Some(metadata)).map_err(|e| e.to_string())
}

/// `max(x, 0)`, 0 for NaN (as `f32::max`): a compare and a select, where `f32::max` is a call to `fmaxf`
/// in wasm (its NaN rule is not wasm's `f32.max`).
#[inline(always)]
pub(crate) fn relu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// The larger of `a` and `b`, `a` when `b` is NaN (as `f32::max` for a non-NaN `a`), inlined as [`relu`].
#[inline(always)]
pub(crate) fn max(a: f32, b: f32) -> f32 {
    if b > a {
        b
    } else {
        a
    }
}

/// With gemm, small products ([`Dense::apply_into`]) of fewer rows than this go through [`blocked`], where
/// gemm's packing and dispatch cost more than the product (the boundary model on a small chart).
#[cfg(all(feature = "learned", not(target_arch = "wasm32")))]
const GEMM_MIN_ROWS: usize = 32;

/// One linear layer, `y = x Wᵀ + b`, `W` as the training side stores it (`[out, in]`, row-major).
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    /// `[out, in]` with gemm, panels ([`kernel::panels`]) for [`blocked`].
    w: Vec<f32>,
    /// With gemm, the panels too, for small products ([`GEMM_MIN_ROWS`]).
    #[cfg(all(feature = "learned", not(target_arch = "wasm32")))]
    panels: Vec<f32>,
    b: Option<Vec<f32>>,
    pub(crate) inp: usize,
    pub(crate) out: usize,
}

impl Dense {
    /// From `W` (`[out, in]`, row-major) and an optional bias (`[out]`).
    pub(crate) fn new(w: Vec<f32>, b: Option<Vec<f32>>, inp: usize, out: usize) -> Dense {
        debug_assert_eq!(w.len(), inp * out);
        #[cfg(not(all(feature = "learned", not(target_arch = "wasm32"))))]
        let w = kernel::panels(&w, inp, out);
        Dense {
            #[cfg(all(feature = "learned", not(target_arch = "wasm32")))]
            panels: kernel::panels(&w, inp, out),
            w,
            b,
            inp,
            out,
        }
    }

    /// `x`: `[rows, inp]` → `[rows, out]`.
    pub(crate) fn apply(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut y = Vec::new();
        self.write(x, rows, &mut y, false);
        y
    }

    /// [`Dense::apply`] into `y` (resized to `[rows, out]`; what it held is overwritten), for a caller running
    /// many small products (the edge networks on one chart's boundary): one buffer serves them all, and with
    /// gemm, products of fewer than 32 rows (`GEMM_MIN_ROWS`) go through [`blocked`] instead. (The flow model
    /// keeps [`Dense::apply`]: its products are large but for the per-chart ones, which cost nothing.)
    pub(crate) fn apply_into(&self, x: &[f32], rows: usize, y: &mut Vec<f32>) {
        self.write(x, rows, y, true);
    }

    fn write(&self, x: &[f32], rows: usize, y: &mut Vec<f32>, small: bool) {
        debug_assert_eq!(x.len(), rows * self.inp);
        y.clear();
        y.resize(rows * self.out, 0.0);
        if rows > 0 && self.inp > 0 && self.out > 0 {
            self.product(x, rows, y, small);
        }
        if let Some(b) = &self.b {
            for row in y.chunks_exact_mut(self.out.max(1)) {
                row.iter_mut().zip(b).for_each(|(v, b)| *v += b);
            }
        }
    }

    #[cfg(all(feature = "learned", not(target_arch = "wasm32")))]
    fn product(&self, x: &[f32], rows: usize, y: &mut [f32], small: bool) {
        if small && rows < GEMM_MIN_ROWS {
            return blocked(x, rows, self.inp, &self.panels, self.out, y);
        }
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

    #[cfg(not(all(feature = "learned", not(target_arch = "wasm32"))))]
    fn product(&self, x: &[f32], rows: usize, y: &mut [f32], _small: bool) {
        blocked(x, rows, self.inp, &self.w, self.out, y);
    }
}

/// The kernel of the builds without `gemm`, and of small products with it.
mod kernel {
    /// Four `f32` lanes: wasm's `v128` where the build has simd128, else an array the compiler vectorises.
    #[derive(Clone, Copy)]
    struct F4(
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))] core::arch::wasm32::v128,
        #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))] [f32; 4],
    );

    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    impl F4 {
        #[inline(always)]
        fn splat(v: f32) -> F4 {
            F4(core::arch::wasm32::f32x4_splat(v))
        }
        #[inline(always)]
        fn load(s: &[f32]) -> F4 {
            let s = &s[..4];
            // SAFETY: `s` holds 4 floats; v128_load reads 16 bytes unaligned.
            F4(unsafe { core::arch::wasm32::v128_load(s.as_ptr().cast()) })
        }
        #[inline(always)]
        fn mul_add(self, a: F4, b: F4) -> F4 {
            use core::arch::wasm32::{f32x4_add, f32x4_mul};
            F4(f32x4_add(self.0, f32x4_mul(a.0, b.0)))
        }
        #[inline(always)]
        fn store(self, s: &mut [f32]) {
            let s = &mut s[..4];
            // SAFETY: `s` holds 4 floats; v128_store writes 16 bytes unaligned.
            unsafe { core::arch::wasm32::v128_store(s.as_mut_ptr().cast(), self.0) }
        }
    }

    #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
    impl F4 {
        #[inline(always)]
        fn splat(v: f32) -> F4 {
            F4([v; 4])
        }
        #[inline(always)]
        fn load(s: &[f32]) -> F4 {
            F4([s[0], s[1], s[2], s[3]])
        }
        #[inline(always)]
        fn mul_add(self, a: F4, b: F4) -> F4 {
            F4(std::array::from_fn(|k| self.0[k] + a.0[k] * b.0[k]))
        }
        #[inline(always)]
        fn store(self, s: &mut [f32]) {
            s[..4].copy_from_slice(&self.0);
        }
    }

    /// Outputs per panel: one row's accumulators are two [`F4`].
    pub(super) const PANEL: usize = 8;

    /// Rows per register block: `ROWS × 2` accumulators, two weight vectors and one broadcast stay in
    /// registers (11 of the 16 that wasm engines map simd128 to on x86-64; six rows, 15 of them, spill and
    /// run the flow model's step 1.5x slower in Node).
    const ROWS: usize = 4;

    /// `W` (`[out, in]`, row-major) as panels of [`PANEL`] outputs: panel `p` holds, for every input `i` in
    /// turn, the weights of outputs `p × PANEL ..` on `i` (zero past `out`), so the product reads each panel
    /// front to back.
    pub(super) fn panels(w: &[f32], inp: usize, out: usize) -> Vec<f32> {
        let n = out.div_ceil(PANEL);
        let mut t = vec![0f32; n * inp * PANEL];
        for o in 0..out {
            let (p, j) = (o / PANEL, o % PANEL);
            for i in 0..inp {
                t[(p * inp + i) * PANEL + j] = w[o * inp + i];
            }
        }
        t
    }

    /// `y = x Wᵀ` for `x` `[rows, inp]`, `W` as [`panels`] and `y` `[rows, out]`, row-major: blocks of
    /// [`ROWS`] rows by one panel accumulate in registers over the whole inner dimension (in input order,
    /// so every output is the plain sum, term by term); the rows of a last partial block go one by one.
    pub(super) fn blocked(
        x: &[f32],
        rows: usize,
        inp: usize,
        w: &[f32],
        out: usize,
        y: &mut [f32],
    ) {
        let mut r = 0;
        while r + ROWS <= rows {
            block::<ROWS>(x, r, inp, w, out, y);
            r += ROWS;
        }
        while r < rows {
            block::<1>(x, r, inp, w, out, y);
            r += 1;
        }
    }

    /// Rows `r .. r + R` of [`blocked`]'s product: per panel, `R × 2` accumulators over the whole inner
    /// dimension.
    #[inline(always)]
    fn block<const R: usize>(
        x: &[f32],
        r: usize,
        inp: usize,
        w: &[f32],
        out: usize,
        y: &mut [f32],
    ) {
        let xs: [&[f32]; R] = std::array::from_fn(|k| &x[(r + k) * inp..][..inp]);
        for (p, panel) in w.chunks_exact(inp * PANEL).enumerate() {
            let mut acc = [[F4::splat(0.0); 2]; R];
            for (i, wi) in panel.chunks_exact(PANEL).enumerate() {
                let (w0, w1) = (F4::load(wi), F4::load(&wi[4..]));
                for k in 0..R {
                    // SAFETY: `i < inp` (the panel holds `inp` chunks) and every `xs[k]` holds `inp` values
                    let xk = F4::splat(unsafe { *xs[k].get_unchecked(i) });
                    acc[k][0] = acc[k][0].mul_add(xk, w0);
                    acc[k][1] = acc[k][1].mul_add(xk, w1);
                }
            }
            for (k, a) in acc.iter().enumerate() {
                store(a, &mut y[(r + k) * out..][..out], p * PANEL);
            }
        }
    }

    /// The accumulators of one row and panel into `y[from..]`: the whole panel, or what is left of the row.
    #[inline(always)]
    fn store(acc: &[F4; 2], y: &mut [f32], from: usize) {
        if from + PANEL <= y.len() {
            acc[0].store(&mut y[from..]);
            acc[1].store(&mut y[from + 4..]);
        } else {
            let mut tail = [0f32; PANEL];
            acc[0].store(&mut tail);
            acc[1].store(&mut tail[4..]);
            let n = y.len() - from;
            y[from..].copy_from_slice(&tail[..n]);
        }
    }
}
use kernel::blocked;

#[cfg(test)]
mod tests {
    use super::Dense;

    /// Safetensors of `(name, dtype, shape, bytes)` with `meta`.
    fn weights(
        tensors: &[(&str, safetensors::Dtype, Vec<usize>, Vec<u8>)],
        meta: &[(&str, &str)],
    ) -> Vec<u8> {
        let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = tensors
            .iter()
            .map(|(n, dt, shape, data)| {
                let v = safetensors::tensor::TensorView::new(*dt, shape.clone(), data).unwrap();
                (n.to_string(), v)
            })
            .collect();
        let meta = meta
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        safetensors::serialize(views, Some(meta)).unwrap()
    }

    fn f32_bytes(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn int8_matrices_read_back_within_half_a_step_of_each_row_and_the_rest_is_kept() {
        use safetensors::Dtype;
        let mut rng = crate::learned::Rng::new(7);
        // 5 rows of 19, row 2 all zero, row 3 with one large entry
        let mut w: Vec<f32> = (0..5 * 19).map(|_| rng.normal() * 0.2).collect();
        w[2 * 19..3 * 19].iter_mut().for_each(|v| *v = 0.0);
        w[3 * 19 + 4] = -7.5;
        let bias = [0.1f32, -0.2, 0.3, 0.0, 1e-3];
        let src = weights(
            &[
                ("a.weight", Dtype::F32, vec![5, 19], f32_bytes(&w)),
                ("a.bias", Dtype::F32, vec![5], f32_bytes(&bias)),
            ],
            &[("config", "{}")],
        );
        let meta = std::collections::HashMap::from([("quantized".to_string(), "yes".to_string())]);
        let q = super::quantize_safetensors(&src, &meta).unwrap();
        let st = safetensors::SafeTensors::deserialize(&q).unwrap();
        let t = st.tensor("a.weight").unwrap();
        assert_eq!((t.dtype(), t.data().len()), (Dtype::I8, 5 * 19));
        let back = super::read_tensor(&st, "a.weight", &[5, 19]).unwrap();
        for (r, (row, orig)) in back.chunks(19).zip(w.chunks(19)).enumerate() {
            let step = orig.iter().fold(0f32, |m, v| m.max(v.abs())) / 127.0;
            for (b, o) in row.iter().zip(orig) {
                assert!(
                    (b - o).abs() <= 0.5 * step * (1.0 + 1e-5),
                    "row {r}: {b} vs {o}"
                );
            }
        }
        assert!(back[2 * 19..3 * 19].iter().all(|&v| v == 0.0));
        assert_eq!(back[3 * 19 + 4], -7.5, "a row's largest entry is exact");
        assert_eq!(super::read_tensor(&st, "a.bias", &[5]).unwrap(), bias);
        let (_, header) = safetensors::SafeTensors::read_metadata(&q).unwrap();
        let md = header.metadata().clone().unwrap();
        assert_eq!(
            (md["config"].as_str(), md["quantized"].as_str()),
            ("{}", "yes")
        );
        // quantizing again changes nothing
        let again = super::quantize_safetensors(&q, &meta).unwrap();
        let st2 = safetensors::SafeTensors::deserialize(&again).unwrap();
        assert_eq!(
            super::read_tensor(&st2, "a.weight", &[5, 19]).unwrap(),
            back
        );
    }

    #[test]
    fn int8_matrices_without_a_valid_scale_are_refused() {
        use safetensors::Dtype;
        let q = vec![1u8; 6];
        let no_scale = weights(&[("a.weight", Dtype::I8, vec![2, 3], q.clone())], &[]);
        let st = safetensors::SafeTensors::deserialize(&no_scale).unwrap();
        let e = super::read_tensor(&st, "a.weight", &[2, 3]).unwrap_err();
        assert!(e.contains("a.weight.scale"), "{e}");
        for scale in [vec![1.0f32], vec![1.0, f32::NAN]] {
            let n = scale.len();
            let bad = weights(
                &[
                    ("a.weight", Dtype::I8, vec![2, 3], q.clone()),
                    ("a.weight.scale", Dtype::F32, vec![n], f32_bytes(&scale)),
                ],
                &[],
            );
            let st = safetensors::SafeTensors::deserialize(&bad).unwrap();
            assert!(super::read_tensor(&st, "a.weight", &[2, 3]).is_err());
        }
        assert!(super::quantize_safetensors(b"not weights", &Default::default()).is_err());
        // a matrix holding NaN is refused, naming it
        let nan = weights(
            &[(
                "b.weight",
                Dtype::F32,
                vec![1, 2],
                f32_bytes(&[1.0, f32::NAN]),
            )],
            &[],
        );
        let e = super::quantize_safetensors(&nan, &Default::default()).unwrap_err();
        assert!(e.contains("b.weight") && e.contains("non-finite"), "{e}");
    }

    #[test]
    fn a_dense_layer_is_x_times_w_transposed_plus_b() {
        // W = [[1, 2, 3], [4, 5, 6]] (2 out, 3 in), b = [10, 20]
        let d = Dense::new(vec![1., 2., 3., 4., 5., 6.], Some(vec![10., 20.]), 3, 2);
        let y = d.apply(&[1., 0., -1., 2., 1., 0.], 2);
        assert_eq!(y, vec![10. - 2., 20. - 2., 10. + 4., 20. + 13.]);
        // no rows, no bias
        assert!(Dense::new(vec![0.; 6], None, 3, 2).apply(&[], 0).is_empty());
    }

    /// A small product into a reused buffer (the blocked kernel below gemm's row count, natively) is the
    /// product [`Dense::apply`] gives, on either side of that count, whatever the buffer held.
    #[test]
    fn small_products_into_a_buffer_are_the_product() {
        let mut rng = crate::learned::Rng::new(2);
        let mut next = move || rng.uniform() - 0.5;
        let (inp, out) = (30, 16);
        let w: Vec<f32> = (0..inp * out).map(|_| next()).collect();
        let b: Vec<f32> = (0..out).map(|_| next()).collect();
        let d = Dense::new(w, Some(b), inp, out);
        let mut y = vec![f32::NAN; 7];
        for rows in [1, 5, 31, 32, 33, 70] {
            let x: Vec<f32> = (0..rows * inp).map(|_| next()).collect();
            d.apply_into(&x, rows, &mut y);
            let want = d.apply(&x, rows);
            assert_eq!(y.len(), want.len());
            for (g, w) in y.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "{rows} rows: {g} vs {w}");
            }
        }
    }

    /// The blocked kernel against the plain triple loop on shapes around its block sizes (rows around 4,
    /// outputs around 8, including fewer than one block of either).
    #[test]
    fn the_blocked_kernel_is_the_plain_product() {
        let mut rng = crate::learned::Rng::new(1);
        let mut next = move || rng.uniform() - 0.5;
        for rows in [0, 1, 3, 4, 5, 9, 17] {
            for inp in [1, 2, 7, 32] {
                for out in [1, 2, 7, 8, 9, 16, 19, 64] {
                    let x: Vec<f32> = (0..rows * inp).map(|_| next()).collect();
                    let w: Vec<f32> = (0..inp * out).map(|_| next()).collect(); // [out, in]
                    let panels = super::kernel::panels(&w, inp, out);
                    let mut y = vec![f32::NAN; rows * out];
                    super::kernel::blocked(&x, rows, inp, &panels, out, &mut y);
                    for r in 0..rows {
                        for o in 0..out {
                            let want: f32 = (0..inp).map(|i| x[r * inp + i] * w[o * inp + i]).sum();
                            let got = y[r * out + o];
                            assert!(
                                (got - want).abs() < 1e-5,
                                "{rows}x{inp}x{out} at ({r}, {o}): {got} vs {want}"
                            );
                        }
                    }
                }
            }
        }
    }
}
