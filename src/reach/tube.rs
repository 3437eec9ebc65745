//! External and internal ellipsoidal tubes along good curves (DESIGN.md §2).
//!
//! For each initial direction `l_0` the good curve is `l_{k+1} = Phi^{-T} l_k`, renormalised at
//! every step (never `e^{-A t}` for large `t`). The external shape follows
//! `X_{k+1} = ext_sum(Phi X_k Phi', h W_1, ...)` tight along `l_{k+1}`; the internal one keeps a
//! square-root factor `M_{k+1} = Phi M_k + sum_i S_i H_i` with reflections `H_i` aligning every
//! part's image of `l_{k+1}`, so it stays PSD. The intersection of the externals is the outer
//! tube, the union of the internals the inner tube.

pub use reachguard_kernels::batch::InternalForm;
use reachguard_kernels::batch::{propagate_batch_with, sized, BatchOutput, Isa, ShapeSink, Start, Steps};

use super::lanes::{
    block_sparse_forms, clamped, gather_entries, least_lane_form, unpack, with_product_scratch,
    with_products, Packing, SampleBlocks, LANES,
};
use reachguard_kernels::pattern::ABSENT;
use std::borrow::Cow;
use std::sync::Arc;

use super::parallel::{map_on_threads, thread_limit};
use super::{Propagator, ReachProblem, TimeGrid};
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{check_finite, unit, Mat, Vector};

/// A computed tube in the problem's (deviation) coordinates.
///
/// Bulk storage is flat. An external shape is packed (its lower triangle, column by column; see
/// [`super::lanes::Packing`]) on the `na` entries of the external pattern alone
/// (`propagator.kernel.pattern`: the others are structural zeros, 32 of the quadrotor's
/// `np = n (n + 1) / 2 = 55`). An internal shape `M M'` is kept as [`ReachTube::internal_form`]
/// says: as its square-root factor `M` (`n x n`, column-major, as the recursion computes it;
/// the readers form `M M'` where they need it, [`ReachTube::packed_block`], and most read a few
/// samples: the report one, a drawing of two or three axes only those rows of `M`), or packed,
/// all `np` entries, for callers that read every shape. The shapes are lane-interleaved as the
/// tube kernels compute them: directions go in batches of [`LANES`], and stored entry `s` of
/// direction `d`'s shape at sample `k` (the pattern's slot [`slot`] for an external shape; the
/// packed index, or `k n + i` for entry `(i, k)` of a factor, for an internal one) is at
/// `((d / LANES * (samples + 1) + k) * na + s) * LANES + d % LANES` (`na` is then `np` or `n^2`
/// for an internal shape; see [`shape_lanes`]). A
/// sample's shapes are then a few contiguous blocks, which is how the verifier reads them. The
/// last batch is whole: its lanes past the last direction repeat that direction. Good-curve
/// directions are `[direction][sample][n]`. Reports unpack the shapes to full matrices per
/// direction ([`crate::report::LAYOUT`]).
///
/// [`shape_lanes`]: ReachTube::shape_lanes
/// [`slot`]: ReachTube::slot
#[derive(Debug, Clone)]
pub struct ReachTube {
    /// The time grid.
    pub grid: TimeGrid,
    /// State dimension `n`.
    pub n: usize,
    /// Number of directions.
    pub direction_count: usize,
    /// Centre `c_k` at each sample (shared by all approximations: the centre is exact).
    pub centers: Vec<Vector>,
    /// Good-curve directions (unit), `[direction][sample][n]`.
    pub good_curves: Vec<f64>,
    /// External shapes, `[batch][sample][na][LANES]` on the pattern's entries (see above).
    pub external: Vec<f64>,
    /// Internal shapes, `[batch][sample][n * n or np][LANES]` as factors or packed shapes (see
    /// above); empty for a tube from [`compute_outer_tube`].
    pub internal: Vec<f64>,
    /// The form of `internal` (`None` for an outer-only tube).
    pub internal_form: Option<InternalForm>,
    /// The step matrices the tube was computed with (for support bounds).
    pub propagator: Propagator,
    /// Initial shape `X0` (for support bounds).
    pub initial_shape: Mat,
}

/// Computes the tube of `problem` on `grid` along the good curves starting at `directions`.
/// Its internal approximations are kept as factors ([`InternalForm::Factors`]).
pub fn compute_tube(problem: &ReachProblem, grid: &TimeGrid, directions: &[Vector]) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, Some(InternalForm::Factors), usize::MAX, Storage::default())
}

/// One tube of [`compute_tubes`]: a problem and its initial directions.
pub type TubeJob<'a> = (&'a ReachProblem, &'a [Vector]);

