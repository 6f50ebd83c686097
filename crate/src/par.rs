//! Data parallelism over independent items (the charts of a mesh, the model's sampling batches): with the
//! `parallel` feature, on rayon's pool; otherwise a plain loop on the calling thread.
//! Results come back in the items' order and are the same whichever thread computed them: each item's work is
//! its own, and nothing is summed across items.
//!
//! The pool is rayon's: the global one, or the one a caller `install`s (`RAYON_NUM_THREADS` sets the global
//! one's size). Native builds only: in wasm (which has no threads here) the work always runs on the calling
//! thread, with or without the feature.
//!
//! | item | what |
//! |---|---|
//! | [`map`] | `f` over owned items, in order |
//! | [`threads`] | how many threads [`map`] spreads over now (1 without the feature, and in wasm) |

/// The threads [`map`] spreads its items over now: the current rayon pool's size.
#[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
pub fn threads() -> usize {
    rayon::current_num_threads()
}

/// The threads [`map`] spreads its items over: 1 (a build without the `parallel` feature, or wasm).
#[cfg(not(all(feature = "parallel", not(target_arch = "wasm32"))))]
pub fn threads() -> usize {
    1
}

/// `f` applied to every item, the results in the items' order; on rayon's pool when [`threads`] is above 1
/// and there is more than one item.
pub fn map<T: Send, R: Send>(items: Vec<T>, f: impl Fn(T) -> R + Sync + Send) -> Vec<R> {
    #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
    if items.len() > 1 && threads() > 1 {
        use rayon::prelude::*;
        return items.into_par_iter().map(f).collect();
    }
    items.into_iter().map(f).collect()
}

#[cfg(test)]
mod tests {
    use super::{map, threads};

    #[test]
    fn results_come_back_in_order() {
        let out = map((0..1000u64).collect(), |i| i * i);
        assert_eq!(out, (0..1000u64).map(|i| i * i).collect::<Vec<_>>());
        assert!(threads() >= 1);
        assert!(map(Vec::<u8>::new(), |x| x).is_empty());
    }

    #[cfg(all(feature = "parallel", not(target_arch = "wasm32")))]
    #[test]
    fn a_pool_of_several_threads_spreads_the_items() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        pool.install(|| {
            assert_eq!(threads(), 3);
            let ids = map((0..64).collect::<Vec<u32>>(), |_| {
                std::thread::sleep(std::time::Duration::from_millis(2));
                rayon::current_thread_index()
            });
            assert!(ids.iter().all(Option::is_some));
            let mut distinct: Vec<_> = ids.into_iter().flatten().collect();
            distinct.sort_unstable();
            distinct.dedup();
            assert!(distinct.len() > 1, "every item ran on one thread");
        });
    }
}
