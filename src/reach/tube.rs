//! External and internal ellipsoidal tubes along good curves (DESIGN.md §2).
//!
//! For each initial direction `l_0` the good curve is `l_{k+1} = Phi^{-T} l_k`, renormalised at
//! every step (never `e^{-A t}` for large `t`). The external shape follows
//! `X_{k+1} = ext_sum(Phi X_k Phi', h W_1, ...)` tight along `l_{k+1}`; the internal one keeps a
//! square-root factor `M_{k+1} = Phi M_k + sum_i S_i H_i` with reflections `H_i` aligning every
//! part's image of `l_{k+1}`, so it stays PSD. The intersection of the externals is the outer
//! tube, the union of the internals the inner tube.

use super::lanes::{dot, mul_add, mul_add_lanes, packed_quad_form, unpack, Lane, Packing, LANES, ZERO};
use super::{Propagator, ReachProblem, TimeGrid};
use crate::ellipsoid::minkowski::WEIGHT_FLOOR;
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{check_finite, Mat, Vector};

/// A computed tube in the problem's (deviation) coordinates.
///
/// Bulk storage is flat: the shape for direction `d` at sample `k` is packed (its lower
/// triangle, column by column, `np = n (n + 1) / 2` numbers; see [`super::lanes::Packing`]) at
/// `[(d * (samples + 1) + k) * np ..][.. np]`; good-curve directions the same with `n`. Reports
/// unpack it to full matrices ([`crate::report::LAYOUT`]).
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
    /// External shapes, `[direction][sample][np]` packed.
    pub external: Vec<f64>,
    /// Internal shapes, same layout; empty for a tube from [`compute_outer_tube`].
    pub internal: Vec<f64>,
    /// The step matrices the tube was computed with (for support bounds).
    pub propagator: Propagator,
    /// Initial shape `X0` (for support bounds).
    pub initial_shape: Mat,
}

/// Computes the tube of `problem` on `grid` along the good curves starting at `directions`.
pub fn compute_tube(problem: &ReachProblem, grid: &TimeGrid, directions: &[Vector]) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, true)
}

/// [`compute_tube`] without the internal approximations (`internal` is empty; the inner
/// accessors must not be called): what the verifier needs, at about half the cost.
pub fn compute_outer_tube(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, false)
}