/// The tubes of several problems on one grid, in order (internal approximations if
/// `with_internal`, in that form): [`compute_tube`] or [`compute_outer_tube`] of each, the same bits. When
/// there are at least as many tubes as threads (`worker_threads` of their work together),
/// each thread computes whole tubes, so that their set-up and storage run in parallel too and
/// every tube's memory stays with one core; else each tube is split over the threads by its
/// batches. The first error, in job order, is returned.
pub fn compute_tubes(
    jobs: &[TubeJob<'_>],
    grid: &TimeGrid,
    with_internal: Option<InternalForm>,
) -> Result<Vec<ReachTube>> {
    tubes_in(jobs, grid, with_internal, std::iter::repeat_with(Storage::default))
}

/// [`compute_tubes`] in the memory of `old` tubes, which it consumes (the first job's tube in
/// the first old tube's, and so on; jobs past them get new memory): the same bits. With the
/// system allocator, rounds that recompute tubes of the same size then write memory already
/// mapped: natively, a tube's first writes to fresh memory page-faulted for about 14% of a
/// one-thread quadrotor `solve` (mimalloc, which the CLI and the benchmarks use, keeps freed
/// memory mapped). In wasm the old tubes are only dropped: its allocator never returns memory,
/// so reuse gains nothing there, and its code cost the package 0.7 KB gzipped.
pub fn compute_tubes_reusing(
    jobs: &[TubeJob<'_>],
    grid: &TimeGrid,
    with_internal: Option<InternalForm>,
    old: Vec<ReachTube>,
) -> Result<Vec<ReachTube>> {
    if cfg!(target_arch = "wasm32") {
        drop(old);
        return compute_tubes(jobs, grid, with_internal);
    }
    let storages =
        old.into_iter().map(ReachTube::into_storage).chain(std::iter::repeat_with(Storage::default));
    tubes_in(jobs, grid, with_internal, storages)
}

fn tubes_in(
    jobs: &[TubeJob<'_>],
    grid: &TimeGrid,
    with_internal: Option<InternalForm>,
    storages: impl Iterator<Item = Storage>,
) -> Result<Vec<ReachTube>> {
    let one = |&(problem, directions): &TubeJob<'_>, threads: usize, storage: Storage| {
        compute_tube_parts(problem, grid, directions, with_internal, threads, storage)
    };
    let batches = jobs.iter().map(|(_, d)| d.len().div_ceil(LANES)).sum();
    let work = jobs.iter().map(|&(p, d)| tube_work(p.state_dim(), d.len(), grid, with_internal)).sum();
    let threads = worker_threads(batches, work);
    if threads <= 1 || jobs.len() < threads {
        return jobs.iter().zip(storages).map(|(job, storage)| one(job, usize::MAX, storage)).collect();
    }
    // The storage is reserved here and only written by the pool's threads: the tubes are freed
    // by this thread, whose allocator then has the memory for the next call.
    let reserved: Vec<_> = (jobs.iter().zip(storages))
        .map(|(job, storage)| (job, storage.reserved(job, grid, with_internal)))
        .collect();
    map_on_threads(reserved, threads, |(job, storage)| one(job, 1, storage)).into_iter().collect()
}

/// [`compute_tube`] without the internal approximations (`internal` is empty; the inner
/// accessors must not be called): what the verifier needs, at about half the cost.
pub fn compute_outer_tube(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, None, usize::MAX, Storage::default())
}

/// [`compute_outer_tube`] in the memory of the `old` tube, which it consumes (natively; see
/// [`compute_tubes_reusing`]): the same bits.
pub fn compute_outer_tube_reusing(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
    old: ReachTube,
) -> Result<ReachTube> {
    if cfg!(target_arch = "wasm32") {
        drop(old);
        return compute_outer_tube(problem, grid, directions);
    }
    compute_tube_parts(problem, grid, directions, None, usize::MAX, old.into_storage())
}

/// Memory for a tube's bulk storage, allocated (not yet written) by the thread that will free
/// it, or taken from a tube no longer needed; [`compute_tube_parts`] sizes and fills it.
#[derive(Debug, Default)]
struct Storage {
    good_curves: Vec<f64>,
    external: Vec<f64>,
    internal: Vec<f64>,
}

impl Storage {
    /// `self` emptied, with room for the tube of `job` (for its external shapes, room for every
    /// packed entry: the pattern is not known yet).
    fn reserved(
        self,
        &(problem, directions): &TubeJob<'_>,
        grid: &TimeGrid,
        with_internal: Option<InternalForm>,
    ) -> Self {
        let (n, samples) = (problem.state_dim(), grid.samples + 1);
        let external = shape_storage_len(n * (n + 1) / 2, directions.len(), samples);
        let internal = internal_storage_len(n, with_internal, directions.len(), samples);
        Storage {
            good_curves: emptied(self.good_curves, directions.len() * samples * n),
            external: emptied(self.external, external),
            internal: emptied(self.internal, internal),
        }
    }
}

/// Entries stored per internal shape in `form` (`None` without internal approximations).
fn internal_entries(n: usize, form: Option<InternalForm>) -> Option<usize> {
    form.map(|form| match form {
        InternalForm::Factors => n * n,
        InternalForm::Shapes => n * (n + 1) / 2,
    })
}

/// [`shape_storage_len`] of the internal shapes in `form` (0 without them).
fn internal_storage_len(n: usize, form: Option<InternalForm>, directions: usize, samples: usize) -> usize {
    internal_entries(n, form).map_or(0, |e| shape_storage_len(e, directions, samples))
}

/// Numbers in the lane-interleaved storage of `directions` shapes of `entries` stored entries
/// each at each of `samples` samples (whole batches of [`LANES`]).
fn shape_storage_len(entries: usize, directions: usize, samples: usize) -> usize {
    directions.div_ceil(LANES) * LANES * samples * entries
}

fn compute_tube_parts(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
    with_internal: Option<InternalForm>,
    max_threads: usize,
    storage: Storage,
) -> Result<ReachTube> {
    let n = problem.state_dim();
    let initial: Vec<Vector> = directions
        .iter()
        .enumerate()
        .map(|(i, l)| checked_direction(l, n).map_err(|e| e.at(&format!("directions[{i}]"))))
        .collect::<Result<_>>()?;
    let propagator = Propagator::new(problem, grid.step())?;
    let samples = grid.samples + 1;
    let external = shape_storage_len(propagator.kernel.pattern.len(), initial.len(), samples);
    let internal = internal_storage_len(n, with_internal, initial.len(), samples);
    let work = tube_work(n, initial.len(), grid, with_internal);
    let threads = worker_threads(initial.len().div_ceil(LANES), work).min(max_threads);
    // On one thread the batches append their shapes in storage order; on several each writes
    // its own part of storage sized beforehand. The good curves are always written in place.
    // Every stored number is written, so an old tube's numbers are left to be overwritten.
    let shape_storage = |v: Vec<f64>, len: usize| if threads <= 1 { emptied(v, len) } else { sized(v, len) };
    let mut tube = ReachTube {
        grid: *grid,
        n,
        direction_count: initial.len(),
        centers: centre_trajectory(problem, &propagator, grid),
        good_curves: sized(storage.good_curves, initial.len() * samples * n),
        external: shape_storage(storage.external, external),
        internal: if with_internal.is_some() {
            shape_storage(storage.internal, internal)
        } else {
            Vec::new()
        },
        internal_form: with_internal,
        initial_shape: problem.initial.shape().clone(),
        propagator,
    };
    let run = Run { threads, isa: Isa::detected() };
    let all_finite = if threads <= 1 {
        propagate_in_turn(&mut tube, problem, &initial, with_internal, run.isa)
    } else {
        propagate_all(&mut tube, problem, &initial, with_internal, run)
    };
    if tube.external.len() != external || tube.internal.len() != internal {
        return Err(Error::new(ErrorCode::Numerical, "internal error: the tube's storage was not filled"));
    }
    // Point sets leave the shapes finite however far unstable dynamics carry the centres.
    if !all_finite || !tube.centers.iter().all(|c| c.iter().all(|x| x.is_finite())) {
        return Err(Error::new(ErrorCode::Numerical, "the tube overflowed; shorten the horizon or the step"));
    }
    Ok(tube)
}

fn checked_direction(l: &Vector, n: usize) -> Result<Vector> {
    if l.len() != n {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("a direction must have {n} entries, got {}", l.len()),
        ));
    }
    check_finite(l.as_slice())?;
    unit(l).ok_or_else(|| Error::new(ErrorCode::OutOfRange, "a direction must be non-zero"))
}

fn centre_trajectory(problem: &ReachProblem, p: &Propagator, grid: &TimeGrid) -> Vec<Vector> {
    let mut c = problem.initial.center().clone();
    let mut out = vec![c.clone()];
    for step in 1..=grid.total_steps() {
        c = p.step_centre(&c);
        if step % grid.substeps == 0 {
            out.push(c.clone());
        }
    }
    out
}

/// Below this much work (stored numbers per kind, directions x samples x np, times
/// [`INTERNAL_WORK`] with the internal recursion) one thread does it all. Both paper scenarios'
/// outer tubes (quadrotor 331,650 numbers, fixed-wing 189,630) are above it: on their two
/// batches each, two threads took 0.21-0.39 against 0.39-0.40 ms (quadrotor, in an old tube's
/// memory) and 0.51-0.55 against 0.97-1.04 ms (fixed-wing), and `solve`, whose rounds compute
/// them one at a time, 16.8 against 18.7-22.3 ms (quadrotor) and 25.9-28.3 against 27.6-29.8 ms
/// (fixed-wing; medians of 150 calls, builds alternated, 2026-12-18). At 400,000, the earlier
/// value, neither was split: measured then with fresh storage zeroed before the batches, which
/// an old tube's memory no longer is ([`sized`]). Several aircraft's tubes together go to
/// [`compute_tubes`], which runs whole tubes per thread when there are enough of them.
const PARALLEL_MIN_WORK: usize = 150_000;

