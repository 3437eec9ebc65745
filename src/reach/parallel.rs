//! Work split over threads: natively on a persistent pool (rayon's global one, a thread per
//! core), in wasm one item after the other on the calling thread.
//!
//! A pool, not threads started per call: starting and joining a thread cost 50-70 us here, and
//! a thread that exits hands its allocator's pages back, so the next tube fault them in again
//! (58 page faults per quadrotor `solve`, most of them 2 MiB pages being cleared).

/// `f` of every item, in order. Natively each item is a task of its own on the pool (the caller
/// picks how many items, so how many threads, there are); in wasm they run in turn.
pub fn map_in_parallel<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync + Send) -> Vec<T> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        items.into_par_iter().with_max_len(1).map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        items.into_iter().map(f).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_the_items_order() {
        let items: Vec<usize> = (0..37).collect();
        let squares = map_in_parallel(items, |i| {
            // Uneven work, so that later items may finish first.
            std::thread::sleep(std::time::Duration::from_micros(((37 - i) * 50) as u64));
            i * i
        });
        assert_eq!(squares, (0..37).map(|i| i * i).collect::<Vec<_>>());
    }
}