fn compute_tube_parts(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
    with_internal: bool,
) -> Result<ReachTube> {
    let n = problem.state_dim();
    let initial: Vec<Vector> = directions
        .iter()
        .enumerate()
        .map(|(i, l)| checked_direction(l, n).map_err(|e| e.at(&format!("directions[{i}]"))))
        .collect::<Result<_>>()?;
    let propagator = Propagator::new(problem, grid.step())?;
    let samples = grid.samples + 1;
    let np = n * (n + 1) / 2;
    let shapes = if with_internal { initial.len() * samples * np } else { 0 };
    let mut tube = ReachTube {
        grid: *grid,
        n,
        direction_count: initial.len(),
        centers: centre_trajectory(problem, &propagator, grid),
        good_curves: vec![0.0; initial.len() * samples * n],
        external: vec![0.0; initial.len() * samples * np],
        internal: vec![0.0; shapes],
        initial_shape: problem.initial.shape().clone(),
        propagator,
    };
    let threads = worker_threads(initial.len().div_ceil(LANES), initial.len() * samples * np);
    let all_finite = propagate_all(&mut tube, problem, &initial, with_internal, threads);
    if !all_finite {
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
    let norm = l.norm();
    if norm == 0.0 {
        return Err(Error::new(ErrorCode::OutOfRange, "a direction must be non-zero"));
    }
    Ok(l / norm)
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

/// State and scratch of one batch of [`LANES`] good curves (entry-major lanes, see
/// [`super::lanes`]), allocated once per batch so that the steps allocate nothing.
struct Batch {
    /// `l_k`, `n` lanes.
    l: Vec<Lane>,
    l_next: Vec<Lane>,
    /// `c_ij l_i l_j`, packed, for the quadratic forms along `l`.
    ll: Vec<Lane>,
    /// The external shape `X_k`, packed.
    x: Vec<Lane>,
    /// `Phi X_k Phi'`, packed.
    y: Vec<Lane>,
    /// `n x n` scratch.
    tmp: Vec<Lane>,
    /// The internal square-root factor `M_k`, full column-major.
    m: Vec<Lane>,
    reference: Vec<Lane>,
    images: Vec<Vec<Lane>>,
    w: Vec<Lane>,
    sw: Vec<Lane>,
    /// `M_k M_k'`, packed, at the samples.
    gram: Vec<Lane>,
    /// Weights of the input parts of the external sum (scratch).
    part_weights: Vec<[Option<f64>; LANES]>,
    /// Zero while every stored value is finite (`v * 0` is NaN for an infinite or NaN `v`).
    probe: Lane,
}

impl Batch {
    fn new(p: &Propagator, problem: &ReachProblem, directions: &[Vector]) -> Self {
        let n = p.packing.n;
        let l = (0..n).map(|i| std::array::from_fn(|t| directions[t.min(directions.len() - 1)][i])).collect();
        Batch {
            l,
            l_next: vec![ZERO; n],
            ll: vec![ZERO; p.packing.len()],
            x: p.packing.pack_lanes(problem.initial.shape()),
            y: vec![ZERO; p.packing.len()],
            tmp: vec![ZERO; n * n],
            m: p.initial_factor.iter().map(|v| [*v; LANES]).collect(),
            reference: vec![ZERO; n],
            images: vec![vec![ZERO; n]; p.inner_rows.len()],
            w: vec![ZERO; n],
            sw: vec![ZERO; n],
            gram: vec![ZERO; p.packing.len()],
            part_weights: Vec::with_capacity(p.outer_packed.len()),
            probe: ZERO,
        }
    }
}

/// Below this many stored numbers per tube (directions x samples x np) one thread does it all:
/// a thread costs tens of microseconds to start.
const PARALLEL_MIN_VALUES: usize = 100_000;

/// Runs every batch of [`LANES`] good curves into the tube's storage, on the machine's cores
/// when the tube is large (natively; wasm has one thread). Batches share nothing but the
/// read-only step matrices and write disjoint ranges, so the result does not depend on the
/// thread count. Returns whether every stored value is finite.
fn propagate_all(
    tube: &mut ReachTube,
    problem: &ReachProblem,
    initial: &[Vector],
    with_internal: bool,
    threads: usize,
) -> bool {
    let (n, samples) = (tube.n, tube.grid.samples + 1);
    let p = &tube.propagator;
    let np = p.packing.len();
    let grid = &tube.grid;
    let outputs = tube
        .good_curves
        .chunks_mut(LANES * samples * n)
        .zip(tube.external.chunks_mut(LANES * samples * np))
        .zip(chunks_or_empty(&mut tube.internal, LANES * samples * np, initial.len().div_ceil(LANES)));
    let jobs: Vec<_> = initial
        .chunks(LANES)
        .zip(outputs)
        .map(|(directions, ((good_curves, external), internal))| {
            let out = BatchOutput { good_curves, external, internal, samples, n, count: directions.len() };
            (directions, out)
        })
        .collect();
    let run = |(directions, mut out): (&[Vector], BatchOutput<'_>)| {
        propagate_batch(p, grid, problem, directions, &mut out, with_internal)
    };
    if threads <= 1 {
        return jobs.into_iter().map(run).fold(true, |a, b| a & b);
    }
    let mut per_thread: Vec<Vec<_>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, job) in jobs.into_iter().enumerate() {
        per_thread[i % threads].push(job);
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = per_thread
            .into_iter()
            .map(|jobs| scope.spawn(move || jobs.into_iter().map(run).fold(true, |a, b| a & b)))
            .collect();
        // A batch cannot panic (no indexing depends on input values), so `join` only fails if
        // that is wrong; count such a batch as not finite rather than propagate the panic.
        handles.into_iter().map(|h| h.join().unwrap_or(false)).fold(true, |a, b| a & b)
    })
}

/// `count` chunks of `v` of `size`, or `count` empty slices when `v` is empty (no internals).
fn chunks_or_empty(v: &mut [f64], size: usize, count: usize) -> Vec<&mut [f64]> {
    if v.is_empty() {
        return (0..count).map(|_| <&mut [f64]>::default()).collect();
    }
    v.chunks_mut(size).collect()
}

