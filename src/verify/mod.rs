//! The independent verifier: it trusts no optimiser, only reach tubes recomputed from the
//! control sets, and certifies that two aircraft keep the separation `d` over the whole horizon.
//!
//! For every sample `t_j` it looks for a unit direction `l` (position space, from the first
//! aircraft towards the second) with
//!
//! `margin_j = -rho_up(-l | R_second(t_j)) - rho_up(l | R_first(t_j)) - d >= 0`,
//!
//! where `rho_up` are upper bounds on the world support functions: the least of the external
//! supports, and where those do not suffice also the rigorous per-step bound (DESIGN.md §2).
//! For the interval after `t_j` it subtracts the sound growth bound of [`interval`] for both
//! aircraft along the same `l`:
//!
//! `interval_margin_j = margin_j - growth_first_j(l) - growth_second_j(-l) >= 0`.
//!
//! Both margins are then lowered by a rounding allowance, [`rounding_allowance`]: the supports
//! are sums of world coordinates, whose rounding grows with their magnitude (near `1e17` m
//! doubles are 16 m apart, which would otherwise certify sets that overlap).
//!
//! The rigorous bound is a sum over every recursion step up to the sample. Summed afresh at
//! each sample it cost `samples^2 * substeps` per pair; instead each block of samples keeps
//! prefix sums along one anchor direction ([`AnchoredSums`]: the last direction where they were
//! needed exactly), which bound the sum along nearby directions from above and below in
//! constant time. The upper bounds certify where they suffice; where even the lower bounds
//! fail the sample fails as the exact sums would; only in between are the sums taken again,
//! along the new direction, which becomes the anchor (and bounds them there too, within
//! its rounding slack: `4 (steps channels + 4)` ulps and the terms' negative parts, see
//! [`AnchoredSums`]). So the verdicts are the exact sums' but within that slack,
//! and a margin from the bounds is at most the exact one.
//!
//! A pair is certified only if every sample and every interval passes; a scenario only if every
//! pair is. Any `l` proves separation, so finding one is a search (it can fail to find one where
//! one exists, never the other way round).

pub mod interval;

use std::sync::OnceLock;

use serde::Serialize;

use crate::ellipsoid::{Ellipsoid, Proximity};
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{Mat, Vector};
use crate::reach::directions::{search_unit_direction, GaussianSteps};
use crate::reach::parallel::{map_on_threads, thread_limit};
use crate::reach::{AnchoredSums, ReachTube, SubspaceBound, SubspacePowers};
use crate::scenario::PreparedAircraft;
use interval::{GrowthTerms, IntervalBound};

use crate::reach::tube::PositionLayout;
use crate::reach::PositionExternals;

/// Random local-search trials per sample when the first candidates do not pass.
pub const SEARCH_TRIALS: usize = 60;

/// The seed of the searches' steps (the same steps at every sample).
const SEARCH_SEED: u64 = 0x5EA2C4;

/// One aircraft's tube in world coordinates, with its interval bound.
pub struct WorldTube<'a> {
    /// The aircraft.
    pub aircraft: &'a PreparedAircraft,
    /// Its tube (deviation coordinates).
    pub tube: &'a ReachTube,
    bound: IntervalBound,
    /// Where the tube's position blocks are.
    layout: PositionLayout,
    /// The nominal world positions, flat `[sample][position axis]` (the searches ask for them
    /// at every candidate sample).
    positions: Vec<f64>,
    /// The rigorous per-step bounds for position directions and for their images under `A'`
    /// (the interval bound's first order), built when first asked for: only samples that the
    /// externals do not prove need them.
    rigorous: OnceLock<RigorousBounds>,
    /// Their [`SubspacePowers`], shared with the aircraft's other tubes if given.
    shared: Option<&'a SharedPowers>,
}

/// See [`WorldTube`]'s `rigorous`.
struct RigorousBounds {
    position: SubspaceBound,
    first_order: SubspaceBound,
}

/// The [`SubspacePowers`] of one aircraft's rigorous bounds (position directions and their
/// images under `A'`), computed by the first of its world tubes that needs them and reused by
/// the others ([`WorldTube::sharing`]): over the planner's rounds an aircraft's tubes differ in
/// their input sets alone (sharing the powers took the quadrotor `solve` 3.1% fewer instructions).
#[derive(Debug, Default)]
pub struct SharedPowers {
    position: OnceLock<SubspacePowers>,
    first_order: OnceLock<SubspacePowers>,
}

