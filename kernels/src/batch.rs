//! One batch of good curves through the external and internal recursions (DESIGN.md §2), its
//! samples written straight into the tube's storage.
//!
//! External: `X_{k+1} = ext_sum(Phi X_k Phi', h W_i)` tight along `l_{k+1}`; internal: the square
//! root factor `M_{k+1} = Phi M_k + sum_i S_i H_i` with reflections `H_i` aligning every part's
//! image of `l_{k+1}` (so it stays PSD); good curves `l_{k+1} = Phi^{-T} l_k`, renormalised.

use crate::lanes::{
    lane_quad_form, lane_quad_form_shared, mul_add, mul_add_lanes, Lane, Packing, SparseRows, LANES, ZERO,
};
use crate::pattern::{Sandwich, SymmetricPattern};
use crate::{Mat, Vector};

/// The step matrices of a tube in the form the lane kernels use (built once per tube).
#[derive(Debug, Clone, PartialEq)]
pub struct StepMatrices {
    /// `Phi = e^{A h}`, its structural zeros skipped.
    pub phi_rows: SparseRows,
    /// `Phi^{-T}` (a pseudo-inverse), its negligible entries skipped: advances the good curves.
    pub phi_inv_t_rows: SparseRows,
    /// Packed symmetric storage of dimension `n`.
    pub packing: Packing,
    /// The entries of the external shapes that can be non-zero (the only ones computed).
    pub pattern: SymmetricPattern,
    /// `Phi X Phi'` on the pattern.
    pub sandwich: Sandwich,
    /// The outer input-set shapes of one step, `h W_i`, on the pattern.
    pub outer_active: Vec<Vec<f64>>,
    /// Their external-sum weight floors (`None` for an exactly zero part).
    pub outer_floors: Vec<Option<f64>>,
    /// Relative weight floor of the propagated part `Phi X Phi'` (reachguard's `WEIGHT_FLOOR`).
    pub weight_floor: f64,
    /// Symmetric square roots `S_i` of the inner input-set shapes, zeros skipped.
    pub inner_rows: Vec<SparseRows>,
    /// The same `S_i`, full.
    pub inner_factors: Vec<Mat>,
    /// The rows of each `S_i` that hold a non-zero (the only rows of `M` that `S_i H_i` changes).
    pub inner_nonzero_rows: Vec<Vec<usize>>,
}

/// Where the initial set starts the recursions.
#[derive(Debug, Clone, Copy)]
pub struct Start<'a> {
    /// `X_0`.
    pub shape: &'a Mat,
    /// `X_0^{1/2}`, the internal factor's start.
    pub factor: &'a Mat,
}

/// Steps of one batch: `total` steps, every `substeps`-th stored as a sample.
#[derive(Debug, Clone, Copy)]
pub struct Steps {
    /// Number of steps.
    pub total: usize,
    /// Steps per sample.
    pub substeps: usize,
}

/// State and scratch of one batch of [`LANES`] good curves (entry-major lanes, see
/// [`super::lanes`]), allocated once per batch so that the steps allocate nothing.
struct Batch {
    /// `l_k`, `n` lanes.
    l: Vec<Lane>,
    l_next: Vec<Lane>,
    /// `c_ij l_i l_j` on the pattern, for the quadratic forms along `l`.
    ll: Vec<Lane>,
    /// The external shape `X_k` on the pattern.
    x: Vec<Lane>,
    /// `Phi X_k Phi'` on the pattern.
    y: Vec<Lane>,
    /// The sandwich's scratch.
    t: Vec<Lane>,
    /// `n x n` scratch.
    tmp: Vec<Lane>,
    /// The internal square-root factor `M_k`, full column-major.
    m: Vec<Lane>,
    reference: Vec<Lane>,
    images: Vec<Vec<Lane>>,
    w: Vec<Lane>,
    sw: Vec<Lane>,
    /// `M_k M_k'`, packed, at the samples (kept as [`InternalForm::Shapes`] only).
    gram: Vec<Lane>,
    /// Weights of the input parts of the external sum (scratch).
    part_weights: Vec<Option<Lane>>,
    /// Zero while every stored value is finite (`v * 0` is NaN for an infinite or NaN `v`).
    probe: Lane,
}