/// How many threads to run `batches` on for a tube storing `values` numbers per kind.
fn worker_threads(batches: usize, values: usize) -> usize {
    if cfg!(target_arch = "wasm32") || values < PARALLEL_MIN_VALUES {
        return 1;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get()).min(batches)
}

/// Runs the recursions (the internal one if `with_internal`) along the good curves starting at
/// `directions` (at most [`LANES`]), writing every sample into `out`. Returns whether every
/// stored value is finite.
fn propagate_batch(
    p: &Propagator,
    grid: &TimeGrid,
    problem: &ReachProblem,
    directions: &[Vector],
    out: &mut BatchOutput<'_>,
    with_internal: bool,
) -> bool {
    let mut b = Batch::new(p, problem, directions);
    out.store(&mut b, p, 0, with_internal);
    for step in 1..=grid.total_steps() {
        advance_directions(p, &mut b);
        external_step(p, &mut b);
        if with_internal {
            internal_step(p, &mut b);
        }
        if step % grid.substeps == 0 {
            out.store(&mut b, p, step / grid.substeps, with_internal);
        }
    }
    b.probe.iter().all(|v| *v == 0.0)
}

/// `l <- Phi^{-T} l / |Phi^{-T} l|` per lane; a lane keeps its `l` if that is zero or not finite
/// (a purely stiff `l`).
fn advance_directions(p: &Propagator, b: &mut Batch) {
    p.phi_inv_t_rows.mul_vec(&mut b.l_next, &b.l);
    let mut norm_sq = ZERO;
    for v in &b.l_next {
        mul_add_lanes(&mut norm_sq, v, v);
    }
    let mut keep = [false; LANES];
    let mut inverse = ZERO;
    for t in 0..LANES {
        let norm = norm_sq[t].sqrt();
        keep[t] = !(norm > 0.0 && norm.is_finite());
        inverse[t] = 1.0 / norm;
    }
    for (l, v) in b.l.iter_mut().zip(&b.l_next) {
        for t in 0..LANES {
            l[t] = if keep[t] { l[t] } else { v[t] * inverse[t] };
        }
    }
}

/// `X <- ext_sum(Phi X Phi', h W_i)` tight along `l`: `X = (sum a) (Y / a_Y + sum_i h W_i / a_i)`
/// with `a = sqrt(l' M l)` floored as in [`crate::ellipsoid::minkowski::weight_floor`] (`None` for an exactly zero part).
fn external_step(p: &Propagator, b: &mut Batch) {
    let packing = &p.packing;
    packing.outer_products(&mut b.ll, &b.l);
    p.phi_rows.sandwich(&mut b.y, &b.x, packing, &mut b.tmp);
    let q_y = packing.quad_form(&b.y, &b.ll);
    let size = packing.size(&b.y);
    let a_y: [Option<f64>; LANES] =
        std::array::from_fn(|t| (size[t] != 0.0).then(|| q_y[t].sqrt().max(WEIGHT_FLOOR * size[t].sqrt())));
    b.part_weights.clear();
    for (w, floor) in p.outer_packed.iter().zip(&p.outer_floors) {
        let q = packing.quad_form_shared(w, &b.ll);
        b.part_weights.push(std::array::from_fn(|t| floor.map(|f| q[t].sqrt().max(f))));
    }
    let total: Lane =
        std::array::from_fn(|t| a_y[t].into_iter().chain(b.part_weights.iter().filter_map(|a| a[t])).sum());
    let coefficient =
        |a: &[Option<f64>; LANES]| -> Lane { std::array::from_fn(|t| a[t].map_or(0.0, |a| total[t] / a)) };
    let c_y = coefficient(&a_y);
    match (p.outer_packed.as_slice(), b.part_weights.as_slice()) {
        // One input channel (no disturbance): one pass over X.
        ([w], [a_w]) => {
            let c_w = coefficient(a_w);
            for ((x, y), &w) in b.x.iter_mut().zip(&b.y).zip(w) {
                for t in 0..LANES {
                    x[t] = c_y[t] * y[t] + c_w[t] * w;
                }
            }
        }
        (parts, weights) => {
            for (x, y) in b.x.iter_mut().zip(&b.y) {
                for t in 0..LANES {
                    x[t] = c_y[t] * y[t];
                }
            }
            for (w, a) in parts.iter().zip(weights) {
                let c = coefficient(a);
                for (x, &w) in b.x.iter_mut().zip(w) {
                    for t in 0..LANES {
                        x[t] += c[t] * w;
                    }
                }
            }
        }
    }
}