impl<'a> WorldTube<'a> {
    /// Pairs `aircraft` with its `tube`.
    pub fn new(aircraft: &'a PreparedAircraft, tube: &'a ReachTube) -> Self {
        Self::sharing(aircraft, tube, None)
    }

    /// [`Self::new`], its rigorous bounds built from the `shared` powers if given, where they
    /// serve this tube ([`SubspacePowers::serves`]; the same bits as without them).
    pub fn sharing(
        aircraft: &'a PreparedAircraft,
        tube: &'a ReachTube,
        shared: Option<&'a SharedPowers>,
    ) -> Self {
        let bound = IntervalBound::new(&aircraft.problem, &aircraft.model, tube);
        let layout = tube.position_layout(&aircraft.model.position_axes);
        let positions = world_positions(aircraft, tube);
        WorldTube { aircraft, tube, bound, layout, positions, rigorous: OnceLock::new(), shared }
    }

    fn rigorous(&self) -> &RigorousBounds {
        self.rigorous.get_or_init(|| {
            let tube = self.tube;
            let (n, axes) = (tube.n, &self.aircraft.model.position_axes);
            let position = Mat::from_fn(n, axes.len(), |i, c| if i == axes[c] { 1.0 } else { 0.0 });
            let rates = Mat::from_fn(n, axes.len(), |i, c| {
                self.bound.first_order_direction(&position.column(c).into_owned())[i]
            });
            let steps = tube.grid.total_steps();
            let (propagator, x0) = (&tube.propagator, &tube.initial_shape);
            let reduce = |basis: &Mat, shared: Option<&OnceLock<SubspacePowers>>| {
                let powers =
                    shared.map(|cell| cell.get_or_init(|| SubspacePowers::new(propagator, x0, basis, steps)));
                match powers {
                    Some(powers) if powers.serves(propagator, x0, basis, steps) => {
                        SubspaceBound::with_powers(propagator, powers)
                    }
                    _ => SubspaceBound::new(propagator, x0, basis, steps),
                }
            };
            RigorousBounds {
                position: reduce(&position, self.shared.map(|s| &s.position)),
                first_order: reduce(&rates, self.shared.map(|s| &s.first_order)),
            }
        })
    }

    /// The rigorous bound of position directions, or with `first_order` of their images under
    /// `A'`.
    fn rigorous_bound(&self, first_order: bool) -> &SubspaceBound {
        let bounds = self.rigorous();
        if first_order {
            &bounds.first_order
        } else {
            &bounds.position
        }
    }

    /// The rigorous upper bound of `rho(l | R(t_k)) - <l, c_k>` for `l` the embedding of
    /// `l_pos`, or with `first_order` its image under `A'`.
    fn rigorous_half_width(&self, l_pos: &Vector, k: usize, first_order: bool) -> f64 {
        self.rigorous_bound(first_order).half_width(l_pos.as_slice(), k * self.tube.grid.substeps)
    }

    /// The state-space vector of a position-space direction.
    pub fn embed(&self, l_pos: &Vector) -> Vector {
        self.aircraft.model.embed_position(l_pos.as_slice())
    }

    /// The nominal (centre) position at sample `k`, world coordinates.
    pub fn position(&self, k: usize) -> Vector {
        Vector::from_column_slice(self.position_coordinates(k))
    }

    /// [`Self::position`] as the stored slice (no vector allocated).
    fn position_coordinates(&self, k: usize) -> &[f64] {
        let axes = self.aircraft.model.position_axes.len();
        &self.positions[k * axes..(k + 1) * axes]
    }

    /// The interval bound's `growth_k` along position direction `l_pos` (0 at the last sample),
    /// its tightest form.
    pub fn growth(&self, l_pos: &Vector, k: usize) -> f64 {
        self.growth_of(&self.growth_terms(l_pos, k), l_pos, k, true)
    }

    /// The terms of the interval bound's `growth_k` along `l_pos` (`None` at the last sample,
    /// where it is 0), for [`Self::growth_of`] with and without the rigorous first order.
    fn growth_terms(&self, l_pos: &Vector, k: usize) -> Option<GrowthTerms> {
        (k + 1 < self.tube.sample_count()).then(|| self.bound.growth_terms(self.tube, &self.embed(l_pos), k))
    }