impl Batch {
    fn new(
        p: &StepMatrices,
        start: Start<'_>,
        directions: &[Vector],
        internal: Option<InternalForm>,
    ) -> Self {
        let n = p.packing.n;
        let l = (0..n).map(|i| std::array::from_fn(|t| directions[t.min(directions.len() - 1)][i])).collect();
        Batch {
            l,
            l_next: vec![ZERO; n],
            ll: vec![ZERO; p.pattern.len()],
            x: p.pattern.gather_lanes(start.shape),
            y: vec![ZERO; p.pattern.len()],
            t: vec![ZERO; p.sandwich.scratch_len()],
            tmp: vec![ZERO; n * n],
            m: start.factor.iter().map(|v| [*v; LANES]).collect(),
            reference: vec![ZERO; n],
            images: vec![vec![ZERO; n]; p.inner_rows.len()],
            w: vec![ZERO; n],
            sw: vec![ZERO; n],
            gram: vec![ZERO; if internal == Some(InternalForm::Shapes) { p.packing.len() } else { 0 }],
            part_weights: Vec::with_capacity(p.outer_active.len()),
            probe: ZERO,
        }
    }
}

/// What the batches keep of the internal approximations at every sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InternalForm {
    /// The square-root factors `M` (`n x n`, column-major): callers form `M M'` where they
    /// need it ([`crate::lanes::Packing::gram`]), which saves forming it at every sample when
    /// few are read (a report reads one; a drawing needs only the rows of its axes).
    Factors,
    /// The shapes `M M'`, packed: for callers that read every shape.
    Shapes,
}

/// Runs the recursions (the internal one if `with_internal`, kept in that form) along the good curves starting at
/// `directions` (at most [`LANES`]), writing every sample into `out`, compiled for `isa`
/// (callers pass [`Isa::detected`]; one this CPU lacks runs the baseline). Every `isa` gives
/// the same bits: the kernels multiply and add separately (Rust never fuses them into FMAs), in
/// the same order, only more lanes per instruction. Returns whether every stored value is finite.
#[inline(never)]
pub fn propagate_batch_with(
    isa: Isa,
    p: &StepMatrices,
    start: Start<'_>,
    steps: Steps,
    directions: &[Vector],
    out: &mut BatchOutput<'_>,
    with_internal: Option<InternalForm>,
) -> bool {
    let args = (p, start, steps, directions, out, with_internal);
    match isa.available() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: `available` has checked that this CPU supports AVX-512F.
            #[allow(unsafe_code)]
            unsafe {
                x86::propagate_avx512(args)
            }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: `available` has checked that this CPU supports AVX2.
            #[allow(unsafe_code)]
            unsafe {
                x86::propagate_avx2(args)
            }
        }
        _ => run(args),
    }
}

/// The arguments of [`propagate_batch_with`], passed as one to the per-ISA copies.
type Args<'a, 'b, 'c> =
    (&'a StepMatrices, Start<'a>, Steps, &'a [Vector], &'b mut BatchOutput<'c>, Option<InternalForm>);

/// The vector instruction sets the batch kernels are compiled for. In wasm and on other CPUs
/// only [`Isa::Baseline`] (the target's default: SSE2 on x86-64, `simd128` in the npm package).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's default features.
    Baseline,
    /// x86-64 AVX2: a lane of [`LANES`] `f64` in 256-bit registers.
    Avx2,
    /// x86-64 AVX-512F: a lane in 512-bit registers.
    Avx512,
}

impl Isa {
    /// Every instruction set, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// The widest instruction set this CPU supports.
    pub fn detected() -> Isa {
        Isa::ALL.into_iter().rev().find(|isa| isa.is_supported()).unwrap_or(Isa::Baseline)
    }