/// `M <- Phi M + sum_i S_i H_i`, with reflections `H_i` turning every part's image of `l` onto
/// the direction of `(Phi M)' l` (see [`crate::ellipsoid::minkowski::add_aligned_factor`]).
fn internal_step(p: &Propagator, b: &mut Batch) {
    let n = p.packing.n;
    p.phi_rows.mul_full(&mut b.tmp, &b.m);
    std::mem::swap(&mut b.m, &mut b.tmp);
    for (j, r) in b.reference.iter_mut().enumerate() {
        let mut acc = ZERO;
        for (m, l) in b.m[j * n..(j + 1) * n].iter().zip(&b.l) {
            mul_add_lanes(&mut acc, m, l);
        }
        *r = acc;
    }
    for (s, image) in p.inner_rows.iter().zip(&mut b.images) {
        // S_i is symmetric, so its image of l is S_i l.
        s.mul_vec(image, &b.l);
    }
    let reference_norm = fall_back_to_an_image(&mut b.reference, &b.images);
    for ((s, s_full), image) in p.inner_rows.iter().zip(&p.inner_factors).zip(&b.images) {
        // M += S H = S - 2 (S w) w' / w'w, in one pass over M.
        let coef = reflection(&mut b.w, image, &b.reference, &reference_norm);
        s.mul_vec(&mut b.sw, &b.w);
        for ((m_col, s_col), w) in b.m.chunks_exact_mut(n).zip(s_full.as_slice().chunks_exact(n)).zip(&b.w) {
            let c: Lane = std::array::from_fn(|t| coef[t] * w[t]);
            for ((m, &s), sw) in m_col.iter_mut().zip(s_col).zip(&b.sw) {
                for t in 0..LANES {
                    m[t] = (m[t] + s) + c[t] * sw[t];
                }
            }
        }
    }
}

/// Lane-wise `|r|`, after replacing a zero `r = M' l` (a point initial set) by the first
/// non-zero image `S_i l`.
fn fall_back_to_an_image(reference: &mut [Lane], images: &[Vec<Lane>]) -> Lane {
    let mut norm = lane_norm(reference);
    for t in 0..LANES {
        if norm[t] > 0.0 {
            continue;
        }
        if let Some(image) = images.iter().find(|v| v.iter().any(|x| x[t] != 0.0)) {
            for (r, v) in reference.iter_mut().zip(image) {
                r[t] = v[t];
            }
            norm[t] = lane_norm(reference)[t];
        }
    }
    norm
}

fn lane_norm(v: &[Lane]) -> Lane {
    let mut sq = ZERO;
    for x in v {
        mul_add_lanes(&mut sq, x, x);
    }
    sq.map(f64::sqrt)
}

/// The Householder vector `w = from/|from| - to/|to|` of the reflection taking `from` onto the
/// direction of `to`, and its coefficient `-2 / w'w`; lanes with nothing to reflect (a zero or
/// non-finite vector, or already aligned) get `w = 0` and coefficient 0, which leaves `M` as is.
fn reflection(w: &mut [Lane], from: &[Lane], to: &[Lane], to_norm: &Lane) -> Lane {
    let from_norm = lane_norm(from);
    for ((w, f), o) in w.iter_mut().zip(from).zip(to) {
        for t in 0..LANES {
            w[t] = f[t] / from_norm[t] + (-1.0 / to_norm[t]) * o[t];
        }
    }
    let ww = lane_norm(w).map(|v| v * v);
    let mut coef = ZERO;
    for t in 0..LANES {
        let (nf, nt) = (from_norm[t], to_norm[t]);
        let usable =
            nf > 0.0 && nt > 0.0 && nf.is_finite() && nt.is_finite() && ww[t] > f64::EPSILON * f64::EPSILON;
        if usable {
            coef[t] = -2.0 / ww[t];
        } else {
            w.iter_mut().for_each(|w| w[t] = 0.0);
        }
    }
    coef
}