    /// `growth_k(l_pos)` from its `terms`, the first order bounded by the rigorous per-step bound
    /// too if `precise`.
    fn growth_of(&self, terms: &Option<GrowthTerms>, l_pos: &Vector, k: usize, precise: bool) -> f64 {
        growth_with(terms, precise.then(|| self.rigorous_half_width(l_pos, k, true)))
    }

    fn trim_support(&self, l: &Vector, k: usize) -> f64 {
        l.dot(&self.aircraft.model.trim_at(self.tube.grid.time(k)))
    }

    /// The externals at sample `k` restricted to position, for many cheap support evaluations.
    fn position_externals(&self, k: usize) -> PositionExternals {
        self.tube.position_externals_in(k, &self.layout, self.position(k))
    }

    /// The best upper bound of the world support from the externals and `half_width`, an upper
    /// bound of the rigorous per-step bound's.
    fn outer_support_with(&self, l_pos: &Vector, k: usize, half_width: f64) -> f64 {
        let l = self.embed(l_pos);
        let rigorous = l.dot(&self.tube.centers[k]) + half_width;
        self.tube.external_support(&l, k).min(rigorous) + self.trim_support(&l, k)
    }

    /// The external ellipsoid reaching least far along `l_pos`, projected on position (world).
    fn tightest_external(&self, l_pos: &Vector, k: usize) -> Result<Ellipsoid> {
        let l = self.embed(l_pos);
        let best = (self.tube.external_half_widths(k, &l).into_iter().enumerate())
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map_or(0, |(d, _)| d);
        let e = self.tube.external_ellipsoid(best, k);
        let trim = self.aircraft.model.trim_at(self.tube.grid.time(k));
        Ellipsoid::from_parts_unchecked(e.center() + trim, e.shape().clone())
            .project(&self.aircraft.model.position_axes)
    }
}

/// `position_of(c_k + trim_at(t_k))` at every sample `k`, flat `[sample][position axis]`: entry
/// by entry `c_k,i + (x*_i + dx*_i/dt t_k)`, the sums and products those vector operations round.
fn world_positions(aircraft: &PreparedAircraft, tube: &ReachTube) -> Vec<f64> {
    let model = &aircraft.model;
    let axes = &model.position_axes;
    let mut positions = Vec::with_capacity(tube.sample_count() * axes.len());
    for (k, centre) in tube.centers.iter().enumerate() {
        let t = tube.grid.time(k);
        for &i in axes {
            positions.push(centre[i] + (model.trim_state[i] + model.trim_rate[i] * t));
        }
    }
    positions
}

/// The certificate of one pair.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PairCertificate {
    /// Names, `[first, second]`.
    pub pair: [String; 2],
    /// Every sample and interval passed.
    pub certified: bool,
    /// The least of all sample and interval margins (m).
    pub min_margin: f64,
    /// Where it occurs: the sample index, or the index of the interval's first sample.
    pub min_margin_index: usize,
    /// Its time (s): the sample time, or the start of the interval.
    pub min_margin_time: f64,
    /// Whether the least margin is at a sample (`"sample"`) or between samples (`"interval"`).
    pub min_margin_at: &'static str,
    /// Samples whose margin is negative.
    pub failed_samples: usize,
    /// Intervals whose margin is negative.
    pub failed_intervals: usize,
    /// Taylor orders of the interval bounds, `[first, second]`.
    pub interval_orders: [usize; 2],
    /// `margin_j` per sample (m).
    pub sample_margins: Vec<f64>,
    /// `interval_margin_j` for `[t_j, t_{j+1}]` (m), one fewer than samples.
    pub interval_margins: Vec<f64>,
    /// The direction used at each sample, flat `[sample][position axis]`.
    pub directions: Vec<f64>,
}

/// A direction worth trying at a sample (from the first aircraft towards the second): a guess,
/// for instance from the synthesis; it is checked like any other candidate.
#[derive(Debug, Clone)]
pub struct Hint {
    /// Sample index.
    pub sample: usize,
    /// Unit position-space direction.
    pub direction: Vector,
}

/// The relative size of [`rounding_allowance`]. The centres are recursions of up to
/// `samples * substeps` (320,000) steps in up to 64 states, whose rounding for dynamics that do
/// not expand is about `steps * n * 2^-53` (2.3e-9) of the coordinates' magnitude at most; the
/// supports and their difference add a few `2^-53` more.
pub const ROUNDING_RELATIVE: f64 = 1e-8;

