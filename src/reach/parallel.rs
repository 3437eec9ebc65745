//! Work split over threads: natively on a persistent pool (rayon's global one, a thread per
//! core); in wasm built with threads (`target_feature = "atomics"`, the package's `threads`
//! build) on the pool of web workers started by `start_wasm_pool`, and in the plain wasm build
//! one item after the other on the calling thread.
//!
//! A pool, not threads started per call: starting and joining a thread cost 50-70 us here.
//! (It did not remove the page faults of a `solve`'s tube storage, about 60 per quadrotor
//! `solve` with either: the allocator returns those pages whichever thread frees them.)

/// Environment variable capping the threads natively (a positive integer; anything else means
/// 1). Unset: all the cores the process may use.
pub const THREADS_VARIABLE: &str = "REACHGUARD_THREADS";

/// Whether this build can run work on a pool of threads: natively, and in wasm built with
/// atomics (whose pool `start_wasm_pool` starts).
const POOL_BUILD: bool = cfg!(any(not(target_arch = "wasm32"), target_feature = "atomics"));

/// The threads of the wasm pool once `start_wasm_pool` has built it (0 before: no pool).
static WASM_POOL_THREADS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The most threads work may use: natively the cores the process may use, capped by
/// [`THREADS_VARIABLE`]; in wasm the threads of the pool `start_wasm_pool` built, else 1.
pub fn thread_limit() -> usize {
    if cfg!(target_arch = "wasm32") {
        return WASM_POOL_THREADS.load(std::sync::atomic::Ordering::Acquire).max(1);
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
    #[cfg(any(not(target_arch = "wasm32"), target_feature = "atomics"))]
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
    if threads <= 1 || !POOL_BUILD {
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
/// own on the pool (in the plain wasm build: all in turn). The calling thread works instead of
/// sleeping until the pool is done (`rayon::in_place_scope`): the quadrotor scenario's reach
/// took 1.83-1.92 ms against 1.90-2.6 ms with every item on the pool, its `solve` 76-79 against
/// 82-90 ms (three alternating runs).
fn each_on_the_pool<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync + Send) -> Vec<T> {
    #[cfg(any(not(target_arch = "wasm32"), target_feature = "atomics"))]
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
    #[cfg(all(target_arch = "wasm32", not(target_feature = "atomics")))]
    {
        items.into_iter().map(f).collect()
    }
}

/// Builds the wasm pool of `workers` threads, each run by a web worker that called
/// [`run_wasm_pool_thread`] (the package's threaded entry points start the workers first), and
/// makes it [`thread_limit`], as natively the pool's size. Only the first call builds a pool; a
/// later one changes nothing. Returns [`thread_limit`].
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
pub fn start_wasm_pool(workers: usize) -> usize {
    use std::sync::atomic::Ordering;
    let workers = workers.max(1);
    let built = rayon::ThreadPoolBuilder::new()
        .num_threads(workers)
        .spawn_handler(|thread| {
            let mut waiting = WAITING_THREADS.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            waiting.push(thread);
            WAITING_THREADS.1.notify_one();
            Ok(())
        })
        .build_global();
    if built.is_ok() {
        WASM_POOL_THREADS.store(workers, Ordering::Release);
        // Every worker has started (so has its thread-local storage, where the allocator's
        // caches live): the caches may be used from now on.
        crate::ALLOCATOR.enable();
    }
    thread_limit()
}

/// The pool's threads not yet taken by a worker, and the signal that one was added.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
static WAITING_THREADS: (std::sync::Mutex<Vec<rayon::ThreadBuilder>>, std::sync::Condvar) =
    (std::sync::Mutex::new(Vec::new()), std::sync::Condvar::new());

/// Runs one of the pool's threads on the calling web worker: waits until [`start_wasm_pool`]
/// has made one, then runs it for as long as the pool lives (never returns in practice).
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
pub fn run_wasm_pool_thread() {
    let thread = {
        let mut waiting = WAITING_THREADS.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        loop {
            if let Some(thread) = waiting.pop() {
                break thread;
            }
            waiting = WAITING_THREADS.1.wait(waiting).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    };
    thread.run();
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