/// A batch's part of the tube's storage: its directions' good curves and shapes, laid out as
/// in [`ReachTube`] (`internal` empty for an outer-only tube).
struct BatchOutput<'a> {
    good_curves: &'a mut [f64],
    external: &'a mut [f64],
    internal: &'a mut [f64],
    samples: usize,
    n: usize,
    count: usize,
}

impl BatchOutput<'_> {
    /// Stores sample `k` of every real lane (`M M'` computed here: only samples need it).
    fn store(&mut self, b: &mut Batch, p: &Propagator, k: usize, with_internal: bool) {
        let n = self.n;
        probe(&mut b.probe, &b.x);
        probe(&mut b.probe, &b.l);
        if with_internal {
            p.packing.gram(&mut b.gram, &b.m);
            probe(&mut b.probe, &b.gram);
        }
        let at = |t: usize| t * self.samples + k;
        for t in 0..self.count {
            for (o, l) in self.good_curves[at(t) * n..(at(t) + 1) * n].iter_mut().zip(&b.l) {
                *o = l[t];
            }
        }
        let np = p.packing.len();
        store_lanes(self.external, np, |t| at(t) * np, self.count, &b.x);
        if with_internal {
            store_lanes(self.internal, np, |t| at(t) * np, self.count, &b.gram);
        }
    }
}

/// Copies lane `t < count` of the packed lane matrix `x` to `storage[start(t)..][..np]`.
fn store_lanes(storage: &mut [f64], np: usize, start: impl Fn(usize) -> usize, count: usize, x: &[Lane]) {
    for t in 0..count {
        for (o, v) in storage[start(t)..start(t) + np].iter_mut().zip(x) {
            *o = v[t];
        }
    }
}

fn probe(acc: &mut Lane, values: &[Lane]) {
    for v in values {
        mul_add(acc, 0.0, v);
    }
}

/// The external ellipsoids of one tube at one sample, projected on position (`p x p` blocks,
/// column-major) with the world centre: the support along a position direction costs `D p^2`
/// instead of `D n^2`, which is what the searches for separating directions spend their time on.
pub struct PositionExternals {
    packing: Packing,
    centre: Vector,
    /// The blocks, packed.
    blocks: Vec<f64>,
}

impl PositionExternals {
    /// Upper bound of the world support along position direction `l` (the least external one).
    pub fn support(&self, l: &Vector) -> f64 {
        l.dot(&self.centre) + least_half_width(&self.blocks, &self.packing, l.as_slice())
    }
}

/// `min_d sqrt(l' X_d l)` over packed shapes laid one after the other (`+inf` for none).
fn least_half_width(shapes: &[f64], packing: &Packing, l: &[f64]) -> f64 {
    let ll = packing.products(l);
    let least = shapes.chunks_exact(packing.len()).map(|x| dot(x, &ll)).fold(f64::INFINITY, f64::min);
    // sqrt is increasing, so the least square root is the root of the least form.
    if least == f64::INFINITY {
        least
    } else {
        least.max(0.0).sqrt()
    }
}

/// Accessors take a direction index `d < direction_count`, a sample index
/// `k < sample_count()` and directions `l` of the state dimension; they panic otherwise (the
/// indices come from the tube itself; the JS API validates what users pass before calling).
impl ReachTube {
    /// Number of samples (`grid.samples + 1`).
    pub fn sample_count(&self) -> usize {
        self.grid.samples + 1
    }

    fn shape_range(&self, d: usize, k: usize) -> std::ops::Range<usize> {
        let np = self.propagator.packing.len();
        let o = (d * self.sample_count() + k) * np;
        o..o + np
    }

    /// The external shape for direction `d` at sample `k`, packed (no copy).
    pub fn external_packed(&self, d: usize, k: usize) -> &[f64] {
        &self.external[self.shape_range(d, k)]
    }

    /// The internal shape for direction `d` at sample `k`, packed (no copy).
    pub fn internal_packed(&self, d: usize, k: usize) -> &[f64] {
        &self.internal[self.shape_range(d, k)]
    }