/// What floating-point rounding may have taken from a margin (m) of two sets whose nominal world
/// positions are `first` and `second` (position axes): [`ROUNDING_RELATIVE`] of the magnitude
/// of the numbers the margin is a difference of, `|p_first|_1 + |p_second|_1 + separation`.
/// For the paper's quadrotors, about 3e-8 m.
pub fn rounding_allowance(first: &[f64], second: &[f64], separation: f64) -> f64 {
    let mut magnitude = separation.abs();
    for x in first.iter().chain(second) {
        magnitude += x.abs();
    }
    ROUNDING_RELATIVE * magnitude
}

/// Samples are certified in blocks of this many, each on its own (a block's first sample has
/// no previous direction to start from), so that the blocks can run on several threads with
/// the same result on any number of them. Per-sample work is uneven (failing samples search),
/// hence blocks much smaller than the horizon.
pub const SAMPLE_BLOCK: usize = 25;

/// Certifies that `first` and `second` keep `separation` apart (world position) on their
/// common grid, trying the `hints` besides its own candidates.
pub fn certify_pair(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    separation: f64,
    hints: &[Hint],
) -> Result<PairCertificate> {
    let axes = [first, second].map(|w| w.aircraft.model.position_axes.len());
    if axes[0] != axes[1] {
        // Their sets live in different position spaces: no direction separates them.
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!(
                "aircraft {} and {} must share a position space to be kept apart, they have {} and {} axes",
                first.aircraft.name, second.aircraft.name, axes[0], axes[1]
            ),
        )
        .at("aircraft"));
    }
    certify_pair_on(first, second, separation, hints, thread_limit() > 1)
}

/// [`certify_pair`], its blocks on the pool if `parallel` (one task per block, so that the
/// pool balances the uneven blocks), else in turn.
fn certify_pair_on(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    separation: f64,
    hints: &[Hint],
    parallel: bool,
) -> Result<PairCertificate> {
    let samples = first.tube.sample_count();
    let axes = first.aircraft.model.position_axes.len();
    let blocks: Vec<_> =
        (0..samples).step_by(SAMPLE_BLOCK).map(|s| s..(s + SAMPLE_BLOCK).min(samples)).collect();
    let threads = if parallel { blocks.len() } else { 1 };
    let steps = GaussianSteps::new(SEARCH_SEED, SEARCH_TRIALS, axes);
    let certified = map_on_threads(blocks, threads, |block| {
        certify_block(first, second, Pair { separation, hints, steps: &steps }, block)
    });
    let mut sample_margins = Vec::with_capacity(samples);
    let mut interval_margins = Vec::with_capacity(samples.saturating_sub(1));
    let mut directions = Vec::new();
    for block in certified {
        let block = block?;
        sample_margins.extend(block.sample_margins);
        interval_margins.extend(block.interval_margins);
        directions.extend(block.directions);
    }
    Ok(summarise(first, second, sample_margins, interval_margins, directions))
}

/// The margins and directions of a block of samples (the intervals that start there).
struct BlockMargins {
    sample_margins: Vec<f64>,
    interval_margins: Vec<f64>,
    directions: Vec<f64>,
}

/// A sample whose margins the externals alone do not prove, along its direction `l`.
struct Sample<'s, 'w> {
    first: &'s WorldTube<'w>,
    second: &'s WorldTube<'w>,
    l: &'s Vector,
    minus_l: &'s Vector,
    k: usize,
    /// The margin from the externals.
    margin: f64,
    separation: f64,
    allowance: f64,
    terms: &'s [Option<GrowthTerms>; 2],
}

impl Sample<'_, '_> {
    /// The sample's margin and its interval's, from the rigorous bounds bracketed from the
    /// block's anchors: from their upper bounds where, for the sample and for its interval
    /// each, those prove it or the lower ones show that the exact sums could not either (so
    /// each verdict is the exact sums'). Otherwise the anchors move to `l`, for the block's
    /// samples from here on, and give the upper bounds along `l` itself: the exact sums but
    /// for their rounding slack.
    #[inline(never)]
    fn rigorous_margins(&self, anchors: &mut Option<BlockAnchors>, block_end: usize) -> (f64, f64) {
        let (first, second, k) = (self.first, self.second, self.k);
        for moved in [false, true] {
            if let Some((lower, upper)) = anchors.as_ref().and_then(|a| a.bracket(first, second, self.l, k)) {
                let (upper, lower) = (self.margins(upper), self.margins(lower));
                // The margin and the interval's margin each decided: proved by the upper
                // bounds, or failing even with the lower ones (so failing with the exact sums).
                let sample_decided = upper.0 >= 0.0 || lower.0 < 0.0;
                let last = k + 1 == first.tube.sample_count();
                let interval_decided = last || upper.1 >= 0.0 || lower.1 < 0.0;
                if moved || (sample_decided && interval_decided) {
                    return upper;
                }
            }
            *anchors = Some(BlockAnchors::new(first, second, self.l, k..block_end));
        }
        // The fresh anchors have `k` as their first mark, so the loop returned.
        (f64::NEG_INFINITY, f64::NEG_INFINITY)
    }

