//! Work split over threads: natively on a persistent pool (rayon's global one, a thread per
//! core); in wasm built with threads (`target_feature = "atomics"`, the package's `threads`
//! build) on the pool of web workers started by `start_wasm_pool`, and in the plain wasm build
//! one item after the other on the calling thread. In the threaded build each call's
//! computation is one job on the pool ([`guarded_feed`]), so that a pool thread that traps ends
//! the call with an error instead of leaving it waiting.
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

/// A call could not run because a thread of the wasm pool stopped: it trapped (as an engine
/// bug or a panic would end, the package being built with `panic = "abort"`), so work it had
/// taken will never finish. The module has to be loaded again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoolStopped;

/// `job(send)`, run so that a pool thread that stops cannot leave the caller waiting for ever,
/// with `take` of every value the job sends, on this thread, in order, as they come.
///
/// In the threaded wasm build with more than one thread the job is one job on the pool, while
/// this thread takes its values and waits for it a few milliseconds at a time, each time
/// looking whether the worker of a thread that trapped called `mark_pool_stopped`: then, and
/// from then on, the answer is [`PoolStopped`]. (The pool's own waits, rayon's, would wait for
/// ever: nothing finishes a job whose thread trapped.) A `send` returns once this thread is
/// done with the previous value, so that the job makes the next value while this thread uses
/// one, and no more than those two are alive. Elsewhere, and with one thread (when nothing
/// goes to the pool), the job runs here and each `send` calls `take`.
pub fn guarded_feed<T: Send + 'static, R: Send + 'static>(
    job: impl FnOnce(&dyn Fn(T)) -> R + Send + 'static,
    take: impl FnMut(T),
) -> Result<R, PoolStopped> {
    #[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
    {
        if POOL_STOPPED.load(std::sync::atomic::Ordering::Acquire) {
            return Err(PoolStopped);
        }
        if thread_limit() > 1 {
            return feed_from_the_pool(job, take);
        }
    }
    let take = std::cell::RefCell::new(take);
    Ok(job(&|value| (take.borrow_mut())(value)))
}

/// Whether a pool thread stopped ([`mark_pool_stopped`]).
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
static POOL_STOPPED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The [`guarded_feed`] calls that went to the pool so far. Calls come one after the other
/// from the one thread that calls the module: a job whose number is no longer the last one
/// belongs to a call that is over. Its caller was thrown out of it (a trap, or a JS exception
/// from inside a conversion, such as an allocation that failed), so the job must not wait
/// for that caller any longer.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
static POOL_CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// How long [`guarded_feed`] waits before it looks again whether a pool thread stopped.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
const STOP_POLL: std::time::Duration = std::time::Duration::from_millis(10);

/// Records that a pool thread stopped: its worker calls this after the thread trapped, and every
/// [`guarded_feed`] call, the waiting one included, then ends with [`PoolStopped`].
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
pub fn mark_pool_stopped() {
    POOL_STOPPED.store(true, std::sync::atomic::Ordering::Release);
}

/// Between a [`guarded_feed`] job on the pool and its caller.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
struct Exchange<T, R> {
    slots: std::sync::Mutex<Slots<T, R>>,
    changed: std::sync::Condvar,
    /// The call's number in [`POOL_CALLS`].
    call: usize,
}

/// What an [`Exchange`] holds.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
struct Slots<T, R> {
    /// A value sent and not yet taken.
    value: Option<T>,
    /// Whether the caller is using the value it took last.
    taking: bool,
    /// The job's result, once it ended.
    result: Option<R>,
}

#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
impl<T, R> Exchange<T, R> {
    fn lock(&self) -> std::sync::MutexGuard<'_, Slots<T, R>> {
        self.slots.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Waits for a change, or [`STOP_POLL`] at most.
    fn wait<'a>(
        &self,
        slots: std::sync::MutexGuard<'a, Slots<T, R>>,
    ) -> std::sync::MutexGuard<'a, Slots<T, R>> {
        self.changed.wait_timeout(slots, STOP_POLL).unwrap_or_else(std::sync::PoisonError::into_inner).0
    }

    /// Whether the call is over without this job ([`POOL_CALLS`]).
    fn abandoned(&self) -> bool {
        POOL_CALLS.load(std::sync::atomic::Ordering::Acquire) != self.call
    }

    /// Puts `value` in its slot once the caller is done with the previous one (the job's side);
    /// drops it if the call was abandoned.
    fn send(&self, value: T) {
        let mut slots = self.lock();
        while slots.value.is_some() || slots.taking {
            if self.abandoned() {
                return;
            }
            slots = self.wait(slots);
        }
        slots.value = Some(value);
        self.changed.notify_all();
    }

    fn end(&self, result: R) {
        if !self.abandoned() {
            self.lock().result = Some(result);
            self.changed.notify_all();
        }
    }
}

/// [`guarded_feed`]'s job on the pool, its values taken and its end waited for here.
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
fn feed_from_the_pool<T: Send + 'static, R: Send + 'static>(
    job: impl FnOnce(&dyn Fn(T)) -> R + Send + 'static,
    mut take: impl FnMut(T),
) -> Result<R, PoolStopped> {
    use std::sync::{atomic::Ordering, Arc, Condvar, Mutex};
    let call = POOL_CALLS.fetch_add(1, Ordering::AcqRel) + 1;
    let slots = Slots { value: None, taking: false, result: None };
    let exchange = Arc::new(Exchange { slots: Mutex::new(slots), changed: Condvar::new(), call });
    let theirs = Arc::clone(&exchange);
    // Sent to every pool thread, which wakes them all at once; the first to come runs it. With
    // `rayon::spawn` the second thread woke only once the job first split its work: the
    // threaded `reach` was 0.15-0.3 ms slower (medians of 1,000 alternating calls).
    let job = Mutex::new(Some(job));
    rayon::spawn_broadcast(move |_| {
        let job = job.lock().unwrap_or_else(std::sync::PoisonError::into_inner).take();
        if let Some(job) = job {
            let result = job(&|value| theirs.send(value));
            theirs.end(result);
        }
    });
    let mut slots = exchange.lock();
    loop {
        // A value before the result: the job may end before its last value was taken.
        if let Some(value) = slots.value.take() {
            slots.taking = true;
            drop(slots);
            take(value);
            slots = exchange.lock();
            slots.taking = false;
            exchange.changed.notify_all();
            continue;
        }
        if let Some(result) = slots.result.take() {
            return Ok(result);
        }
        if POOL_STOPPED.load(Ordering::Acquire) {
            return Err(PoolStopped);
        }
        slots = exchange.wait(slots);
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
/// has made one, then runs it for as long as the pool lives (never returns in practice). Should
/// the thread trap, the worker calls [`mark_pool_stopped`].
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

    // Natively (as in the plain wasm build) the job runs on this thread; the threaded build's
    // pool path is tested through the package (tests/js/package.test.mjs).
    #[test]
    fn a_guarded_job_hands_over_its_values_in_order_and_then_its_result() {
        let mut taken = Vec::new();
        let result = guarded_feed(
            |send| {
                (0..5).for_each(|i| send(i * i));
                "done"
            },
            |value| taken.push(value),
        );
        assert_eq!((result, taken), (Ok("done"), vec![0, 1, 4, 9, 16]));
    }

    #[test]
    fn join_returns_both_results_in_their_places() {
        let (a, b) = join(|| (0..1000u64).sum::<u64>(), || "second");
        assert_eq!((a, b), (499_500, "second"));
    }
}
