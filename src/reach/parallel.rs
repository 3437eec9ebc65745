//! Work split over threads: natively on a persistent pool (rayon's global one, a thread per
//! core), in wasm one item after the other on the calling thread.
//!
//! A pool, not threads started per call: starting and joining a thread cost 50-70 us here.
//! (It did not remove the page faults of a `solve`'s tube storage, about 60 per quadrotor
//! `solve` with either: the allocator returns those pages whichever thread frees them.)

/// Environment variable capping the threads natively (a positive integer; anything else means
/// 1). Unset: all the cores the process may use.
pub const THREADS_VARIABLE: &str = "REACHGUARD_THREADS";

/// The most threads work may use: the cores the process may use, capped by
/// [`THREADS_VARIABLE`]; 1 in wasm.
pub fn thread_limit() -> usize {
    if cfg!(target_arch = "wasm32") {
        return 1;
    }
    // Asked once: the standard library reads the cgroup quota files on every call (about 1% of
    // a `solve`, which asks some twenty times).
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let cap = match std::env::var(THREADS_VARIABLE) {
        Ok(text) => text.trim().parse::<usize>().ok().filter(|&t| t > 0).unwrap_or(1),
        Err(_) => cores,
    };
    cores.min(cap)
}

/// `(a(), b())`, the two at once on the pool when [`thread_limit`] allows two threads, else in
/// turn on this thread.
pub fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(not(target_arch = "wasm32"))]
    if thread_limit() > 1 {
        return rayon::join(a, b);
    }
    (a(), b())
}

/// `f` of every item, in order, on at most `threads` threads: the items are cut into that many
/// runs of consecutive items, natively the first run on this thread and each other one a task
/// of its own on the pool (so that no more than `threads` run at once). With one thread, or in
/// wasm, they run in turn on this thread.
pub fn map_on_threads<I: Send, T: Send>(
    items: Vec<I>,
    threads: usize,
    f: impl Fn(I) -> T + Sync + Send,
) -> Vec<T> {
    if threads <= 1 || cfg!(target_arch = "wasm32") {
        return items.into_iter().map(f).collect();
    }
    let per_run = items.len().div_ceil(threads).max(1);
    let mut runs: Vec<Vec<I>> = Vec::with_capacity(threads);
    for (i, item) in items.into_iter().enumerate() {
        if i % per_run == 0 {
            runs.push(Vec::with_capacity(per_run));
        }
        if let Some(run) = runs.last_mut() {
            run.push(item);
        }
    }
    let f = &f;
    each_on_the_pool(runs, |run| run.into_iter().map(f).collect::<Vec<_>>()).into_iter().flatten().collect()
}

/// `f` of every item, in order: the first on the calling thread, each other one a task of its
/// own on the pool (in wasm: all in turn). The calling thread works instead of sleeping until
/// the pool is done (`rayon::in_place_scope`): the quadrotor scenario's reach took 1.83-1.92 ms
/// against 1.90-2.6 ms with every item on the pool, its `solve` 76-79 against 82-90 ms (three
/// alternating runs).
fn each_on_the_pool<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync + Send) -> Vec<T> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let mut slots: Vec<Option<T>> = items.iter().map(|_| None).collect();
        let f = &f;
        rayon::in_place_scope(|scope| {
            let mut pairs = items.into_iter().zip(slots.iter_mut());
            let here = pairs.next();
            for (item, slot) in pairs {
                scope.spawn(move |_| *slot = Some(f(item)));
            }
            if let Some((item, slot)) = here {
                *slot = Some(f(item));
            }
        });
        // Every slot is filled once the scope has ended (a task that panicked re-raises here).
        slots.into_iter().flatten().collect()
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
    fn results_come_back_in_the_items_order_on_any_number_of_threads() {
        for threads in [1, 2, 3, 8, 40] {
            let items: Vec<usize> = (0..37).collect();
            let squares = map_on_threads(items, threads, |i| {
                // Uneven work, so that later items may finish first.
                std::thread::sleep(std::time::Duration::from_micros(((37 - i) * 20) as u64));
                i * i
            });
            assert_eq!(squares, (0..37).map(|i| i * i).collect::<Vec<_>>(), "{threads} threads");
        }
    }

    #[test]
    fn join_returns_both_results_in_their_places() {
        let (a, b) = join(|| (0..1000u64).sum::<u64>(), || "second");
        assert_eq!((a, b), (499_500, "second"));
    }
}