    /// The margins with these upper bounds of the rigorous half-widths, in
    /// [`BlockAnchors`]' order.
    fn margins(&self, half_widths: [f64; 4]) -> (f64, f64) {
        let [position_first, position_second, rate_first, rate_second] = half_widths;
        let (first, second, k) = (self.first, self.second, self.k);
        let m = self.margin.max(
            -second.outer_support_with(self.minus_l, k, position_second)
                - first.outer_support_with(self.l, k, position_first)
                - self.separation
                - self.allowance,
        );
        let growth =
            growth_with(&self.terms[0], Some(rate_first)) + growth_with(&self.terms[1], Some(rate_second));
        (m, m - growth)
    }
}

/// `growth_j` from its `terms` (0 without them, at the last sample), the first order bounded by
/// the rigorous `half_width` too if given.
fn growth_with(terms: &Option<GrowthTerms>, half_width: Option<f64>) -> f64 {
    terms.as_ref().map_or(0.0, |terms| terms.total(half_width))
}

/// The [`AnchoredSums`] of a block's samples from `k` on, along the direction `l` of the last
/// sample whose rigorous bounds were summed exactly, in the order of the four half-widths a
/// sample's margins take: the position bound of the first aircraft along `l` and of the second
/// along `-l`, then their first-order bounds. The bounds are even in their direction (the
/// products `y_i y_j` of `-l` are those of `l`, bit for bit), so `l` serves for all four.
struct BlockAnchors([AnchoredSums; 4]);

impl BlockAnchors {
    fn slots<'t>(first: &'t WorldTube<'_>, second: &'t WorldTube<'_>) -> [&'t SubspaceBound; 4] {
        [
            first.rigorous_bound(false),
            second.rigorous_bound(false),
            first.rigorous_bound(true),
            second.rigorous_bound(true),
        ]
    }

    fn new(
        first: &WorldTube<'_>,
        second: &WorldTube<'_>,
        l: &Vector,
        samples: std::ops::Range<usize>,
    ) -> Self {
        let substeps = first.tube.grid.substeps;
        let marks: Vec<usize> = samples.map(|k| k * substeps).collect();
        let [a, b, c, d] = Self::slots(first, second);
        let anchor = |bound: &SubspaceBound| bound.anchored(l.as_slice(), &marks);
        BlockAnchors([anchor(a), anchor(b), anchor(c), anchor(d)])
    }

    /// Lower and upper bounds of the four half-widths along `l` at sample `k`, if a mark.
    fn bracket(
        &self,
        first: &WorldTube<'_>,
        second: &WorldTube<'_>,
        l: &Vector,
        k: usize,
    ) -> Option<([f64; 4], [f64; 4])> {
        let steps = k * first.tube.grid.substeps;
        let slots = Self::slots(first, second);
        let (mut lower, mut upper) = ([0.0; 4], [0.0; 4]);
        for s in 0..4 {
            (lower[s], upper[s]) = slots[s].bracket(&self.0[s], l.as_slice(), steps)?;
        }
        Some((lower, upper))
    }
}

/// What every block of a pair's certificate shares.
#[derive(Clone, Copy)]
struct Pair<'a> {
    separation: f64,
    hints: &'a [Hint],
    steps: &'a GaussianSteps,
}