    /// The external shape for direction `d` at sample `k`, unpacked.
    pub fn external_shape(&self, d: usize, k: usize) -> Mat {
        unpack(self.external_packed(d, k), &self.propagator.packing)
    }

    /// The internal shape for direction `d` at sample `k`, unpacked.
    pub fn internal_shape(&self, d: usize, k: usize) -> Mat {
        unpack(self.internal_packed(d, k), &self.propagator.packing)
    }

    /// `sqrt(l' X l)` for the external shape of direction `d` at sample `k` (no copy).
    pub fn external_half_width(&self, d: usize, k: usize, l: &Vector) -> f64 {
        packed_quad_form(self.external_packed(d, k), &self.propagator.packing, l.as_slice()).max(0.0).sqrt()
    }

    /// `sqrt(l' X l)` for the internal shape of direction `d` at sample `k` (no copy).
    pub fn internal_half_width(&self, d: usize, k: usize, l: &Vector) -> f64 {
        packed_quad_form(self.internal_packed(d, k), &self.propagator.packing, l.as_slice()).max(0.0).sqrt()
    }

    /// Entry `(i, i)` of the external shape of direction `d` at sample `k`.
    pub fn external_variance(&self, d: usize, k: usize, i: usize) -> f64 {
        self.external_packed(d, k)[self.propagator.packing.diagonal[i]]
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

    /// [`ReachTube::external_support`] and the direction index of the external attaining it.
    pub fn least_external_support(&self, l: &Vector, k: usize) -> (f64, usize) {
        let ll = self.propagator.packing.products(l.as_slice());
        let (least, d) = (0..self.direction_count)
            .map(|d| (dot(self.external_packed(d, k), &ll), d))
            .fold((f64::INFINITY, 0), |best, c| if c.0 < best.0 { c } else { best });
        // sqrt is increasing, so the least root is the root of the least form.
        let external = if least == f64::INFINITY { least } else { least.max(0.0).sqrt() };
        (l.dot(&self.centers[k]) + external, d)
    }

    /// Upper bound on `rho(l | R(t_k))` from the outer tube: the least of the external supports
    /// and the rigorous bound. Every term bounds the true support, so the minimum does too.
    pub fn outer_support(&self, l: &Vector, k: usize) -> f64 {
        self.external_support(l, k).min(self.support_upper_bound(l, k))
    }

    /// The external shapes at sample `k` restricted to the coordinates `axes`, with `centre` (the
    /// world centre on those axes), for cheap supports along directions in that subspace.
    pub fn position_externals(&self, k: usize, axes: &[usize], centre: Vector) -> PositionExternals {
        let block = Packing::new(axes.len());
        let mut blocks = Vec::with_capacity(self.direction_count * block.len());
        let packing = &self.propagator.packing;
        for d in 0..self.direction_count {
            let shape = self.external_packed(d, k);
            blocks.extend(
                block.entries.iter().map(|&(i, j)| shape[packing.full_to_packed[axes[j] * self.n + axes[i]]]),
            );
        }
        PositionExternals { packing: block, centre, blocks }
    }

    /// Lower bound on `rho(l | R(t_k))` from the inner tube: the largest internal support.
    pub fn inner_support(&self, l: &Vector, k: usize) -> f64 {
        let centre = l.dot(&self.centers[k]);
        let internal =
            (0..self.direction_count).map(|d| self.internal_half_width(d, k, l)).fold(0.0, f64::max);
        centre + internal
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};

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
        assert_eq!(full.internal.len(), full.external.len());
    }

    #[test]
    fn the_tube_does_not_depend_on_the_thread_count() {
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let one = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let mut three = one.clone();
        three.external.fill(0.0);
        three.internal.fill(0.0);
        three.good_curves.fill(0.0);
        let unit: Vec<Vector> = a.directions.iter().map(|l| checked_direction(l, one.n).unwrap()).collect();
        assert!(propagate_all(&mut three, &a.problem, &unit, true, 3));
        assert!(one.external == three.external && one.internal == three.internal);
        assert!(one.good_curves == three.good_curves);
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
}