/// The work of a tube in the unit of [`PARALLEL_MIN_WORK`].
fn tube_work(n: usize, directions: usize, grid: &TimeGrid, with_internal: Option<InternalForm>) -> usize {
    let stored = directions * (grid.samples + 1) * n * (n + 1) / 2;
    stored * if with_internal.is_some() { INTERNAL_WORK } else { 1 }
}

/// How much more a stored number costs with the internal recursion than without (the
/// quadrotor's full tube takes about five times its outer one, the fixed-wing's twice).
const INTERNAL_WORK: usize = 3;

/// Runs every batch of [`LANES`] good curves into the tube's storage, on the machine's cores
/// when the tube is large (natively; wasm has one thread). Batches share nothing but the
/// read-only step matrices and write disjoint ranges, so the result does not depend on the
/// thread count. Returns whether every stored value is finite.
fn propagate_all(
    tube: &mut ReachTube,
    problem: &ReachProblem,
    initial: &[Vector],
    with_internal: Option<InternalForm>,
    Run { threads, isa }: Run,
) -> bool {
    let (n, samples) = (tube.n, tube.grid.samples + 1);
    let p = &tube.propagator;
    let (na, ni) = (p.kernel.pattern.len(), tube.stored_entries(ShapeKind::Internal));
    let grid = &tube.grid;
    let outputs = tube
        .good_curves
        .chunks_mut(LANES * samples * n)
        .zip(chunks_or_empty(&mut tube.external, LANES * samples * na, initial.len().div_ceil(LANES)))
        .zip(chunks_or_empty(&mut tube.internal, LANES * samples * ni, initial.len().div_ceil(LANES)));
    let jobs: Vec<_> = initial
        .chunks(LANES)
        .zip(outputs)
        .map(|(directions, ((good_curves, external), internal))| {
            let (external, internal) = (ShapeSink::Written(external), ShapeSink::Written(internal));
            let out = BatchOutput { good_curves, external, internal, samples, n, count: directions.len() };
            (directions, out)
        })
        .collect();
    let start = Start { shape: problem.initial.shape(), factor: &p.initial_factor };
    let steps = Steps { total: grid.total_steps(), substeps: grid.substeps };
    let run = |(directions, mut out): (&[Vector], BatchOutput<'_>)| {
        propagate_batch_with(isa, &p.kernel, start, steps, directions, &mut out, with_internal)
    };
    map_on_threads(jobs, threads, run).into_iter().fold(true, |a, b| a & b)
}

/// [`propagate_all`] on this thread, the batches in order, each appending its shapes to the
/// tube's (empty) storage: the storage is not zeroed first.
fn propagate_in_turn(
    tube: &mut ReachTube,
    problem: &ReachProblem,
    initial: &[Vector],
    with_internal: Option<InternalForm>,
    isa: Isa,
) -> bool {
    let (n, samples) = (tube.n, tube.grid.samples + 1);
    let p = &tube.propagator;
    let start = Start { shape: problem.initial.shape(), factor: &p.initial_factor };
    let steps = Steps { total: tube.grid.total_steps(), substeps: tube.grid.substeps };
    let mut all_finite = true;
    for (directions, good_curves) in
        initial.chunks(LANES).zip(tube.good_curves.chunks_mut(LANES * samples * n))
    {
        let mut out = BatchOutput {
            good_curves,
            external: ShapeSink::Appended(&mut tube.external),
            internal: ShapeSink::Appended(&mut tube.internal),
            samples,
            n,
            count: directions.len(),
        };
        all_finite &= propagate_batch_with(isa, &p.kernel, start, steps, directions, &mut out, with_internal);
    }
    all_finite
}

/// `v` emptied with room for `len` numbers, keeping its allocation when it has that room.
fn emptied(mut v: Vec<f64>, len: usize) -> Vec<f64> {
    v.clear();
    v.reserve_exact(len);
    v
}

/// How [`propagate_all`] runs the batches: on how many threads, with which vector instructions
/// (the same bits with every choice).
#[derive(Debug, Clone, Copy)]
struct Run {
    threads: usize,
    isa: Isa,
}

/// `count` chunks of `v` of `size`, or `count` empty slices when `v` is empty (no internals).
fn chunks_or_empty(v: &mut [f64], size: usize, count: usize) -> Vec<&mut [f64]> {
    if v.is_empty() {
        return (0..count).map(|_| <&mut [f64]>::default()).collect();
    }
    v.chunks_mut(size).collect()
}

/// Environment variable capping the threads natively (see [`thread_limit`]).
pub use super::parallel::THREADS_VARIABLE;

/// How many threads to run `batches` on for `work` (of one tube or of several together; see
/// [`PARALLEL_MIN_WORK`]).
fn worker_threads(batches: usize, work: usize) -> usize {
    if work < PARALLEL_MIN_WORK {
        return 1;
    }
    thread_limit().min(batches)
}

/// Where a tube's `p x p` blocks on some coordinates are ([`ReachTube::position_layout`]): the
/// blocks' packing and, per packed block entry, the slot of that entry in the tube's stored
/// external shapes ([`ABSENT`] for a structural zero).
#[derive(Debug, Clone)]
pub struct PositionLayout {
    packing: Arc<Packing>,
    at: Vec<usize>,
}

/// The external ellipsoids of one tube at one sample, projected on position (`p x p` blocks,
/// packed) with the world centre: the support along a position direction costs `D p^2`
/// instead of `D n^2`, which is what the searches for separating directions spend their time on.
/// The blocks are stored in groups of [`LANES`] directions, entry-major, so that one direction
/// `l` meets [`LANES`] shapes per multiply-add (each shape's sum keeps its order: the same bits as
/// one shape at a time).
pub struct PositionExternals {
    packing: Arc<Packing>,
    centre: Vector,
    /// `[group][packed entry][lane]`; a last, partial group repeats its last direction (as the
    /// storage's padding lanes do).
    groups: Vec<[f64; LANES]>,
    /// Number of directions (the groups alone do not say it when the blocks are `0 x 0`).
    directions: usize,
}

impl PositionExternals {
    /// Upper bound of the world support along position direction `l` (the least external one).
    pub fn support(&self, l: &Vector) -> f64 {
        let least = with_products(&self.packing, l.as_slice(), |ll| self.least_form(ll));
        l.dot(&self.centre) + root_of_least(least)
    }

    /// `-rho(-l | second) - rho(l | first)` from the externals: how far apart the two sets are
    /// along `l` at least (negative where they may overlap). The same value as the two
    /// [`Self::support`] calls, for one forming of the products of `l` (those of `-l` are the
    /// same numbers) and no negated copy of `l`: the verifier's searches evaluate this
    /// thousands of times per certificate.
    pub fn gap(first: &Self, second: &Self, l: &Vector) -> f64 {
        if first.packing.n != second.packing.n {
            return -second.support(&(-l)) - first.support(l);
        }
        let (first_least, second_least) =
            with_products(&first.packing, l.as_slice(), |ll| (first.least_form(ll), second.least_form(ll)));
        // `(-l) . c == -(l . c)` exactly: negating every product negates their rounded sum.
        let second_support = -l.dot(&second.centre) + root_of_least(second_least);
        let first_support = l.dot(&first.centre) + root_of_least(first_least);
        -second_support - first_support
    }

