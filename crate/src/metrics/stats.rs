//! Small statistics helpers shared by [`super::evaluate`] and the evaluation tables (means and medians over
//! faces or over charts).
//!
//! All of them skip non-finite values and non-finite or non-positive weights, and return `NaN` when nothing is
//! left, so a caller can tell "no data" from a real zero.

/// Weighted mean `sum(w v) / sum(w)`, both sums compensated (Neumaier), so the order of the pairs does not
/// change the result beyond the last bit.
///
/// Pairs whose value is not finite, or whose weight is not finite or not positive, are skipped; `values` and
/// `weights` are zipped (the longer one is cut). `NaN` when no pair is left.
///
/// ```
/// use dreamuv::metrics::mean_weighted;
/// assert_eq!(mean_weighted(&[1.0, 4.0], &[3.0, 1.0]), 1.75);
/// assert!(mean_weighted(&[], &[]).is_nan());
/// ```
pub fn mean_weighted(values: &[f64], weights: &[f64]) -> f64 {
    let (mut sw, mut swv) = (Compensated::default(), Compensated::default());
    for (&v, &w) in values.iter().zip(weights) {
        if v.is_finite() && w.is_finite() && w > 0.0 {
            sw.add(w);
            swv.add(w * v);
        }
    }
    let (sw, swv) = (sw.total(), swv.total());
    if sw > 0.0 {
        swv / sw
    } else {
        f64::NAN
    }
}

/// A Neumaier-compensated sum.
#[derive(Default)]
struct Compensated {
    sum: f64,
    err: f64,
}

impl Compensated {
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        self.err += if self.sum.abs() >= x.abs() {
            (self.sum - t) + x
        } else {
            (x - t) + self.sum
        };
        self.sum = t;
    }

    fn total(&self) -> f64 {
        self.sum + self.err
    }
}

/// Plain median of the finite values (mean of the two middle ones for an even count); `NaN` when none.
///
/// ```
/// use dreamuv::metrics::median;
/// assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
/// assert_eq!(median(&[4.0, 1.0, f64::NAN, 2.0, 3.0]), 2.5);
/// ```
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    crate::sort::sort_by(&mut v, f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Weighted median: sort by value, `lo` = the first value whose cumulative weight reaches half the total
/// (`>= W/2`), `hi` = the first whose cumulative weight exceeds it (`> W/2`); the result is `(lo + hi) / 2`.
///
/// With equal weights this is the ordinary median (odd and even counts alike). Pairs are filtered as in
/// [`mean_weighted`]; `NaN` when no pair is left.
///
/// ```
/// use dreamuv::metrics::median_weighted;
/// assert_eq!(median_weighted(&[1.0, 2.0, 3.0, 4.0], &[1.0; 4]), 2.5);
/// assert_eq!(median_weighted(&[1.0, 2.0, 10.0], &[1.0, 1.0, 5.0]), 10.0);
/// ```
pub fn median_weighted(values: &[f64], weights: &[f64]) -> f64 {
    let mut p: Vec<(f64, f64)> = values
        .iter()
        .zip(weights)
        .filter(|(v, w)| v.is_finite() && w.is_finite() && **w > 0.0)
        .map(|(&v, &w)| (v, w))
        .collect();
    if p.is_empty() {
        return f64::NAN;
    }
    crate::sort::sort_by(&mut p, |a, b| a.0.total_cmp(&b.0));
    let total: f64 = p.iter().map(|x| x.1).sum();
    let half = 0.5 * total;
    let mut cum = 0.0;
    let mut lo = None;
    for &(v, w) in &p {
        cum += w;
        if lo.is_none() && cum >= half {
            lo = Some(v);
        }
        if cum > half {
            return 0.5 * (lo.unwrap_or(v) + v);
        }
    }
    // Rounding left the last cumulative sum at or below half: the top value is the median.
    let last = p[p.len() - 1].0;
    0.5 * (lo.unwrap_or(last) + last)
}

/// Fraction of the finite values for which `pred` holds (e.g. the share of charts with `E_conf > 2`);
/// `NaN` when no value is finite.
///
/// ```
/// use dreamuv::metrics::share;
/// assert_eq!(share(&[1.0, 3.0, 5.0, f64::NAN], |x| x > 2.0), 2.0 / 3.0);
/// ```
pub fn share(values: &[f64], pred: impl Fn(f64) -> bool) -> f64 {
    let (mut n, mut k) = (0usize, 0usize);
    for &v in values {
        if v.is_finite() {
            n += 1;
            if pred(v) {
                k += 1;
            }
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        k as f64 / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_and_means() {
        assert!(median(&[]).is_nan());
        assert!(median(&[f64::NAN]).is_nan());
        assert_eq!(median(&[5.0]), 5.0);
        assert_eq!(median(&[2.0, 1.0]), 1.5);
        // weights: cumulative 1, 2, 7 of 7; half 3.5 is first reached at 10
        assert_eq!(median_weighted(&[1.0, 2.0, 10.0], &[1.0, 1.0, 5.0]), 10.0);
        // odd equal weights
        assert_eq!(median_weighted(&[3.0, 1.0, 2.0], &[2.0; 3]), 2.0);
        // zero / negative / NaN weights skipped
        assert_eq!(
            median_weighted(&[100.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.0, 1.0]),
            2.0
        );
        assert!(median_weighted(&[7.0, 1.0], &[f64::NAN, -1.0]).is_nan());
        assert_eq!(mean_weighted(&[1.0, f64::INFINITY], &[1.0, 1.0]), 1.0);
        assert!(share(&[], |_| true).is_nan());
    }
}
