//! Data parallelism over independent items (the charts of a mesh, the model's sampling batches): with the
//! `parallel` feature, on rayon's pool where there is one; otherwise a plain loop on the calling thread.
//! Results come back in the items' order and are the same whichever thread computed them: each item's work is
//! its own, and nothing is summed across items.
//!
//! Natively the pool is rayon's (the global one, or the one a caller `install`s). In wasm, threads exist
//! only where the shell has built a pool (wasm-bindgen-rayon's `initThreadPool`, in a cross-origin isolated
//! page) and said so with [`enable`]; until then the work runs on the calling thread, so a threaded build
//! without a pool still works.
//!
//! | item | what |
//! |---|---|
//! | [`map`] | `f` over owned items, in order |
//! | [`threads`] | how many threads [`map`] spreads over now (1 without a pool) |
//! | [`enable`] | turn the pool on or off (wasm: after the shell built it) |

#[cfg(feature = "parallel")]
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`map`] may use rayon's pool: natively from the start, in wasm once the shell built a pool.
#[cfg(feature = "parallel")]
static ENABLED: AtomicBool = AtomicBool::new(!cfg!(target_arch = "wasm32"));

/// Let [`map`] use rayon's pool (`true`) or keep to the calling thread (`false`). In wasm, call it with
/// `true` only once the pool exists (rayon cannot start threads of its own there). Without the `parallel`
/// feature it does nothing.
pub fn enable(on: bool) {
    #[cfg(feature = "parallel")]
    ENABLED.store(on, Ordering::Relaxed);
    #[cfg(not(feature = "parallel"))]
    let _ = on;
}

/// The threads [`map`] spreads its items over now: the current rayon pool's size, or 1.
pub fn threads() -> usize {
    #[cfg(feature = "parallel")]
    if ENABLED.load(Ordering::Relaxed) {
        return rayon::current_num_threads();
    }
    1
}

/// `f` applied to every item, the results in the items' order; on rayon's pool when [`threads`] is above 1
/// and there is more than one item.
pub fn map<T: Send, R: Send>(items: Vec<T>, f: impl Fn(T) -> R + Sync + Send) -> Vec<R> {
    #[cfg(feature = "parallel")]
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

    #[cfg(feature = "parallel")]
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
