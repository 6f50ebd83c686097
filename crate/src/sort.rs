//! Stable sorting with little code per call site.
//!
//! The standard library's sorts (driftsort, ipnsort) are fast, but each instantiation — one per element type
//! and comparator — is several KiB of machine code, which adds up in the wasm engine. These are a plain
//! stable merge sort (insertion-sorted runs, then bottom-up merges through one scratch copy) for `Copy`
//! elements: a few hundred bytes per instantiation, `O(n log n)`, and, being stable, the same order as
//! `slice::sort_by` for any comparator that is a total order. For an `Ord` type whose equal values are
//! identical (integers, tuples of them) [`sort`] also gives what `sort_unstable` does.

use std::cmp::Ordering;

/// Runs shorter than this are insertion-sorted before merging.
const RUN: usize = 16;

/// Sort `v` by `cmp`, stably.
pub(crate) fn sort_by<T: Copy, F: FnMut(&T, &T) -> Ordering>(v: &mut [T], mut cmp: F) {
    let n = v.len();
    for run in v.chunks_mut(RUN) {
        insertion(run, &mut cmp);
    }
    if n <= RUN {
        return;
    }
    let mut buf = v.to_vec();
    let mut in_v = true; // where the sorted runs of `width` are
    let mut width = RUN;
    while width < n {
        let (src, dst): (&[T], &mut [T]) = if in_v { (v, &mut buf) } else { (&buf, v) };
        let mut lo = 0;
        while lo < n {
            let mid = (lo + width).min(n);
            let hi = (lo + 2 * width).min(n);
            merge(&src[lo..mid], &src[mid..hi], &mut dst[lo..hi], &mut cmp);
            lo = hi;
        }
        in_v = !in_v;
        width *= 2;
    }
    if !in_v {
        v.copy_from_slice(&buf);
    }
}

/// Sort `v` in its natural order, stably.
pub(crate) fn sort<T: Copy + Ord>(v: &mut [T]) {
    sort_by(v, T::cmp);
}

/// Sort `v` by `key`, stably.
pub(crate) fn sort_by_key<T: Copy, K: Ord, F: FnMut(&T) -> K>(v: &mut [T], mut key: F) {
    sort_by(v, |a, b| key(a).cmp(&key(b)));
}

fn insertion<T: Copy, F: FnMut(&T, &T) -> Ordering>(v: &mut [T], cmp: &mut F) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && cmp(&x, &v[j - 1]) == Ordering::Less {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

/// Values bucketed by key (a counting sort, stable): `pairs` yields `(key, value)` with every key below
/// `keys`, and is walked twice; key `k`'s values are `values[start[k]..start[k + 1]]`, in the order given.
/// Returns `(start, values)`.
pub(crate) fn buckets<I>(keys: usize, pairs: I) -> (Vec<u32>, Vec<u32>)
where
    I: Iterator<Item = (usize, u32)> + Clone,
{
    let mut start = vec![0u32; keys + 1];
    for (k, _) in pairs.clone() {
        start[k + 1] += 1;
    }
    for k in 0..keys {
        start[k + 1] += start[k];
    }
    let mut fill: Vec<u32> = start[..keys].to_vec();
    let mut values = vec![0u32; start[keys] as usize];
    for (k, v) in pairs {
        values[fill[k] as usize] = v;
        fill[k] += 1;
    }
    (start, values)
}

/// Merge the sorted `a` and `b` into `out`; on ties `a`'s element comes first (stability).
fn merge<T: Copy, F: FnMut(&T, &T) -> Ordering>(a: &[T], b: &[T], out: &mut [T], cmp: &mut F) {
    let (mut i, mut j) = (0, 0);
    for o in out.iter_mut() {
        let take_b = j < b.len() && (i == a.len() || cmp(&b[j], &a[i]) == Ordering::Less);
        if take_b {
            *o = b[j];
            j += 1;
        } else {
            *o = a[i];
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_hold_each_keys_values_in_order() {
        let pairs = [(2usize, 10u32), (0, 11), (2, 12), (3, 13), (0, 14)];
        let (start, values) = buckets(5, pairs.iter().copied());
        assert_eq!(start, vec![0, 2, 2, 4, 5, 5]);
        assert_eq!(values, vec![11, 14, 10, 12, 13]);
    }

    #[test]
    fn the_merge_sort_orders_like_the_standard_stable_sort() {
        let mut rng = crate::learned::Rng::new(3);
        for n in [0, 1, 2, 15, 16, 17, 31, 32, 33, 100, 257, 1000] {
            // few distinct keys, so stability is exercised
            let v: Vec<(u32, usize)> = (0..n).map(|i| ((rng.next_u64() % 5) as u32, i)).collect();
            let mut want = v.clone();
            want.sort_by_key(|x| x.0);
            let mut got = v.clone();
            sort_by_key(&mut got, |x| x.0);
            assert_eq!(got, want, "n = {n}");
            let mut want = v.clone();
            want.sort_unstable();
            let mut got = v;
            sort(&mut got);
            assert_eq!(got, want, "n = {n}");
        }
    }
}