fn certify_block(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    pair: Pair<'_>,
    block: std::ops::Range<usize>,
) -> Result<BlockMargins> {
    let Pair { separation, hints, steps } = pair;
    let samples = first.tube.sample_count();
    let mut out =
        BlockMargins { sample_margins: Vec::new(), interval_margins: Vec::new(), directions: Vec::new() };
    let mut previous: Option<Vector> = None;
    let mut anchors: Option<BlockAnchors> = None;
    for k in block.clone() {
        let mut guesses: Vec<Vector> = previous.iter().cloned().collect();
        guesses.extend(hints.iter().filter(|h| h.sample == k).map(|h| h.direction.clone()));
        // Cheap bounds first; the rigorous per-step ones only where the cheap ones do not
        // already prove the sample and its interval.
        let allowance =
            rounding_allowance(first.position_coordinates(k), second.position_coordinates(k), separation);
        let (l, cheap_margin) = best_direction(first, second, separation, k, &guesses, steps)?;
        let mut margin = cheap_margin - allowance;
        // One evaluation of each growth's terms serves the cheap and the precise form.
        let minus_l = -&l;
        let terms = [first.growth_terms(&l, k), second.growth_terms(&minus_l, k)];
        let mut interval = margin - (growth_with(&terms[0], None) + growth_with(&terms[1], None));
        if interval < 0.0 || margin < 0.0 {
            let case = Sample {
                first,
                second,
                l: &l,
                minus_l: &minus_l,
                k,
                margin,
                separation,
                allowance,
                terms: &terms,
            };
            (margin, interval) = case.rigorous_margins(&mut anchors, block.end);
        }
        if k + 1 < samples {
            out.interval_margins.push(interval);
        }
        out.sample_margins.push(margin);
        out.directions.extend_from_slice(l.as_slice());
        previous = Some(l);
    }
    Ok(out)
}

fn summarise(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    sample_margins: Vec<f64>,
    interval_margins: Vec<f64>,
    directions: Vec<f64>,
) -> PairCertificate {
    // NaN counts as the worst margin: it proves nothing.
    let key = |m: f64| if m.is_nan() { f64::NEG_INFINITY } else { m };
    let worst = |v: &[f64]| v.iter().copied().enumerate().min_by(|a, b| key(a.1).total_cmp(&key(b.1)));
    let (index, min_margin, at) = match (worst(&sample_margins), worst(&interval_margins)) {
        (Some(s), Some(i)) if key(i.1) < key(s.1) => (i.0, i.1, "interval"),
        (Some(s), _) => (s.0, s.1, "sample"),
        (None, _) => (0, f64::NAN, "sample"),
    };
    // NaN fails: it proves nothing.
    let failed = |v: &[f64]| v.iter().filter(|m| m.is_nan() || **m < 0.0).count();
    let failed_samples = failed(&sample_margins);
    let failed_intervals = failed(&interval_margins);
    PairCertificate {
        pair: [first.aircraft.name.clone(), second.aircraft.name.clone()],
        certified: failed_samples == 0 && failed_intervals == 0 && !sample_margins.is_empty(),
        min_margin,
        min_margin_index: index,
        min_margin_time: first.tube.grid.time(index),
        min_margin_at: at,
        failed_samples,
        failed_intervals,
        interval_orders: [first.bound.order(), second.bound.order()],
        sample_margins,
        interval_margins,
        directions,
    }
}

/// The direction with the best margin found at sample `k`, and that margin (from the external
/// ellipsoids). Candidates: the guesses (the previous sample's direction, hints), the centre
/// offset, the normal of the tightest projected externals; then a short local search.
fn best_direction(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    separation: f64,
    k: usize,
    guesses: &[Vector],
    steps: &GaussianSteps,
) -> Result<(Vector, f64)> {
    let (first_externals, second_externals) = (first.position_externals(k), second.position_externals(k));
    let cheap = |l: &Vector| PositionExternals::gap(&first_externals, &second_externals, l) - separation;
    let offset = second.position(k) - first.position(k);
    let mut candidates: Vec<Vector> =
        guesses.iter().filter(|g| g.norm() > 0.0).map(|g| g.normalize()).collect();
    if offset.norm() > 0.0 {
        candidates.push(offset.normalize());
    }
    if candidates.is_empty() {
        candidates.push(unit_axis(offset.len()));
    }
    let pick = |cands: &[Vector]| -> (Vector, f64) {
        cands.iter().map(|l| (l.clone(), cheap(l))).fold((cands[0].clone(), f64::NEG_INFINITY), |b, c| {
            if c.1 > b.1 {
                c
            } else {
                b
            }
        })
    };
    let (mut best, mut best_value) = pick(&candidates);
    if best_value < 0.0 {
        if let Some(normal) = separating_normal(first, second, &best, k)? {
            let value = cheap(&normal);
            if value > best_value {
                (best, best_value) = (normal, value);
            }
        }
    }
    if best_value < 0.0 {
        (best, best_value) = search_unit_direction(best, best_value, &cheap, steps, 0.93);
    }
    Ok((best, best_value))
}