    /// Whether this CPU supports `self` ([`Isa::Baseline`] always): the one test of the CPU's
    /// features behind every kernel's choice, the tube kernels' and the verifier's
    /// ([`crate::lanes::least_lane_form`], [`crate::lanes::least_clamped_diagonal`]).
    pub fn is_supported(self) -> bool {
        self.available() == self
    }

    /// `self` if this CPU supports it, else [`Isa::Baseline`].
    pub fn available(self) -> Isa {
        let supported = match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        };
        if supported {
            self
        } else {
            Isa::Baseline
        }
    }
}

/// The batch kernels compiled with wider vector instructions: the same code as [`run`], which
/// is inlined (with everything it calls) into functions with these target features.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{run, Args};

    #[target_feature(enable = "avx2")]
    pub(super) fn propagate_avx2(args: Args<'_, '_, '_>) -> bool {
        run(args)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn propagate_avx512(args: Args<'_, '_, '_>) -> bool {
        run(args)
    }
}

/// The recursion. In wasm (one instruction set) its steps stay functions of their own
/// (`inline(never)` there): inlined, LLVM unswitched the loop on `with_internal` into two
/// copies of every step (8 KB more code, 0.6 KB gzipped), and V8 ran the quadrotor's tubes
/// slower (`reach` without the tubes as arrays 12.0-12.5 against 10.6-10.7 ms in Node).
/// Natively they are inlined into each instruction set's copy, which is what compiles them for it.
#[inline(always)]
fn run((p, start, steps, directions, out, with_internal): Args<'_, '_, '_>) -> bool {
    let mut b = Batch::new(p, start, directions, with_internal);
    out.store(&mut b, p, 0, with_internal);
    for step in 1..=steps.total {
        advance_directions(p, &mut b);
        external_step(p, &mut b);
        if with_internal.is_some() {
            internal_step(p, &mut b);
        }
        if step % steps.substeps == 0 {
            out.store(&mut b, p, step / steps.substeps, with_internal);
        }
    }
    b.probe.iter().all(|v| *v == 0.0)
}