    /// `min_d l' X_d l` from the products `ll` of `l` (`+inf` for no shape).
    fn least_form(&self, ll: &[f64]) -> f64 {
        if ll.is_empty() {
            // `0 x 0` blocks: every form is 0, if there is a shape at all.
            return if self.directions == 0 { f64::INFINITY } else { 0.0 };
        }
        least_lane_form(&self.groups, ll)
    }
}

/// The `(position, slot)` pairs of the entries of a full matrix that a packed block stores
/// (`slots` from [`ReachTube::full_slots`], [`ABSENT`] entries left out).
fn present_slots(slots: &[usize]) -> Vec<(usize, usize)> {
    slots.iter().enumerate().filter(|&(_, &s)| s != ABSENT).map(|(p, &s)| (p, s)).collect()
}

/// Lane `t` of a packed lane block as a full matrix into `shape`, at the `present` positions
/// alone: the others, the structural zeros, must hold zeros already. In a buffer reused over
/// the samples they are written once, not at every shape (the package's `reach` unpacks 2.4 M
/// numbers into its arrays).
fn unpack_lane(shape: &mut [f64], block: &[f64], present: &[(usize, usize)], t: usize) {
    for &(p, s) in present {
        shape[p] = block[s * LANES + t];
    }
}

/// The least half-width from the least quadratic form (`+inf` for no shape): sqrt is
/// increasing, so the least square root is the root of the least form.
fn root_of_least(least: f64) -> f64 {
    if least == f64::INFINITY {
        least
    } else {
        clamped(least).sqrt()
    }
}

/// Which of a tube's two kinds of shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// The external (outer) ellipsoids.
    External,
    /// The internal (inner) ellipsoids.
    Internal,
}

/// Accessors take a direction index `d < direction_count`, a sample index
/// `k < sample_count()` and directions `l` of the state dimension; they panic otherwise (the
/// indices come from the tube itself; the JS API validates what users pass before calling).
impl ReachTube {
    /// The tube's bulk memory, for another tube to be computed in.
    fn into_storage(self) -> Storage {
        Storage { good_curves: self.good_curves, external: self.external, internal: self.internal }
    }

    /// Number of samples (`grid.samples + 1`).
    pub fn sample_count(&self) -> usize {
        self.grid.samples + 1
    }

    /// Where direction `d`'s shape of `kind` at sample `k` is stored: the start of its lane
    /// block ([`Self::stored_entries`] times [`LANES`] numbers, entry-major) and its lane; the
    /// entry in slot `s` ([`Self::slot`]) is at `start + s * LANES + lane`.
    pub fn shape_lanes(&self, kind: ShapeKind, d: usize, k: usize) -> (usize, usize) {
        let block = self.stored_entries(kind) * LANES;
        ((d / LANES * self.sample_count() + k) * block, d % LANES)
    }

    /// Entries stored per shape of `kind`: the external pattern's; the `n^2` of a factor or the
    /// `np` of a packed internal shape.
    pub fn stored_entries(&self, kind: ShapeKind) -> usize {
        match kind {
            ShapeKind::External => self.propagator.kernel.pattern.len(),
            ShapeKind::Internal => internal_entries(self.n, self.internal_form).unwrap_or(0),
        }
    }

    /// The slot of packed entry `e` in a packed block of `kind` ([`Self::packed_block`];
    /// [`ABSENT`] for a structural zero of the external pattern, which is not stored).
    pub fn slot(&self, kind: ShapeKind, e: usize) -> usize {
        match kind {
            ShapeKind::External => self.propagator.kernel.pattern.slots[e],
            ShapeKind::Internal => e,
        }
    }

    /// The [`Self::slot`] of each packed entry in `packed` (plain loops here and below: the
    /// size-optimised package kept a copy of the iterator adapters per use).
    fn slots_of(&self, kind: ShapeKind, packed: &[usize]) -> Vec<usize> {
        let mut slots = packed.to_vec();
        for e in &mut slots {
            *e = self.slot(kind, *e);
        }
        slots
    }

    /// For each entry of a full column-major `n x n` matrix, its slot in a packed block of
    /// `kind` ([`Self::packed_block`]; [`ABSENT`]: a zero).
    pub fn full_slots(&self, kind: ShapeKind) -> Vec<usize> {
        self.slots_of(kind, &self.propagator.kernel.packing.full_to_packed)
    }

    /// `f` of the non-zero products of `l` with the slots of a stored shape of `kind` (see
    /// [`super::lanes::Packing::nonzero_products_into`]).
    fn with_products_of<T>(&self, kind: ShapeKind, l: &Vector, f: impl FnOnce(&[(usize, f64)]) -> T) -> T {
        let np = self.propagator.kernel.packing.len();
        with_product_scratch(np, |out| self.products_into(kind, l.as_slice(), out), f)
    }

    /// The products of [`Self::with_products_of`] into `out` (at least `np` long); returns how
    /// many.
    fn products_into(&self, kind: ShapeKind, l: &[f64], out: &mut [(usize, f64)]) -> usize {
        let kernel = &self.propagator.kernel;
        match kind {
            ShapeKind::External => kernel.pattern.nonzero_products_into(out, l),
            ShapeKind::Internal => kernel.packing.nonzero_products_into(out, l),
        }
    }

    fn storage(&self, kind: ShapeKind) -> &[f64] {
        match kind {
            ShapeKind::External => &self.external,
            ShapeKind::Internal => &self.internal,
        }
    }