/// The normal of the separating hyperplane of the two externals that reach least far towards
/// each other along `l`, if they are disjoint.
fn separating_normal(
    first: &WorldTube<'_>,
    second: &WorldTube<'_>,
    l: &Vector,
    k: usize,
) -> Result<Option<Vector>> {
    let a = first.tightest_external(l, k)?;
    let b = second.tightest_external(&(-l), k)?;
    Ok(match a.distance(&b) {
        Ok(Proximity::Separated { direction, .. }) => Some(direction),
        _ => None,
    })
}

fn unit_axis(n: usize) -> Vector {
    let mut e = Vector::zeros(n);
    if n > 0 {
        e[0] = 1.0;
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};

    fn quadrotor_worlds_test<T>(check: impl Fn(&[WorldTube<'_>]) -> T) -> T {
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let tubes = crate::solve::compute_outer_tubes(&prepared, &prepared.aircraft).unwrap();
        check(&crate::solve::world_tubes(&prepared.aircraft, &tubes))
    }

    #[test]
    fn the_stored_positions_are_the_nominal_positions_bit_for_bit() {
        quadrotor_worlds_test(|worlds| {
            for w in worlds {
                let model = &w.aircraft.model;
                for k in 0..w.tube.sample_count() {
                    let direct =
                        model.position_of(&(&w.tube.centers[k] + model.trim_at(w.tube.grid.time(k))));
                    let bits = |v: &Vector| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&w.position(k)), bits(&direct), "sample {k}");
                }
            }
        });
    }

    #[test]
    fn one_evaluation_of_the_growth_terms_gives_both_forms_the_rigorous_one_never_larger() {
        quadrotor_worlds_test(|worlds| {
            let w = &worlds[0];
            let last = w.tube.sample_count() - 1;
            for (k, angle) in [(0, 0.3), (57, 1.1), (150, 2.0), (last - 1, 2.9)] {
                let l = Vector::from_vec(vec![f64::cos(angle), f64::sin(angle), 0.2]).normalize();
                let terms = w.growth_terms(&l, k);
                let (cheap, precise) = (w.growth_of(&terms, &l, k, false), w.growth_of(&terms, &l, k, true));
                let fresh = w.bound.growth(w.tube, &w.embed(&l), k, None);
                assert_eq!(cheap.to_bits(), fresh.to_bits(), "sample {k}");
                assert!(precise <= cheap && precise > 0.0, "sample {k}: {precise} vs {cheap}");
                // A rigorous half-width that cannot win leaves every bit of the cheap form.
                let terms = terms.unwrap();
                assert_eq!(terms.total(Some(f64::INFINITY)).to_bits(), cheap.to_bits());
            }
            assert!(w.growth_terms(&Vector::from_vec(vec![1.0, 0.0, 0.0]), last).is_none());
            assert_eq!(w.growth(&Vector::from_vec(vec![1.0, 0.0, 0.0]), last), 0.0);
        });
    }

    #[test]
    fn the_certificate_is_the_same_in_parallel_blocks_and_in_turn() {
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let tubes = crate::solve::compute_outer_tubes(&prepared, &prepared.aircraft).unwrap();
        let worlds = crate::solve::world_tubes(&prepared.aircraft, &tubes);
        let hints = [Hint { sample: 150, direction: Vector::from_vec(vec![0.0, 1.0, 0.0]) }];
        let on = |parallel| certify_pair_on(&worlds[0], &worlds[1], 0.4, &hints, parallel).unwrap();
        let (parallel, in_turn) = (on(true), on(false));
        let bits = |c: &PairCertificate| -> Vec<u64> {
            [&c.sample_margins, &c.interval_margins, &c.directions]
                .into_iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(parallel.sample_margins.len(), tubes[0].sample_count());
        assert_eq!(parallel.interval_margins.len(), tubes[0].sample_count() - 1);
        assert_eq!(bits(&parallel), bits(&in_turn));
        // Some samples pass and some fail at this separation, so both paths are exercised.
        assert!(parallel.failed_samples > 0 && parallel.failed_samples < tubes[0].sample_count());
    }

    /// The margins as they were before the anchors: along the certificate's direction at each
    /// sample, the rigorous bounds summed from the first step wherever the externals do not
    /// prove the sample and its interval.
    fn exactly_summed_margins(
        first: &WorldTube<'_>,
        second: &WorldTube<'_>,
        separation: f64,
        c: &PairCertificate,
    ) -> (Vec<f64>, Vec<f64>) {
        let (samples, axes) = (first.tube.sample_count(), first.aircraft.model.position_axes.len());
        let (mut sample_margins, mut interval_margins) = (Vec::new(), Vec::new());
        for k in 0..samples {
            let l = Vector::from_column_slice(&c.directions[k * axes..(k + 1) * axes]);
            let minus_l = -&l;
            let allowance =
                rounding_allowance(first.position_coordinates(k), second.position_coordinates(k), separation);
            let cheap =
                PositionExternals::gap(&first.position_externals(k), &second.position_externals(k), &l);
            let mut margin = cheap - separation - allowance;
            let terms = [first.growth_terms(&l, k), second.growth_terms(&minus_l, k)];
            let growth = |precise| {
                first.growth_of(&terms[0], &l, k, precise) + second.growth_of(&terms[1], &minus_l, k, precise)
            };
            let mut interval = margin - growth(false);
            if interval < 0.0 || margin < 0.0 {
                let outer = |w: &WorldTube<'_>, l: &Vector| {
                    w.outer_support_with(l, k, w.rigorous_half_width(l, k, false))
                };
                margin = margin.max(-outer(second, &minus_l) - outer(first, &l) - separation - allowance);
                interval = margin - growth(true);
            }
            sample_margins.push(margin);
            if k + 1 < samples {
                interval_margins.push(interval);
            }
        }
        (sample_margins, interval_margins)
    }

    /// With the anchored sums every sample and interval gets the verdict that the exact sums
    /// give along the same direction (none of these lies within the bounds' rounding slack of
    /// zero), and a margin no larger; on a grid of four substeps per
    /// sample, with small control sets, at separations where some samples pass and some fail.
    #[test]
    fn anchored_bounds_give_the_verdicts_of_the_exact_sums() {
        let mut from_anchors = [0; 2];
        let quadrotor = [0.3, 0.45, 0.49, 0.6].map(|d| (true, d));
        let fixed_wing = [10.0, 30.0, 60.0, 100.0].map(|d| (false, d));
        for (samples, (is_quadrotor, separation)) in [12, 30, 120]
            .into_iter()
            .flat_map(|n| quadrotor.into_iter().chain(fixed_wing).map(move |c| (n, c)))
        {
            let mut s = parse_scenario(if is_quadrotor {
                include_str!("../../scenarios/quadrotor-pair.json")
            } else {
                include_str!("../../scenarios/fixedwing-pair.json")
            })
            .unwrap();
            (s.samples, s.substeps) = (samples, 4);
            for a in &mut s.aircraft {
                a.control_set.shape = crate::scenario::MatrixSpec::Diagonal {
                    diagonal: if is_quadrotor { vec![1e-4, 1e-12, 1e-12] } else { vec![4e-6, 4e-6] },
                };
            }
            let prepared = prepare(&s).unwrap();
            let tubes = crate::solve::compute_outer_tubes(&prepared, &prepared.aircraft).unwrap();
            let worlds = crate::solve::world_tubes(&prepared.aircraft, &tubes);
            let c = certify_pair_on(&worlds[0], &worlds[1], separation, &[], false).unwrap();
            let (exact_samples, exact_intervals) =
                exactly_summed_margins(&worlds[0], &worlds[1], separation, &c);
            for (ours, exact) in
                [(&c.sample_margins, &exact_samples), (&c.interval_margins, &exact_intervals)]
            {
                for (k, (ours, exact)) in ours.iter().zip(exact).enumerate() {
                    assert_eq!(*ours >= 0.0, *exact >= 0.0, "{separation} m, sample {k}: {ours} vs {exact}");
                    assert!(*ours <= *exact + 1e-12, "{separation} m, sample {k}: {ours} vs {exact}");
                    // Further from the exact margin than the rounding margins of anchors just
                    // moved to `l` take it: settled from an earlier sample's anchor.
                    if exact - ours > 1e-6 {
                        from_anchors[usize::from(*ours >= 0.0)] += 1;
                    }
                }
            }
        }
        // Both ways of settling a sample from an earlier sample's anchors were taken: failing
        // where the exact sums would fail too, and passing.
        assert!(from_anchors[0] > 0 && from_anchors[1] > 0, "{from_anchors:?}");
    }
}