/// `l <- Phi^{-T} l / |Phi^{-T} l|` per lane; a lane keeps its `l` if that is zero or not finite
/// (a purely stiff `l`).
#[cfg_attr(target_arch = "wasm32", inline(never))]
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
fn advance_directions(p: &StepMatrices, b: &mut Batch) {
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
/// with `a = sqrt(l' M l)` floored as in reachguard's `weight_floor` (`None` for an exactly zero part).
#[cfg_attr(target_arch = "wasm32", inline(never))]
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
fn external_step(p: &StepMatrices, b: &mut Batch) {
    p.pattern.outer_products(&mut b.ll, &b.l);
    p.sandwich.apply(&mut b.y, &b.x, &mut b.t);
    let q_y = lane_quad_form(&b.y, &b.ll);
    let size = p.pattern.size(&b.y);
    // Every weight and coefficient lane by lane and without branches (a part with an exactly
    // zero shape is dropped by a select), so that they stay in vector registers for the pass
    // over `X`; with `Option`s per lane they were scalars and so was that pass (4% of `solve`).
    let has_y: [bool; LANES] = std::array::from_fn(|t| size[t] != 0.0);
    let a_y: Lane = std::array::from_fn(|t| at_least(q_y[t].sqrt(), p.weight_floor * size[t].sqrt()));
    // `sum a` as `Iterator::sum` adds the weights present: from -0.0, in order.
    let mut total: Lane = std::array::from_fn(|t| if has_y[t] { -0.0 + a_y[t] } else { -0.0 });
    b.part_weights.clear();
    for (w, floor) in p.outer_active.iter().zip(&p.outer_floors) {
        let q = lane_quad_form_shared(w, &b.ll);
        // An exactly zero part (no floor) has no weight in any lane.
        let a: Option<Lane> = floor.map(|f| std::array::from_fn(|t| at_least(q[t].sqrt(), f)));
        if let Some(a) = &a {
            for t in 0..LANES {
                total[t] += a[t];
            }
        }
        b.part_weights.push(a);
    }
    let c_y: Lane = std::array::from_fn(|t| if has_y[t] { total[t] / a_y[t] } else { 0.0 });
    let coefficient = |a: &Option<Lane>| -> Lane {
        match a {
            Some(a) => std::array::from_fn(|t| total[t] / a[t]),
            None => ZERO,
        }
    };
    match (p.outer_active.as_slice(), b.part_weights.as_slice()) {
        // One input channel (no disturbance): one pass over X.
        ([w], [a_w]) => {
            let c_w = coefficient(a_w);
            for ((x, y), &w) in b.x.iter_mut().zip(&b.y).zip(w) {
                let y = *y;
                *x = std::array::from_fn(|t| c_y[t] * y[t] + c_w[t] * w);
            }
        }
        (parts, weights) => {
            for (x, y) in b.x.iter_mut().zip(&b.y) {
                let y = *y;
                *x = std::array::from_fn(|t| c_y[t] * y[t]);
            }
            for (w, a) in parts.iter().zip(weights) {
                let c = coefficient(a);
                for (x, &w) in b.x.iter_mut().zip(w) {
                    let old = *x;
                    *x = std::array::from_fn(|t| old[t] + c[t] * w);
                }
            }
        }
    }
}

/// `x.max(floor)` for a `floor` that is `+0.0` or positive (a weight floor), NaN `x` to the
/// floor, as a comparison: in wasm `f64::max` is a call, two per lane and step here.
#[inline(always)]
fn at_least(x: f64, floor: f64) -> f64 {
    if x > floor {
        x
    } else {
        floor
    }
}

/// `M <- Phi M + sum_i S_i H_i`, with reflections `H_i` turning every part's image of `l` onto
/// the direction of `(Phi M)' l` (reachguard's `ellipsoid::minkowski::add_aligned_factor`).
#[cfg_attr(target_arch = "wasm32", inline(never))]
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
fn internal_step(p: &StepMatrices, b: &mut Batch) {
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
    let parts = p.inner_rows.iter().zip(&p.inner_factors).zip(&p.inner_nonzero_rows).zip(&b.images);
    for (((s, s_full), rows), image) in parts {
        // M += S H = S - 2 (S w) w' / w'w, in one pass over the rows where S (and so S w) is
        // not zero: elsewhere it would add exact zeros.
        let coef = reflection(&mut b.w, image, &b.reference, &reference_norm);
        s.mul_vec(&mut b.sw, &b.w);
        for ((m_col, s_col), w) in b.m.chunks_exact_mut(n).zip(s_full.as_slice().chunks_exact(n)).zip(&b.w) {
            let c: Lane = std::array::from_fn(|t| coef[t] * w[t]);
            // Indexed on purpose: a plain loop over the entries would be vectorised across
            // them (lane by lane, with gathers and scatters) instead of across the lanes.
            for &r in rows {
                add_reflected(&mut m_col[r], s_col[r], &c, &b.sw[r]);
            }
        }
    }
}

/// `m <- (m + s) + c sw`, lane-wise: one entry of `M + S H`.
#[inline(always)]
fn add_reflected(m: &mut Lane, s: f64, c: &Lane, sw: &Lane) {
    for t in 0..LANES {
        m[t] = (m[t] + s) + c[t] * sw[t];
    }
}

/// Lane-wise `|r|`, after replacing a zero `r = M' l` (a point initial set) by the first
/// non-zero image `S_i l`.
#[inline(always)]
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

#[inline(always)]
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
#[inline(always)]
fn reflection(w: &mut [Lane], from: &[Lane], to: &[Lane], to_norm: &Lane) -> Lane {
    let from_norm = lane_norm(from);
    for ((w, f), o) in w.iter_mut().zip(from).zip(to) {
        // From copies: stores into `w` that might (for LLVM) alias the loads kept this scalar.
        let (f, o) = (*f, *o);
        *w = std::array::from_fn(|t| f[t] / from_norm[t] + (-1.0 / to_norm[t]) * o[t]);
    }
    let ww = lane_norm(w).map(|v| v * v);
    // Whole-lane selects with non-short-circuiting `&`: a branch per lane kept this scalar. A
    // usable lane's coefficient is not zero (`0 < w'w <= 4`), so it also tells which lanes keep `w`.
    let coef: Lane = std::array::from_fn(|t| {
        let (nf, nt) = (from_norm[t], to_norm[t]);
        let usable =
            (nf > 0.0) & (nt > 0.0) & nf.is_finite() & nt.is_finite() & (ww[t] > f64::EPSILON * f64::EPSILON);
        if usable {
            -2.0 / ww[t]
        } else {
            0.0
        }
    });
    for w in w.iter_mut() {
        let old = *w;
        *w = std::array::from_fn(|t| if coef[t] != 0.0 { old[t] } else { 0.0 });
    }
    coef
}

/// `v` with `len` numbers, reusing its allocation: the numbers it has are kept and zeros
/// fill the rest. For a tube's storage before its batches, on several threads, write every
/// number of it ([`ShapeSink::Written`], the good curves): a tube computed in an old tube's
/// memory then does not zero it first (a quadrotor tube's good curves alone are 482 KB). Here,
/// in the crate compiled for speed, `resize` becomes one fill (`memory.fill` in wasm); in
/// reachguard's size-optimised wasm it wrote the zeros one by one.
pub fn sized(mut v: Vec<f64>, len: usize) -> Vec<f64> {
    v.resize(len, 0.0);
    v
}

/// Where a batch's shapes go, lane-interleaved `[sample][stored entry][LANES]` (see
/// [`BatchOutput`]).
pub enum ShapeSink<'a> {
    /// Into this batch's part of storage already sized ([`sized`]), every number overwritten.
    /// For batches run on several threads.
    Written(&'a mut [f64]),
    /// Appended to a vector, sample after sample: batches run in order on one thread append a
    /// whole tube's storage without zeroing it first (which took 9-13% of a tube).
    Appended(&'a mut Vec<f64>),
}

impl ShapeSink<'_> {
    /// Stores sample `k`'s shapes, the `lanes` of each stored entry in turn.
    #[inline(always)]
    fn store(&mut self, k: usize, lanes: &[Lane]) {
        let values = lanes.as_flattened();
        match self {
            ShapeSink::Written(storage) => {
                storage[k * values.len()..(k + 1) * values.len()].copy_from_slice(values);
            }
            // In wasm one copy of the sample (`memory.copy`): a copy per lane was a call each
            // (`reach` 4.7 M instructions more). Natively a copy per lane, which compiles to
            // vector moves: glibc copies a sample's 13 KB with `rep movsb`, which valgrind
            // counts as one instruction per byte (12,955 for a 12.8 KB copy) and which would
            // swamp the benchmarks' instruction counts; alternating timed runs could not tell
            // the two apart.
            ShapeSink::Appended(storage) if cfg!(target_arch = "wasm32") => storage.extend_from_slice(values),
            ShapeSink::Appended(storage) => {
                for v in lanes {
                    storage.extend_from_slice(v);
                }
            }
        }
    }
}

/// A batch's part of the tube's storage: its directions' good curves and shapes, laid out as
/// in reachguard's `ReachTube` (`internal` unused for an outer-only tube).
///
/// The shapes are lane-interleaved, `[sample][stored entry][lane]` with all [`LANES`] lanes
/// (those past `count` hold the batch's last direction again, as the recursion runs them): each
/// sample is one contiguous block of the lane registers, so storing it is a run of whole-lane
/// copies rather than a transposition into `count` separate shapes.
pub struct BatchOutput<'a> {
    /// The batch's directions' good curves, `[direction][sample][n]`.
    pub good_curves: &'a mut [f64],
    /// Their external shapes on the pattern's entries, `[sample][pattern entry][LANES]` (the
    /// others are structural zeros, not stored; see [`SymmetricPattern::slots`]).
    pub external: ShapeSink<'a>,
    /// Their internal shapes in the form asked for ([`InternalForm`]): the factors `M`,
    /// `[sample][n * n entry, column-major][LANES]`, or the shapes `M M'`,
    /// `[sample][packed entry][LANES]` (unused for an outer-only tube).
    pub internal: ShapeSink<'a>,
    /// Samples per direction.
    pub samples: usize,
    /// State dimension.
    pub n: usize,
    /// Directions in the batch (at most [`LANES`]).
    pub count: usize,
}