    /// The external shapes' lane blocks of sample `k`, for the kernels' per-sample passes.
    pub fn external_sample_blocks(&self, k: usize) -> SampleBlocks<'_> {
        let block = self.stored_entries(ShapeKind::External) * LANES;
        SampleBlocks {
            storage: &self.external,
            first: k * block,
            stride: self.sample_count() * block,
            batches: self.direction_count.div_ceil(LANES),
        }
    }

    /// The stored lane block of batch `b` at sample `k` (`[stored entry][LANES]`).
    fn stored_block(&self, kind: ShapeKind, b: usize, k: usize) -> &[f64] {
        let block = self.stored_entries(kind) * LANES;
        &self.storage(kind)[(b * self.sample_count() + k) * block..][..block]
    }

    /// The packed lane block of batch `b` at sample `k` (`[slot][LANES]`, [`Self::slot`]): the
    /// stored one, or for internal shapes kept as factors `M M'` formed from them (the bits of
    /// [`InternalForm::Shapes`]).
    pub fn packed_block(&self, kind: ShapeKind, b: usize, k: usize) -> Cow<'_, [f64]> {
        let stored = self.stored_block(kind, b, k);
        match (kind, self.internal_form) {
            (ShapeKind::External, _) | (ShapeKind::Internal, Some(InternalForm::Shapes) | None) => {
                Cow::Borrowed(stored)
            }
            (ShapeKind::Internal, Some(InternalForm::Factors)) => {
                let packing = &self.propagator.kernel.packing;
                let mut gram = vec![0.0; packing.len() * LANES];
                packing.gram(&mut gram, stored);
                Cow::Owned(gram)
            }
        }
    }

    /// The packed lane blocks of sample `k`, one per batch of [`LANES`] directions, in order.
    fn sample_blocks(&self, kind: ShapeKind, k: usize) -> impl Iterator<Item = Cow<'_, [f64]>> + '_ {
        (0..self.direction_count.div_ceil(LANES)).map(move |b| self.packed_block(kind, b, k))
    }

    /// The packed shape of direction `d` at sample `k` (a copy: the storage interleaves lanes).
    pub fn packed_shape(&self, kind: ShapeKind, d: usize, k: usize) -> Vec<f64> {
        let (block, lane) = (self.packed_block(kind, d / LANES, k), d % LANES);
        let mut shape = vec![0.0; self.propagator.kernel.packing.len()];
        for (e, x) in shape.iter_mut().enumerate() {
            let s = self.slot(kind, e);
            if s != ABSENT {
                *x = block[s * LANES + lane];
            }
        }
        shape
    }

    /// Every shape of `kind` as full column-major matrices, `[direction][sample][n * n]`
    /// (empty for the internal shapes of an outer-only tube), unpacked a batch of [`LANES`]
    /// directions per task on at most `threads` threads ([`map_on_threads`]; the same bits on
    /// any number).
    pub fn full_shapes(&self, kind: ShapeKind, threads: usize) -> Vec<f64> {
        if self.storage(kind).is_empty() {
            return Vec::new();
        }
        let run = self.sample_count() * self.n * self.n;
        let present = present_slots(&self.full_slots(kind));
        // Zeros where the structural zeros go, never written over.
        let mut out = vec![0.0; self.direction_count * run];
        let batches: Vec<_> = out.chunks_mut(LANES * run).enumerate().collect();
        map_on_threads(batches, threads, |(b, shapes)| self.unpack_batch(kind, b, &present, shapes));
        out
    }

    /// Batch `b`'s shapes of `kind` as full matrices into `shapes` (its directions' runs of
    /// samples, in order), at the `present` positions alone. Every lane block is read once,
    /// each of its lanes written from there (reading one direction's shapes across the samples
    /// would fetch every block once per lane).
    fn unpack_batch(&self, kind: ShapeKind, b: usize, present: &[(usize, usize)], shapes: &mut [f64]) {
        let (nn, samples) = (self.n * self.n, self.sample_count());
        for k in 0..samples {
            let block = self.packed_block(kind, b, k);
            for (t, run) in shapes.chunks_exact_mut(samples * nn).enumerate() {
                unpack_lane(&mut run[k * nn..][..nn], &block, present, t);
            }
        }
    }

    /// The external shape for direction `d` at sample `k`, packed (a copy).
    pub fn external_packed(&self, d: usize, k: usize) -> Vec<f64> {
        self.packed_shape(ShapeKind::External, d, k)
    }

    /// The internal shape for direction `d` at sample `k`, packed (a copy).
    pub fn internal_packed(&self, d: usize, k: usize) -> Vec<f64> {
        self.packed_shape(ShapeKind::Internal, d, k)
    }

    /// The external shape for direction `d` at sample `k`, unpacked.
    pub fn external_shape(&self, d: usize, k: usize) -> Mat {
        unpack(&self.external_packed(d, k), &self.propagator.kernel.packing)
    }

    /// The internal shape for direction `d` at sample `k`, unpacked.
    pub fn internal_shape(&self, d: usize, k: usize) -> Mat {
        unpack(&self.internal_packed(d, k), &self.propagator.kernel.packing)
    }

    /// `l' X l` for the shape of direction `d` at sample `k` (no copy; the bits of
    /// [`super::lanes::packed_quad_form`] on the packed shape).
    fn quad_form(&self, kind: ShapeKind, d: usize, k: usize, l: &Vector) -> f64 {
        let (block, lane) = (self.packed_block(kind, d / LANES, k), d % LANES);
        self.with_products_of(kind, l, |products| {
            products.iter().map(|&(s, p)| block[s * LANES + lane] * p).sum()
        })
    }

    /// `sqrt(l' X l)` for the external shape of direction `d` at sample `k` (no copy).
    pub fn external_half_width(&self, d: usize, k: usize, l: &Vector) -> f64 {
        clamped(self.quad_form(ShapeKind::External, d, k, l)).sqrt()
    }

    /// The quadratic forms `l' X_d l` of every direction `d` at sample `k`, in order, `LANES`
    /// shapes at a time (the products of `l` formed once).
    fn quad_forms(&self, kind: ShapeKind, k: usize, l: &Vector) -> Vec<f64> {
        self.with_products_of(kind, l, |products| {
            let mut forms = Vec::with_capacity(self.direction_count.div_ceil(LANES) * LANES);
            for block in self.sample_blocks(kind, k) {
                forms.extend_from_slice(&block_sparse_forms(&block, products));
            }
            forms.truncate(self.direction_count);
            forms
        })
    }

    /// [`Self::external_half_width`] of every direction `d` at sample `k`, in order (the products
    /// of `l` formed once).
    pub fn external_half_widths(&self, k: usize, l: &Vector) -> Vec<f64> {
        let mut widths = self.quad_forms(ShapeKind::External, k, l);
        for w in &mut widths {
            *w = clamped(*w).sqrt();
        }
        widths
    }

    /// `sqrt(l' X l)` for the internal shape of direction `d` at sample `k` (no copy).
    pub fn internal_half_width(&self, d: usize, k: usize, l: &Vector) -> f64 {
        clamped(self.quad_form(ShapeKind::Internal, d, k, l)).sqrt()
    }

    /// [`Self::internal_half_width`] of every direction `d` at sample `k`, in order.
    pub fn internal_half_widths(&self, k: usize, l: &Vector) -> Vec<f64> {
        let mut widths = self.quad_forms(ShapeKind::Internal, k, l);
        for w in &mut widths {
            *w = clamped(*w).sqrt();
        }
        widths
    }

    /// Entry `(i, i)` of the external shape of direction `d` at sample `k`.
    pub fn external_variance(&self, d: usize, k: usize, i: usize) -> f64 {
        let (start, lane) = self.shape_lanes(ShapeKind::External, d, k);
        match self.slot(ShapeKind::External, self.propagator.kernel.packing.diagonal[i]) {
            ABSENT => 0.0,
            s => self.external[start + s * LANES + lane],
        }
    }

    /// Every external shape's diagonal, `[direction][sample][i]`: [`Self::external_variance`]
    /// for all `(d, k, i)`, read in storage order.
    pub fn external_diagonals(&self) -> Vec<f64> {
        let (n, samples) = (self.n, self.sample_count());
        let mut out = vec![0.0; self.direction_count * samples * n];
        let slots = self.diagonal_slots();
        for k in 0..samples {
            for (b, block) in self.sample_blocks(ShapeKind::External, k).enumerate() {
                let lanes = (self.direction_count - b * LANES).min(LANES);
                // A structural zero on the diagonal stays 0 in `out`.
                for (i, &s) in slots.iter().enumerate().filter(|(_, &s)| s != ABSENT) {
                    let values = &block[s * LANES..s * LANES + lanes];
                    for (t, &v) in values.iter().enumerate() {
                        out[((b * LANES + t) * samples + k) * n + i] = v;
                    }
                }
            }
        }
        out
    }

    /// The slots of the diagonal entries in a stored external shape, in row order ([`ABSENT`]
    /// for a structural zero), for [`reachguard_kernels::lanes`]' per-sample passes.
    pub fn diagonal_slots(&self) -> Vec<usize> {
        self.slots_of(ShapeKind::External, &self.propagator.kernel.packing.diagonal)
    }

    /// The good-curve direction `l_k` of direction `d` (unit).
    pub fn direction(&self, d: usize, k: usize) -> Vector {
        let o = (d * self.sample_count() + k) * self.n;
        Vector::from_column_slice(&self.good_curves[o..o + self.n])
    }

    /// The external ellipsoid of direction `d` at sample `k`.
    pub fn external_ellipsoid(&self, d: usize, k: usize) -> Ellipsoid {
        Ellipsoid::from_parts_unchecked(self.centers[k].clone(), self.external_shape(d, k))
    }

    /// The internal ellipsoid of direction `d` at sample `k`.
    pub fn internal_ellipsoid(&self, d: usize, k: usize) -> Ellipsoid {
        Ellipsoid::from_parts_unchecked(self.centers[k].clone(), self.internal_shape(d, k))
    }

    /// Rigorous upper bound on `rho(l | R(t_k))`, from the per-step outer sets (DESIGN.md §2).
    pub fn support_upper_bound(&self, l: &Vector, k: usize) -> f64 {
        let steps = k * self.grid.substeps;
        l.dot(&self.centers[k]) + self.propagator.half_width_upper_bound(&self.initial_shape, l, steps)
    }

    /// Upper bound on `rho(l | R(t_k))` from the external ellipsoids alone (each is an outer set by
    /// construction): the least of their supports. Cost `O(directions n^2)`.
    pub fn external_support(&self, l: &Vector, k: usize) -> f64 {
        self.least_external_support(l, k).0
    }

    /// [`ReachTube::external_support`] and the direction index of the external attaining it
    /// (the first of equals).
    pub fn least_external_support(&self, l: &Vector, k: usize) -> (f64, usize) {
        let (least, d) = self.with_products_of(ShapeKind::External, l, |products| {
            let mut best = (f64::INFINITY, 0);
            for (b, block) in self.sample_blocks(ShapeKind::External, k).enumerate() {
                let forms = block_sparse_forms(&block, products);
                let lanes = (self.direction_count - b * LANES).min(LANES);
                for (t, &q) in forms[..lanes].iter().enumerate() {
                    if q < best.0 {
                        best = (q, b * LANES + t);
                    }
                }
            }
            best
        });
        (l.dot(&self.centers[k]) + root_of_least(least), d)
    }

    /// Upper bound on `rho(l | R(t_k))` from the outer tube: the least of the external supports
    /// and the rigorous bound. Every term bounds the true support, so the minimum does too.
    pub fn outer_support(&self, l: &Vector, k: usize) -> f64 {
        self.external_support(l, k).min(self.support_upper_bound(l, k))
    }

    /// The external shapes at sample `k` restricted to the coordinates `axes`, with `centre` (the
    /// world centre on those axes), for cheap supports along directions in that subspace.
    pub fn position_externals(&self, k: usize, axes: &[usize], centre: Vector) -> PositionExternals {
        self.position_externals_in(k, &self.position_layout(axes), centre)
    }

    /// Where this tube's blocks on the coordinates `axes` are, for
    /// [`Self::position_externals_in`] at every sample.
    pub fn position_layout(&self, axes: &[usize]) -> PositionLayout {
        let block = Packing::new(axes.len());
        let full_slots = self.full_slots(ShapeKind::External);
        let at = block.entries.iter().map(|&(i, j)| full_slots[axes[j] * self.n + axes[i]]).collect();
        PositionLayout { packing: Arc::new(block), at }
    }

    /// [`Self::position_externals`] with the blocks' `layout` from [`Self::position_layout`]
    /// (the verifier asks at every sample of both aircraft, each search step many times).
    pub fn position_externals_in(
        &self,
        k: usize,
        layout: &PositionLayout,
        centre: Vector,
    ) -> PositionExternals {
        // A group is a batch's lanes as stored: a last, partial batch's extra lanes repeat its last
        // direction, which leaves the least form as it is.
        let mut groups = Vec::new();
        gather_entries(self.external_sample_blocks(k), &layout.at, &mut groups);
        PositionExternals {
            packing: Arc::clone(&layout.packing),
            centre,
            groups,
            directions: self.direction_count,
        }
    }

    /// Lower bound on `rho(l | R(t_k))` from the inner tube: the largest internal support.
    pub fn inner_support(&self, l: &Vector, k: usize) -> f64 {
        let centre = l.dot(&self.centers[k]);
        centre + self.internal_half_widths(k, l).into_iter().fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};
    use reachguard_kernels::lanes::packed_quad_form;

    /// Every way of keeping (or not) the internal approximations.
    const FORMS: [Option<InternalForm>; 3] = [Some(InternalForm::Factors), Some(InternalForm::Shapes), None];

    #[test]
    fn outer_only_tubes_have_the_same_externals_and_no_internals() {
        let mut s = parse_scenario(include_str!("../../scenarios/fixedwing-pair.json")).unwrap();
        s.samples = 30;
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let full = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let outer = compute_outer_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        assert_eq!(outer.external, full.external);
        assert_eq!(outer.good_curves, full.good_curves);
        assert!(outer.internal.is_empty());
        // The internal shapes as their `n x n` factors.
        let samples = prepared.grid.samples + 1;
        assert_eq!(full.internal.len(), shape_storage_len(full.n * full.n, a.directions.len(), samples));
    }

    #[test]
    fn tubes_computed_together_are_the_tubes_computed_one_by_one_in_order() {
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let [a, b] = [&prepared.aircraft[0], &prepared.aircraft[1]];
        // Three jobs on two threads: one thread computes two tubes, and the order is restored.
        let jobs: Vec<TubeJob<'_>> =
            [a, b, a].iter().map(|x| (&x.problem, x.directions.as_slice())).collect();
        for with_internal in FORMS {
            let together = compute_tubes(&jobs, &prepared.grid, with_internal).unwrap();
            for (tube, &(problem, directions)) in together.iter().zip(&jobs) {
                let alone = compute_tube_parts(
                    problem,
                    &prepared.grid,
                    directions,
                    with_internal,
                    1,
                    Storage::default(),
                )
                .unwrap();
                assert!(tube.external == alone.external && tube.internal == alone.internal);
                assert!(tube.good_curves == alone.good_curves && tube.centers == alone.centers);
            }
        }
        let mut bad = prepared.aircraft[1].directions.clone();
        bad[0] = Vector::zeros(bad[0].len());
        let jobs = [jobs[0], (&b.problem, bad.as_slice())];
        let e = compute_tubes(&jobs, &prepared.grid, Some(InternalForm::Factors)).unwrap_err();
        assert_eq!(e.path, "directions[0]");
    }

    #[test]
    fn tubes_computed_in_the_memory_of_old_ones_are_the_fresh_tubes() {
        let quadrotor =
            prepare(&parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap());
        let fixedwing =
            prepare(&parse_scenario(include_str!("../../scenarios/fixedwing-pair.json")).unwrap());
        let (quadrotor, fixedwing) = (quadrotor.unwrap(), fixedwing.unwrap());
        let jobs: Vec<TubeJob<'_>> =
            quadrotor.aircraft.iter().map(|x| (&x.problem, x.directions.as_slice())).collect();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for with_internal in FORMS {
            let fresh = compute_tubes(&jobs, &quadrotor.grid, with_internal).unwrap();
            // Old tubes of other sizes (smaller, larger, with and without internals), their
            // numbers spoilt: nothing of them may show through.
            let w = &fixedwing.aircraft[0];
            let mut old = vec![
                compute_outer_tube(&w.problem, &fixedwing.grid, &w.directions).unwrap(),
                compute_tube(&w.problem, &fixedwing.grid, &w.directions).unwrap(),
                compute_tube(jobs[0].0, &quadrotor.grid, jobs[0].1).unwrap(),
            ];
            for t in &mut old {
                for v in [&mut t.external, &mut t.internal, &mut t.good_curves] {
                    v.fill(f64::NAN);
                }
            }
            let spare = old.pop().unwrap();
            let reused = compute_tubes_reusing(&jobs, &quadrotor.grid, with_internal, old).unwrap();
            for (r, f) in reused.iter().zip(&fresh) {
                assert_eq!(bits(&r.external), bits(&f.external));
                assert_eq!(bits(&r.internal), bits(&f.internal));
                assert_eq!(bits(&r.good_curves), bits(&f.good_curves));
            }
            let one = compute_outer_tube_reusing(jobs[1].0, &quadrotor.grid, jobs[1].1, spare).unwrap();
            let alone = compute_outer_tube(jobs[1].0, &quadrotor.grid, jobs[1].1).unwrap();
            assert!(bits(&one.external) == bits(&alone.external) && one.internal.is_empty());
            assert_eq!(bits(&one.good_curves), bits(&alone.good_curves));
        }
    }

    #[test]
    fn the_tube_does_not_depend_on_the_thread_count() {
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let unit: Vec<Vector> = a.directions.iter().map(|l| checked_direction(l, tube.n).unwrap()).collect();
        // The storage spoilt first: the batches must write every number of it (`sized`).
        let on = |threads: usize| {
            let mut t = tube.clone();
            t.external.fill(f64::NAN);
            t.internal.fill(f64::NAN);
            t.good_curves.fill(f64::NAN);
            let run = Run { threads, isa: Isa::detected() };
            assert!(propagate_all(&mut t, &a.problem, &unit, tube.internal_form, run));
            t
        };
        let (one, three) = (on(1), on(3));
        assert!(one.external == three.external && one.internal == three.internal);
        assert!(one.good_curves == three.good_curves);
        assert!(one.external == tube.external && one.internal == tube.internal);
        // In turn, the batches appending to empty storage: the same numbers, zeros included.
        let mut appended = tube.clone();
        appended.external = emptied(std::mem::take(&mut appended.external), three.external.len());
        appended.internal = emptied(std::mem::take(&mut appended.internal), three.internal.len());
        appended.good_curves.fill(f64::NAN);
        assert!(propagate_in_turn(&mut appended, &a.problem, &unit, tube.internal_form, Isa::detected()));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&appended.external), bits(&three.external));
        assert_eq!(bits(&appended.internal), bits(&three.internal));
        assert_eq!(bits(&appended.good_curves), bits(&three.good_curves));
    }

    #[test]
    fn every_instruction_set_gives_the_baselines_bits() {
        for text in [
            include_str!("../../scenarios/quadrotor-pair.json"),
            include_str!("../../scenarios/fixedwing-pair.json"),
        ] {
            let mut s = parse_scenario(text).unwrap();
            s.samples = 60;
            let prepared = prepare(&s).unwrap();
            for (a, form) in prepared.aircraft.iter().zip([InternalForm::Factors, InternalForm::Shapes]) {
                let jobs = [(&a.problem, a.directions.as_slice())];
                let tube = compute_tubes(&jobs, &prepared.grid, Some(form)).unwrap().remove(0);
                let unit: Vec<Vector> =
                    a.directions.iter().map(|l| checked_direction(l, tube.n).unwrap()).collect();
                let with = |isa: Isa| {
                    let mut t = tube.clone();
                    for v in [&mut t.external, &mut t.internal, &mut t.good_curves] {
                        v.fill(f64::NAN);
                    }
                    assert!(propagate_all(&mut t, &a.problem, &unit, Some(form), Run { threads: 1, isa }));
                    [t.external, t.internal, t.good_curves]
                };
                let bits =
                    |v: &[Vec<f64>; 3]| -> Vec<u64> { v.iter().flatten().map(|x| x.to_bits()).collect() };
                let baseline = bits(&with(Isa::Baseline));
                // Only the instruction sets this CPU has are compared (`available` falls back).
                for isa in Isa::ALL.into_iter().filter(|isa| isa.is_supported()) {
                    assert!(bits(&with(isa)) == baseline, "{isa:?} differs from the baseline");
                }
            }
        }
    }

    #[test]
    fn the_pattern_kernel_gives_the_dense_kernels_bits() {
        use reachguard_kernels::pattern::{Sandwich, SymmetricPattern};
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 40;
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let tube = compute_outer_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let kernel = &tube.propagator.kernel;
        // The x, y and z chains (4 + 4 + 2 states) are decoupled: 10 + 10 + 3 entries.
        assert_eq!(kernel.pattern.len(), 23);
        let mut dense = tube.clone();
        let k = &mut dense.propagator.kernel;
        k.pattern = SymmetricPattern::dense(&k.packing);
        k.sandwich = Sandwich::compile(&k.phi_rows, &k.pattern, &k.packing);
        k.outer_active = dense.propagator.outer_parts.iter().map(|w| k.pattern.gather(w)).collect();
        // The dense kernel stores every packed entry; the pattern's tube only its 23.
        let samples = tube.sample_count();
        dense.external = vec![f64::NAN; shape_storage_len(k.packing.len(), tube.direction_count, samples)];
        assert!(dense.external.len() > tube.external.len());
        let unit: Vec<Vector> = a.directions.iter().map(|l| checked_direction(l, tube.n).unwrap()).collect();
        assert!(propagate_all(&mut dense, &a.problem, &unit, None, Run { threads: 1, isa: Isa::Baseline }));
        let bits = |t: &ReachTube, d, k| -> Vec<u64> {
            t.packed_shape(ShapeKind::External, d, k).iter().map(|v| v.to_bits()).collect()
        };
        for d in 0..tube.direction_count {
            for k in 0..samples {
                assert_eq!(bits(&dense, d, k), bits(&tube, d, k), "direction {d} sample {k}");
            }
        }
        // The entries off the pattern are exact zeros in the dense kernel too.
        let slots = &tube.propagator.kernel.pattern.slots;
        let off: Vec<usize> = (0..slots.len()).filter(|&e| slots[e] == ABSENT).collect();
        assert_eq!(off.len(), 55 - 23);
        assert!(off.iter().all(|&e| dense.packed_shape(ShapeKind::External, 7, 20)[e].to_bits() == 0));
    }

    #[test]
    fn packed_accessors_match_the_unpacked_shapes() {
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 10;
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[1];
        let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let l = Vector::from_fn(tube.n, |i, _| (i as f64 * 0.7).sin() + 0.1);
        for (d, k) in [(0, 0), (3, 7), (29, 10)] {
            let (x, m) = (tube.external_shape(d, k), tube.internal_shape(d, k));
            assert_eq!(x, x.transpose());
            assert!(
                (tube.external_half_width(d, k, &l) - crate::linalg::sqrt_quad_form(&x, &l)).abs() < 1e-12
            );
            assert!(
                (tube.internal_half_width(d, k, &l) - crate::linalg::sqrt_quad_form(&m, &l)).abs() < 1e-12
            );
            assert_eq!(tube.external_variance(d, k, 4), x[(4, 4)]);
        }
    }

    #[test]
    fn internal_factors_read_as_the_shapes_formed_in_the_recursion() {
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 12;
        let prepared = prepare(&s).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for a in &prepared.aircraft {
            let jobs = [(&a.problem, a.directions.as_slice())];
            let [factors, shapes] = [InternalForm::Factors, InternalForm::Shapes]
                .map(|form| compute_tubes(&jobs, &prepared.grid, Some(form)).unwrap().remove(0));
            let n = factors.n;
            assert_eq!(factors.stored_entries(ShapeKind::Internal), n * n);
            assert_eq!(shapes.stored_entries(ShapeKind::Internal), n * (n + 1) / 2);
            assert!(factors.internal.len() > shapes.internal.len());
            assert_eq!(bits(&factors.external), bits(&shapes.external));
            assert_eq!(bits(&factors.good_curves), bits(&shapes.good_curves));
            assert_eq!(
                bits(&factors.full_shapes(ShapeKind::Internal, 1)),
                bits(&shapes.full_shapes(ShapeKind::Internal, 1))
            );
            for k in [0, 7, factors.sample_count() - 1] {
                let l = Vector::from_fn(
                    n,
                    |i, _| if i % 4 == 1 { 0.0 } else { (i as f64 * 1.3 + k as f64).sin() },
                );
                assert_eq!(
                    bits(&factors.internal_half_widths(k, &l)),
                    bits(&shapes.internal_half_widths(k, &l))
                );
                for d in 0..factors.direction_count {
                    let (f, s) = (factors.internal_packed(d, k), shapes.internal_packed(d, k));
                    assert_eq!(bits(&f), bits(&s), "direction {d} sample {k}");
                    assert_eq!(
                        factors.internal_half_width(d, k, &l).to_bits(),
                        shapes.internal_half_width(d, k, &l).to_bits()
                    );
                }
            }
        }
    }

    #[test]
    fn the_lane_blocks_give_the_per_shape_values_bit_for_bit() {
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 12;
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        // 30 directions: the last batch is partial with 8 lanes and with 16.
        assert_ne!(a.directions.len() % LANES, 0);
        let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let (n, samples, count) = (tube.n, tube.sample_count(), tube.direction_count);
        let packing = &tube.propagator.kernel.packing;
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for kind in [ShapeKind::External, ShapeKind::Internal] {
            let mut expected = Vec::new();
            for d in 0..count {
                for k in 0..samples {
                    let packed = tube.packed_shape(kind, d, k);
                    expected.extend(packing.full_to_packed.iter().map(|&e| packed[e]));
                }
            }
            // Any number of threads gives the same numbers in the same places.
            for threads in [1, 2, 3] {
                assert_eq!(bits(&tube.full_shapes(kind, threads)), bits(&expected), "{threads} threads");
            }
        }
        // The padding lanes of the last batch repeat its last direction.
        let (start, lane) = tube.shape_lanes(ShapeKind::External, count - 1, 4);
        for t in lane + 1..LANES {
            for s in 0..tube.stored_entries(ShapeKind::External) {
                assert_eq!(tube.external[start + s * LANES + t], tube.external[start + s * LANES + lane]);
            }
        }
        let diagonals = tube.external_diagonals();
        for k in [0, 5, samples - 1] {
            let l =
                Vector::from_fn(n, |i, _| if i % 3 == 0 { 0.0 } else { (i as f64 * 0.9 + k as f64).cos() });
            let forms: Vec<f64> = (0..count)
                .map(|d| packed_quad_form(&tube.external_packed(d, k), packing, l.as_slice()).max(0.0).sqrt())
                .collect();
            assert_eq!(bits(&tube.external_half_widths(k, &l)), bits(&forms));
            let (least, at) =
                forms
                    .iter()
                    .enumerate()
                    .fold((f64::INFINITY, 0), |b, (d, &w)| if w < b.0 { (w, d) } else { b });
            let (support, d) = tube.least_external_support(&l, k);
            assert_eq!((support.to_bits(), d), ((l.dot(&tube.centers[k]) + least).to_bits(), at));
            let inner: Vec<f64> = (0..count)
                .map(|d| packed_quad_form(&tube.internal_packed(d, k), packing, l.as_slice()).max(0.0).sqrt())
                .collect();
            assert_eq!(bits(&tube.internal_half_widths(k, &l)), bits(&inner));
            for d in [0, count / 2, count - 1] {
                for i in 0..n {
                    assert_eq!(diagonals[(d * samples + k) * n + i], tube.external_variance(d, k, i));
                    assert_eq!(
                        tube.external_variance(d, k, i),
                        tube.external_packed(d, k)[packing.diagonal[i]]
                    );
                }
            }
        }
    }

    #[test]
    fn position_supports_and_the_rigorous_bound_match_their_dense_forms() {
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 12;
        // Two groups of directions, the second partial.
        s.directions.count = Some(LANES + 5);
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let axes = &a.model.position_axes;
        let centre = Vector::from_vec(vec![1.0, -2.0, 0.5]);
        for k in [0, 5, 12] {
            let externals = tube.position_externals(k, axes, centre.clone());
            for l in [[1.0, 0.0, 0.0], [0.6, -0.8, 0.0], [0.2, 0.3, -0.93]] {
                let l = Vector::from_column_slice(&l);
                let least = (0..tube.direction_count)
                    .map(|d| {
                        let x = tube.external_shape(d, k).select_rows(axes).select_columns(axes);
                        crate::linalg::sqrt_quad_form(&x, &l)
                    })
                    .fold(f64::INFINITY, f64::min);
                let got = externals.support(&l);
                assert!((got - (l.dot(&centre) + least)).abs() < 1e-14, "sample {k}: {got}");
                // The gap to another tube's externals is the two supports' value, to the bit.
                let other = tube.position_externals(12 - k, axes, -centre.clone());
                let gap = PositionExternals::gap(&externals, &other, &l);
                assert_eq!(gap.to_bits(), (-other.support(&(-&l)) - externals.support(&l)).to_bits());
            }
            // The rigorous bound, as its formula reads, with dense products.
            let p = &tube.propagator;
            let l = Vector::from_fn(tube.n, |i, _| (i as f64 * 0.9).cos());
            let steps = k * prepared.grid.substeps;
            let mut v = l.clone();
            let mut want = 0.0;
            for _ in 0..steps {
                want += p.outer_parts.iter().map(|w| crate::linalg::sqrt_quad_form(w, &v)).sum::<f64>();
                v = &p.phi_t * &v;
            }
            want += crate::linalg::sqrt_quad_form(&tube.initial_shape, &v);
            let got = p.half_width_upper_bound(&tube.initial_shape, &l, steps);
            assert!((got - want).abs() < 1e-13 * want, "sample {k}: {got} vs {want}");
        }
    }
}