impl BatchOutput<'_> {
    /// Stores sample `k` of every lane, the internal shapes in the form asked for.
    #[cfg_attr(target_arch = "wasm32", inline(never))]
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    fn store(&mut self, b: &mut Batch, p: &StepMatrices, k: usize, with_internal: Option<InternalForm>) {
        let n = self.n;
        probe(&mut b.probe, &b.x, 1.0);
        probe(&mut b.probe, &b.l, 1.0);
        let internal = match with_internal {
            Some(InternalForm::Shapes) => {
                p.packing.gram(b.gram.as_flattened_mut(), b.m.as_flattened());
                Some((&b.gram, 1.0))
            }
            Some(InternalForm::Factors) => Some((&b.m, factor_scale(n))),
            None => None,
        };
        let at = |t: usize| t * self.samples + k;
        for t in 0..self.count {
            for (o, l) in self.good_curves[at(t) * n..(at(t) + 1) * n].iter_mut().zip(&b.l) {
                *o = l[t];
            }
        }
        // The external shapes on the pattern's entries alone (the others are structural zeros).
        self.external.store(k, &b.x);
        if let Some((values, scale)) = internal {
            probe(&mut b.probe, values, scale);
            self.internal.store(k, values);
        }
    }
}

/// The `s` for which [`probe`] of `v s` over the entries `v` of an `n x n` factor `M` flags any
/// `|v|` above `T = sqrt(MAX / 2n)` (`v s` overflows): while every `|v| <= T`, every entry of
/// `M M'`, which the readers form later (a sum of `n` products of at most `T^2` each), is
/// finite too.
#[inline(always)]
fn factor_scale(n: usize) -> f64 {
    f64::MAX / (f64::MAX / (2.0 * n as f64)).sqrt()
}

/// `acc += 0 (v scale)` over `values`: stays zero while every `v scale` is finite (`scale = 1`:
/// every value). Four partial sums, so that the adds do not wait on each other.
#[inline(always)]
fn probe(acc: &mut Lane, values: &[Lane], scale: f64) {
    let mut parts = [ZERO; 4];
    let quads = values.chunks_exact(4);
    for v in quads.remainder() {
        mul_add(&mut parts[0], 0.0, &v.map(|x| x * scale));
    }
    for quad in quads {
        for (part, v) in parts.iter_mut().zip(quad) {
            mul_add(part, 0.0, &v.map(|x| x * scale));
        }
    }
    for part in &parts {
        mul_add(acc, 1.0, part);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_probe_flags_factors_whose_gram_could_overflow() {
        let n = 10;
        let threshold = (f64::MAX / (2.0 * n as f64)).sqrt();
        let probed = |v: f64| {
            let mut m = vec![[1.0; LANES]; n * n];
            m[37][LANES - 1] = v;
            let mut acc = ZERO;
            probe(&mut acc, &m, factor_scale(n));
            acc.iter().all(|x| *x == 0.0)
        };
        assert!(probed(0.99 * threshold) && probed(-0.99 * threshold));
        // Finite, but `n` products of its square would overflow.
        assert!(!probed(1.01 * threshold) && !probed(-1e300));
        assert!(!probed(f64::INFINITY) && !probed(f64::NAN));
        // At the threshold every entry of `M M'` is finite.
        let m = vec![[0.99 * threshold; LANES]; n * n];
        let packing = crate::lanes::Packing::new(n);
        let mut gram = vec![0.0; packing.len() * LANES];
        packing.gram(&mut gram, m.as_flattened());
        assert!(gram.iter().all(|x| x.is_finite()));
    }
}
