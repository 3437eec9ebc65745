//! The whole pipeline of `reachguard solve`: initial tubes and their (failing) certificate, the
//! encounter, Part I and Part II under the `k` schedule, the final tubes, and the independent
//! certificate of the final tubes. Every outcome is data ([`SolveReport`]); only malformed input
//! or a numerical failure of the engine itself is an error.
//!
//! Rounds (tube-wide synthesis by cutting planes): the stages first keep the aircraft apart at
//! `(tau, l*)` only, as in the paper. The final tubes then go to the verifier; where it finds a
//! sample or an interval too close, the worst sample of each such run becomes one more
//! constraint `(t_j, l_j)` (the verifier's direction there), with an allowance for the growth
//! until the next sample; and the stages run again, at most [`MAX_ROUNDS`] rounds and
//! [`MAX_CONSTRAINTS`] constraints.
//!
//! The `k` schedule (paper §3: "if it is not feasible, the scalarization factor is too large"):
//! start at the scenario's `k`; after an attempt whose Part II is not solved, or whose rounds
//! end without a certificate, multiply `k` by [`K_DECREASE`] and try again (keeping the
//! constraints found), at most [`MAX_K_ATTEMPTS`] attempts in all. A Part I that is infeasible
//! ends the schedule (its feasible set does not depend on `k`).

use serde::Serialize;

use crate::error::{Error, ErrorCode, Result};
use crate::limits;
use crate::linalg::Vector;
use crate::reach::parallel::{join, map_on_threads, thread_limit};
use crate::reach::{
    compute_outer_tube, compute_outer_tube_reusing, compute_tubes_reusing, InternalForm, ReachTube, TubeJob,
};
use crate::report::{set_report, SetReport};
use crate::scenario::{PreparedAircraft, PreparedScenario, SynthesisMethod};
use crate::synth::data::QuadratureCache;
use crate::synth::encounter::{check_two_aircraft, find_encounter, Encounter};
use crate::synth::stage::MarginRow;
use crate::synth::two_stage::{
    part_one, part_two, part_two_row, part_two_support, with_new_control_set, yielding_support, Constraint,
    YieldingSupport,
};
use crate::synth::{SolveStatus, StageOutcome, StageProblem, SupportData};
use crate::verify::{certify_pair, Hint, PairCertificate, SharedPowers, WorldTube};

/// Factor applied to `k` after a failed attempt.
pub const K_DECREASE: f64 = 0.25;
/// Most attempts of the `k` schedule.
pub const MAX_K_ATTEMPTS: usize = 10;
/// Most synthesis-and-verification rounds per attempt.
pub const MAX_ROUNDS: usize = 12;
/// Most constraints `(t_j, l_j)` the rounds may add up to.
pub const MAX_CONSTRAINTS: usize = 48;

/// Added to a known constraint's allowance beyond the verifier's shortfall there (m), so the
/// next round clears it rather than meeting it exactly.
const SHORTFALL_SLACK: f64 = 1e-4;

/// The certificate of a set of tubes: every pair.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Certificate {
    /// Every pair is certified.
    pub certified: bool,
    /// Per pair.
    pub pairs: Vec<PairCertificate>,
}

impl Certificate {
    /// The least margin over all pairs (m).
    pub fn min_margin(&self) -> f64 {
        self.pairs.iter().map(|p| p.min_margin).fold(f64::INFINITY, f64::min)
    }
}

/// One attempt of the `k` schedule.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Attempt {
    /// The `k` of Part I.
    pub k: f64,
    /// Synthesis-and-verification rounds run.
    pub rounds: usize,
    /// Constraints in use after the attempt.
    pub constraints: usize,
    /// Part I (yielding aircraft).
    pub part_one: StageOutcome,
    /// Part II (other aircraft); `not_run` if Part I failed.
    pub part_two: StageOutcome,
    /// Whether the final tubes of this attempt were certified (absent if Part II failed).
    pub certified: Option<bool>,
    /// The least certificate margin of this attempt (m), if verified.
    pub min_margin: Option<f64>,
}

/// A point of the Pareto sweep.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ParetoPoint {
    /// `k`.
    pub k: f64,
    /// Part I.
    pub part_one: StageOutcome,
    /// Part II.
    pub part_two: StageOutcome,
}

/// A synthesised control set beside the original.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ControlSetResult {
    /// Aircraft name.
    pub name: String,
    /// Its original control set (absolute units).
    pub original: SetReport,
    /// The synthesised one (absolute units).
    pub synthesised: SetReport,
    /// `log det Q` in normalised coordinates: `log(volume(new) / volume(original))`, `<= 0`.
    pub log_volume_ratio: f64,
}

/// Overall outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveOutcome {
    /// Control sets found and the final tubes certified.
    Certified,
    /// Control sets found but no attempt's final tubes could be certified.
    NotCertified,
    /// Part I failed (infeasible or a solver problem) in every attempt.
    PartOneFailed,
    /// Part II failed in every attempt.
    PartTwoFailed,
}

/// The result of `solve`.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct SolveReport {
    /// Engine name and version.
    pub engine: String,
    /// Scenario name.
    pub scenario: Option<String>,
    /// Method of both stages.
    pub method: SynthesisMethod,
    /// Required separation (m).
    pub separation: f64,
    /// Names of the aircraft `[yielding, other]`.
    pub roles: [String; 2],
    /// `tau`, `l*` and who yields.
    pub encounter: Encounter,
    /// The constraints `(t_j, l_j)` the stages kept, `(tau, l*)` first.
    pub constraints: Vec<Constraint>,
    /// Certificate of the initial tubes (expected to fail on a conflict).
    pub initial: Certificate,
    /// The attempts of the `k` schedule, in order.
    pub attempts: Vec<Attempt>,
    /// Overall outcome.
    pub outcome: SolveOutcome,
    /// `true` only when the final tubes are certified.
    pub certified: bool,
    /// `k` of the attempt the result comes from (the last one run).
    pub k: f64,
    /// The control sets of that attempt (empty if Part II never solved).
    pub control_sets: Vec<ControlSetResult>,
    /// Certificate of that attempt's final tubes.
    pub final_certificate: Option<Certificate>,
    /// The Pareto sweep over `synthesis.paretoK`.
    pub pareto: Vec<ParetoPoint>,
}

/// The stage programs of the attempt the result comes from (for export and cross-checks).
#[derive(Debug, Clone)]
pub struct StageRecord {
    /// `"partI"` or `"partII"`.
    pub stage: &'static str,
    /// Aircraft name.
    pub aircraft: String,
    /// The program's data.
    pub problem: StageProblem,
    /// Its outcome.
    pub outcome: StageOutcome,
}

/// A report and the stage programs behind it.
#[derive(Debug, Clone)]
pub struct SolveRun {
    /// The report.
    pub report: SolveReport,
    /// The stages of the reported attempt.
    pub stages: Vec<StageRecord>,
    /// The tubes of the original control sets (outer only from [`InitialTubes::Outer`]).
    pub initial_tubes: Vec<ReachTube>,
    /// The aircraft with their synthesised control sets and their outer tubes (no internal
    /// approximations: see [`compute_outer_tubes`]; [`compute_tubes`] gives full ones), if
    /// Part II solved.
    pub final_tubes: Option<(Vec<PreparedAircraft>, Vec<ReachTube>)>,
}

/// Tubes of every aircraft, their internal approximations kept as factors (formed into shapes
/// where read: the cheaper form unless nearly every shape is read).
pub fn compute_tubes(prepared: &PreparedScenario, aircraft: &[PreparedAircraft]) -> Result<Vec<ReachTube>> {
    tubes_of(prepared, aircraft, Some(InternalForm::Factors), Vec::new())
}

/// [`compute_tubes`] with the internal shapes formed at every sample as the tubes are computed
/// ([`InternalForm::Shapes`]): for callers that read every shape (a report with all of them).
pub fn compute_tubes_with_shapes(
    prepared: &PreparedScenario,
    aircraft: &[PreparedAircraft],
) -> Result<Vec<ReachTube>> {
    tubes_of(prepared, aircraft, Some(InternalForm::Shapes), Vec::new())
}

/// Outer tubes of every aircraft (no internal approximations): what the verifier needs.
pub fn compute_outer_tubes(
    prepared: &PreparedScenario,
    aircraft: &[PreparedAircraft],
) -> Result<Vec<ReachTube>> {
    tubes_of(prepared, aircraft, None, Vec::new())
}

/// The tubes of `aircraft`, natively in the memory of the `old` tubes
/// ([`compute_tubes_reusing`]).
fn tubes_of(
    prepared: &PreparedScenario,
    aircraft: &[PreparedAircraft],
    with_internal: Option<InternalForm>,
    old: Vec<ReachTube>,
) -> Result<Vec<ReachTube>> {
    let jobs: Vec<TubeJob<'_>> = aircraft.iter().map(|a| (&a.problem, a.directions.as_slice())).collect();
    compute_tubes_reusing(&jobs, &prepared.grid, with_internal, old)
}

/// Certifies every pair of `aircraft` with their `tubes`; the `hints` are tried for the pair of
/// the first two aircraft.
pub fn certify(
    aircraft: &[PreparedAircraft],
    tubes: &[ReachTube],
    separation: f64,
    hints: &[Hint],
) -> Result<Certificate> {
    certify_worlds(&world_tubes(aircraft, tubes), separation, hints)
}

/// Every aircraft's tube in world coordinates with its interval bound, one aircraft per thread.
pub fn world_tubes<'a>(aircraft: &'a [PreparedAircraft], tubes: &'a [ReachTube]) -> Vec<WorldTube<'a>> {
    world_tubes_sharing(aircraft, tubes, &[])
}

/// [`world_tubes`] whose rigorous bounds share each aircraft's powers in `shared` (one per
/// aircraft, in order; none past its end) with its other tubes: the same bits.
fn world_tubes_sharing<'a>(
    aircraft: &'a [PreparedAircraft],
    tubes: &'a [ReachTube],
    shared: &'a [SharedPowers],
) -> Vec<WorldTube<'a>> {
    let jobs: Vec<_> = aircraft.iter().zip(tubes).enumerate().collect();
    map_on_threads(jobs, thread_limit(), |(i, (a, t))| WorldTube::sharing(a, t, shared.get(i)))
}

/// [`certify`] of tubes already in world coordinates.
pub fn certify_worlds(worlds: &[WorldTube<'_>], separation: f64, hints: &[Hint]) -> Result<Certificate> {
    let mut pairs = Vec::new();
    for i in 0..worlds.len() {
        for j in i + 1..worlds.len() {
            let hints = if (i, j) == (0, 1) { hints } else { &[] };
            pairs.push(certify_pair(&worlds[i], &worlds[j], separation, hints)?);
        }
    }
    Ok(Certificate { certified: pairs.iter().all(|p| p.certified), pairs })
}

/// The planning state shared by the attempts: the scenario, its initial tubes, the encounter,
/// and the constraints with their cached support data.
struct Planner<'a> {
    prepared: &'a PreparedScenario,
    tubes: &'a [ReachTube],
    encounter: &'a Encounter,
    method: SynthesisMethod,
    constraints: Vec<Constraint>,
    part_one_rows: Vec<MarginRow>,
    /// B's support data along each constraint, for its rows and its final support's bound.
    yielding_supports: Vec<YieldingSupport>,
    part_two_supports: Vec<SupportData>,
    /// The quadratures of the yielding aircraft's support data (Part I rows).
    yielding_quadratures: QuadratureCache,
    /// The quadratures of the other aircraft's support data (Part II).
    other_quadratures: QuadratureCache,
    /// The last Part I solved and what follows from it alone.
    part_one_memo: Option<PartOneMemo>,
}

/// A solved Part I, B's final aircraft and B's per-step support bound along each constraint,
/// kept for the next round: a round that only raised allowances poses the very same Part I
/// (the same `k` and rows; Part I's rows do not depend on the allowances), so its solve, the
/// bounds and B's final tube need not be computed again.
struct PartOneMemo {
    k: f64,
    rows: usize,
    problem: StageProblem,
    outcome: StageOutcome,
    b_final: PreparedAircraft,
    b_bounds: Vec<f64>,
}

/// One round's synthesis (both stages) without verification.
struct Synthesis {
    records: Vec<StageRecord>,
    part_one: StageOutcome,
    part_two: StageOutcome,
    finals: Option<Vec<PreparedAircraft>>,
}

impl<'a> Planner<'a> {
    fn new(prepared: &'a PreparedScenario, tubes: &'a [ReachTube], encounter: &'a Encounter) -> Result<Self> {
        let mut planner = Planner {
            prepared,
            tubes,
            encounter,
            method: prepared.scenario.synthesis.method,
            constraints: Vec::new(),
            part_one_rows: Vec::new(),
            yielding_supports: Vec::new(),
            part_two_supports: Vec::new(),
            yielding_quadratures: QuadratureCache::default(),
            other_quadratures: QuadratureCache::default(),
            part_one_memo: None,
        };
        let first =
            Constraint { sample: encounter.sample, direction: encounter.l_star.clone(), allowance: 0.0 };
        // No allowance yet: the initial tubes' growth (full control sets) would overstate it; the
        // rounds raise it from the final tubes.
        planner.add(first)?;
        Ok(planner)
    }

    fn add(&mut self, c: Constraint) -> Result<()> {
        let (prepared, tubes, encounter) = (self.prepared, self.tubes, self.encounter);
        let (yielding, other) = (&mut self.yielding_quadratures, &mut self.other_quadratures);
        let (b_support, a_support) = join(
            || yielding_support(prepared, encounter, &c, yielding),
            || part_two_support(prepared, encounter, &c, other),
        );
        let b_support = b_support?;
        self.part_one_rows.push(b_support.part_one_row(prepared, tubes, encounter, &c)?);
        self.yielding_supports.push(b_support);
        self.part_two_supports.push(a_support?);
        self.constraints.push(c);
        Ok(())
    }

    /// Raises each constraint's allowance to the interval growth of `tubes` along it (never
    /// lowers it, so the rounds cannot cycle).
    fn update_allowances(&mut self, worlds: &[WorldTube<'_>]) {
        let (b, a) = (&worlds[self.encounter.yielding], &worlds[self.encounter.other]);
        for c in &mut self.constraints {
            let l = Vector::from_column_slice(&c.direction);
            let growth = b.growth(&l, c.sample) + a.growth(&(-&l), c.sample);
            c.allowance = c.allowance.max(growth);
        }
    }

    /// `+1` if the yielding aircraft is the certificate's first (its directions then point from
    /// the yielding aircraft to the other, like the constraints'), else `-1`.
    fn orientation(&self) -> f64 {
        if self.encounter.yielding == 0 {
            1.0
        } else {
            -1.0
        }
    }

    /// Directions from the first aircraft to the second, for the verifier.
    fn hints(&self) -> Vec<Hint> {
        let sign = self.orientation();
        self.constraints
            .iter()
            .map(|c| Hint { sample: c.sample, direction: Vector::from_column_slice(&c.direction) * sign })
            .collect()
    }

    /// Adds a constraint at the worst sample of every run of failing samples or intervals, with
    /// the verifier's direction there. Returns how many were added.
    /// Adds a constraint at the worst sample of each failing run; where that constraint is
    /// already in use (the verifier's bounds are looser than the stage's exact support), raises
    /// its allowance by the shortfall instead. Returns how many constraints were added or raised.
    fn add_failures(&mut self, certificate: &PairCertificate) -> Result<usize> {
        let sign = self.orientation();
        let dim = self.encounter.l_star.len();
        let mut changed = 0;
        for sample in worst_of_failing_runs(certificate) {
            let direction: Vec<f64> =
                certificate.directions[sample * dim..(sample + 1) * dim].iter().map(|v| v * sign).collect();
            let known = self.constraints.iter_mut().find(|c| {
                c.sample == sample
                    && c.direction.iter().zip(&direction).map(|(x, y)| x * y).sum::<f64>() > 0.999
            });
            if let Some(c) = known {
                c.allowance += -margin_at(certificate, sample) + SHORTFALL_SLACK;
                changed += 1;
            } else if self.constraints.len() < MAX_CONSTRAINTS {
                self.add(Constraint { sample, direction, allowance: 0.0 })?;
                changed += 1;
            }
        }
        Ok(changed)
    }

    fn synthesise(&mut self, k: f64) -> Result<Synthesis> {
        Ok(self.synthesise_beside(k, &mut |_, _| None)?.0)
    }

    /// [`Self::synthesise`], and `beside(b_final, part_one_repeated)` once Part I is solved:
    /// natively on another thread while Part II is solved (B's final set is known by then), in
    /// wasm, or on one thread, after Part II and only if it is solved. (A `dyn` closure: one
    /// copy of this function in the wasm module.)
    fn synthesise_beside(
        &mut self,
        k: f64,
        beside: &mut (dyn FnMut(&PreparedAircraft, bool) -> Option<Result<ReachTube>> + Send),
    ) -> Result<(Synthesis, Option<Result<ReachTube>>)> {
        let (prepared, encounter) = (self.prepared, self.encounter);
        let (b, a) = (&prepared.aircraft[encounter.yielding], &prepared.aircraft[encounter.other]);
        let rows = self.part_one_rows.len();
        let repeated = self.part_one_memo.take().filter(|m| m.k == k && m.rows == rows);
        let part_one_repeated = repeated.is_some();
        let memo = match repeated {
            Some(memo) => memo,
            None => {
                let first = part_one(self.method, k, self.part_one_rows.clone());
                let outcome = first.solve()?;
                if !outcome.status.is_solved() {
                    let records = vec![part_one_record(b, first, &outcome)];
                    let part_two = not_run(a);
                    let synthesis = Synthesis { records, part_one: outcome, part_two, finals: None };
                    return Ok((synthesis, None));
                }
                let b_final = with_new_control_set(b, &outcome)?;
                let b_bounds = self.yielding_supports.iter().map(|s| s.final_bound(&outcome)).collect();
                PartOneMemo { k, rows, problem: first, outcome, b_final, b_bounds }
            }
        };
        let rows = (self.constraints.iter().zip(&self.part_two_supports).zip(&memo.b_bounds))
            .map(|((c, support), &b_upper)| part_two_row(prepared, encounter, c, support.clone(), b_upper))
            .collect();
        let second = part_two(self.method, rows);
        let (part_two_outcome, beside) = if thread_limit() > 1 {
            join(|| second.solve(), || beside(&memo.b_final, part_one_repeated))
        } else {
            let outcome = second.solve();
            let solved = outcome.as_ref().is_ok_and(|o| o.status.is_solved());
            (outcome, if solved { beside(&memo.b_final, part_one_repeated) } else { None })
        };
        let part_two_outcome = part_two_outcome?;
        let records = vec![
            part_one_record(b, memo.problem.clone(), &memo.outcome),
            StageRecord {
                stage: "partII",
                aircraft: a.name.clone(),
                problem: second,
                outcome: part_two_outcome.clone(),
            },
        ];
        let finals = if part_two_outcome.status.is_solved() {
            let mut finals = prepared.aircraft.clone();
            finals[encounter.other] = with_new_control_set(a, &part_two_outcome)?;
            finals[encounter.yielding] = memo.b_final.clone();
            Some(finals)
        } else {
            None
        };
        let part_one = memo.outcome.clone();
        self.part_one_memo = Some(memo);
        Ok((Synthesis { records, part_one, part_two: part_two_outcome, finals }, beside))
    }
}

fn part_one_record(b: &PreparedAircraft, problem: StageProblem, outcome: &StageOutcome) -> StageRecord {
    StageRecord { stage: "partI", aircraft: b.name.clone(), problem, outcome: outcome.clone() }
}

/// Per run of consecutive samples whose margin or following interval fails, the sample with the
/// least margin (sample 0 excluded: the initial sets are given).
/// The least of the margins at sample `j` and over the interval that starts there (which the
/// allowance of a constraint at `j` covers), `-inf` if NaN.
fn margin_at(c: &PairCertificate, j: usize) -> f64 {
    let interval = c.interval_margins.get(j).copied().unwrap_or(f64::INFINITY);
    let m = c.sample_margins[j].min(interval);
    if m.is_nan() {
        f64::NEG_INFINITY
    } else {
        m
    }
}

fn worst_of_failing_runs(c: &PairCertificate) -> Vec<usize> {
    let worst_at = |j: usize| margin_at(c, j);
    let mut picks = Vec::new();
    let mut run: Option<(usize, f64)> = None;
    for j in 1..c.sample_margins.len() {
        let m = worst_at(j);
        if m < 0.0 {
            run = match run {
                Some((best, value)) if value <= m => Some((best, value)),
                _ => Some((j, m)),
            };
        } else if let Some((best, _)) = run.take() {
            picks.push(best);
        }
    }
    picks.extend(run.map(|(best, _)| best));
    picks
}

fn not_run(aircraft: &PreparedAircraft) -> StageOutcome {
    let m = aircraft.model.input_dim();
    StageOutcome {
        status: SolveStatus::NotRun,
        iterations: 0,
        objective: f64::NAN,
        q: vec![0.0; m],
        shape_root: vec![0.0; m * m],
        log_det: f64::NAN,
        margin: f64::NAN,
        rows: 0,
    }
}

/// The last round of an attempt: its synthesis, final tubes' certificate, and round count.
struct Round {
    synthesis: Synthesis,
    certificate: Option<Certificate>,
    tubes: Option<Vec<ReachTube>>,
    rounds: usize,
}

/// Runs the rounds of one attempt at `k`: synthesise, verify, add the failures, repeat. Each
/// round's tubes are computed in the memory of the last round's (the first round's in that of
/// the `spare` ones), B's while Part II is solved.
fn attempt(
    planner: &mut Planner<'_>,
    k: f64,
    mut spare: Vec<ReachTube>,
    shared: &[SharedPowers],
) -> Result<Round> {
    let prepared = planner.prepared;
    let separation = prepared.scenario.separation;
    let (yielding, other) = (planner.encounter.yielding, planner.encounter.other);
    let mut rounds = 0;
    let mut previous_tubes: Option<Vec<ReachTube>> = None;
    loop {
        rounds += 1;
        let mut old: Vec<Option<ReachTube>> = previous_tubes
            .take()
            .unwrap_or_else(|| std::mem::take(&mut spare))
            .into_iter()
            .map(Some)
            .collect();
        let mut old_tube = |i: usize| old.get_mut(i).and_then(Option::take);
        let (mut old_b, old_a) = (old_tube(yielding), old_tube(other));
        // A repeated Part I is the previous round's, and so is B's final set and its tube.
        let (synthesis, b_tube) =
            planner.synthesise_beside(k, &mut |b_final, repeated| match old_b.take() {
                Some(tube) if repeated => Some(Ok(tube)),
                old_b => Some(outer_tube_in(prepared, b_final, old_b)),
            })?;
        let Some(finals) = &synthesis.finals else {
            return Ok(Round { synthesis, certificate: None, tubes: None, rounds });
        };
        let b_tube = match b_tube {
            Some(tube) => tube?,
            None => outer_tube_in(prepared, &finals[yielding], None)?,
        };
        let a_tube = outer_tube_in(prepared, &finals[other], old_a)?;
        let tubes = if yielding == 0 { vec![b_tube, a_tube] } else { vec![a_tube, b_tube] };
        let worlds = world_tubes_sharing(finals, &tubes, shared);
        let certificate = certify_worlds(&worlds, separation, &planner.hints())?;
        let before = planner.constraints.iter().map(|c| c.allowance).collect::<Vec<_>>();
        planner.update_allowances(&worlds);
        let raised =
            planner.constraints.iter().zip(&before).any(|(c, b)| c.allowance > *b * (1.0 + 1e-9) + 1e-12);
        if certificate.certified || rounds >= MAX_ROUNDS {
            return Ok(Round { synthesis, certificate: Some(certificate), tubes: Some(tubes), rounds });
        }
        let added = match certificate.pairs.first() {
            Some(pair) => planner.add_failures(pair)?,
            None => 0,
        };
        if added == 0 && !raised {
            return Ok(Round { synthesis, certificate: Some(certificate), tubes: Some(tubes), rounds });
        }
        drop(worlds);
        previous_tubes = Some(tubes);
    }
}

/// The outer tube of `aircraft`, natively in the memory of the `old` tube if there is one.
fn outer_tube_in(
    prepared: &PreparedScenario,
    aircraft: &PreparedAircraft,
    old: Option<ReachTube>,
) -> Result<ReachTube> {
    let (problem, grid, directions) = (&aircraft.problem, &prepared.grid, aircraft.directions.as_slice());
    match old {
        Some(old) => compute_outer_tube_reusing(problem, grid, directions, old),
        None => compute_outer_tube(problem, grid, directions),
    }
}

/// Which initial tubes [`solve_with`] hands back in [`SolveRun::initial_tubes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialTubes {
    /// Outer only: all that the pipeline uses, at about half the work (the report is the same).
    Outer,
    /// With their internal approximations too, for display.
    Full,
}

/// Runs the whole pipeline on a two-aircraft scenario, handing back full initial tubes.
pub fn solve(prepared: &PreparedScenario) -> Result<SolveRun> {
    solve_with(prepared, InitialTubes::Full)
}

/// Runs the whole pipeline on a two-aircraft scenario.
pub fn solve_with(prepared: &PreparedScenario, initial_tubes: InitialTubes) -> Result<SolveRun> {
    check_synthesis_limits(prepared)?;
    let separation = prepared.scenario.separation;
    let internal = (initial_tubes == InitialTubes::Full).then_some(InternalForm::Factors);
    let tubes = tubes_of(prepared, &prepared.aircraft, internal, Vec::new())?;
    // The initial certificate is only reported, never read by the planning: natively the two run
    // at once (the certificate of the unseparated sets, whose failing samples the verifier
    // searches hardest, took about a ninth of a quadrotor `solve`).
    // Each aircraft's rigorous-bound powers serve its initial and every round's tubes.
    let shared: Vec<SharedPowers> = prepared.aircraft.iter().map(|_| SharedPowers::default()).collect();
    let initial_certificate =
        || certify_worlds(&world_tubes_sharing(&prepared.aircraft, &tubes, &shared), separation, &[]);
    let (initial, plan) = join(initial_certificate, || plan(prepared, &tubes, &shared));
    let (initial, plan) = (initial?, plan?);
    let Plan { encounter, method, constraints, attempts, last, k, pareto } = plan;
    let Round { synthesis, certificate: final_certificate, tubes: last_tubes, .. } = last;
    let outcome = outcome_of(&synthesis, final_certificate.as_ref());
    let control_sets = control_set_results(prepared, &synthesis);
    let roles = [encounter.yielding, encounter.other].map(|i| prepared.aircraft[i].name.clone());
    let report = SolveReport {
        engine: format!("reachguard {}", env!("CARGO_PKG_VERSION")),
        scenario: prepared.scenario.name.clone(),
        method,
        separation,
        roles,
        encounter,
        constraints,
        initial,
        attempts,
        outcome,
        certified: outcome == SolveOutcome::Certified,
        k,
        control_sets,
        final_certificate,
        pareto,
    };
    let final_tubes = synthesis.finals.clone().zip(last_tubes);
    Ok(SolveRun { report, stages: synthesis.records, initial_tubes: tubes, final_tubes })
}

/// What the synthesis needs of a scenario, checked before the initial tubes: two aircraft, and
/// programs within [`limits::MAX_SYNTHESIS_INPUTS`] (they would otherwise run for hours on a
/// scenario `reach` takes in milliseconds).
fn check_synthesis_limits(prepared: &PreparedScenario) -> Result<()> {
    check_two_aircraft(prepared)?;
    for (i, a) in prepared.aircraft.iter().enumerate() {
        let inputs = a.control_set.dim();
        if inputs > limits::MAX_SYNTHESIS_INPUTS {
            return Err(Error::new(
                ErrorCode::LimitExceeded,
                format!(
                    "solve designs control sets of at most {} inputs, this one has {inputs} \
                     (reach and certify take up to {})",
                    limits::MAX_SYNTHESIS_INPUTS,
                    limits::MAX_INPUT_DIM
                ),
            )
            .at(&format!("aircraft[{i}].controlSet.shape")));
        }
    }
    Ok(())
}

/// What the planning hands back to [`solve_with`]'s report.
struct Plan {
    encounter: Encounter,
    method: SynthesisMethod,
    constraints: Vec<Constraint>,
    attempts: Vec<Attempt>,
    /// The last attempt's last round.
    last: Round,
    /// The last attempt's `k`.
    k: f64,
    pareto: Vec<ParetoPoint>,
}

/// The encounter, the attempts of the `k` schedule on the initial `tubes`, and the Pareto sweep.
fn plan(prepared: &PreparedScenario, tubes: &[ReachTube], shared: &[SharedPowers]) -> Result<Plan> {
    let options = &prepared.scenario.synthesis;
    let encounter = find_encounter(prepared, tubes)?;
    let mut planner = Planner::new(prepared, tubes, &encounter)?;
    let mut attempts = Vec::new();
    let mut k = options.k;
    let mut last: Option<Round> = None;
    for index in 0..MAX_K_ATTEMPTS {
        if index > 0 {
            k *= K_DECREASE;
        }
        let spare = last.take().and_then(|round| round.tubes).unwrap_or_default();
        let round = attempt(&mut planner, k, spare, shared)?;
        let certificate = round.certificate.as_ref();
        attempts.push(Attempt {
            k,
            rounds: round.rounds,
            constraints: planner.constraints.len(),
            part_one: round.synthesis.part_one.clone(),
            part_two: round.synthesis.part_two.clone(),
            certified: certificate.map(|c| c.certified),
            min_margin: certificate.map(Certificate::min_margin),
        });
        let done =
            certificate.is_some_and(|c| c.certified) || round.synthesis.part_one.status.is_infeasible();
        last = Some(round);
        if done {
            break;
        }
    }
    let pareto = options
        .pareto_k
        .iter()
        .map(|&k| {
            let s = planner.synthesise(k)?;
            Ok(ParetoPoint { k, part_one: s.part_one, part_two: s.part_two })
        })
        .collect::<Result<Vec<_>>>()?;
    let Some(last) = last else {
        return Err(Error::new(ErrorCode::Numerical, "the k schedule ran no attempt"));
    };
    let (method, constraints) = (planner.method, planner.constraints);
    Ok(Plan { encounter, method, constraints, attempts, last, k, pareto })
}

fn outcome_of(s: &Synthesis, certificate: Option<&Certificate>) -> SolveOutcome {
    match certificate {
        Some(c) if c.certified => SolveOutcome::Certified,
        Some(_) => SolveOutcome::NotCertified,
        None if !s.part_one.status.is_solved() => SolveOutcome::PartOneFailed,
        None => SolveOutcome::PartTwoFailed,
    }
}

fn control_set_results(prepared: &PreparedScenario, s: &Synthesis) -> Vec<ControlSetResult> {
    let Some(finals) = &s.finals else { return Vec::new() };
    prepared
        .aircraft
        .iter()
        .zip(finals)
        .map(|(original, synthesised)| ControlSetResult {
            name: original.name.clone(),
            original: set_report(&original.control_set),
            synthesised: set_report(&synthesised.control_set),
            log_volume_ratio: s
                .records
                .iter()
                .find(|r| r.aircraft == original.name)
                .map_or(0.0, |r| r.outcome.log_det),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};

    #[test]
    fn a_round_that_only_raises_allowances_repeats_part_one_and_nothing_else_does() {
        let s = parse_scenario(include_str!("../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let tubes = compute_outer_tubes(&prepared, &prepared.aircraft).unwrap();
        let encounter = find_encounter(&prepared, &tubes).unwrap();
        let mut planner = Planner::new(&prepared, &tubes, &encounter).unwrap();
        // `beside` learns whether Part I repeats; it runs at least whenever Part II is solved.
        let round = |planner: &mut Planner<'_>, k| {
            let mut seen = None;
            let (synthesis, _) = planner
                .synthesise_beside(k, &mut |_, repeated| {
                    seen = Some(repeated);
                    None
                })
                .unwrap();
            (synthesis, seen)
        };
        let (first, repeated) = round(&mut planner, 1.0);
        assert_eq!(repeated, Some(false));
        planner.constraints[0].allowance += 0.05;
        let (again, repeated) = round(&mut planner, 1.0);
        assert_eq!(repeated, Some(true));
        // The kept Part I is the one posed afresh; Part II sees the raised allowance.
        let fresh = part_one(planner.method, 1.0, planner.part_one_rows.clone()).solve().unwrap();
        assert_eq!((&again.part_one.q, &again.part_one.shape_root), (&fresh.q, &fresh.shape_root));
        assert!(again.part_two.log_det < first.part_two.log_det - 1e-3);
        let (third, repeated) = round(&mut planner, 0.5);
        assert!(third.part_one.status.is_solved() && repeated != Some(true));
        let direction = vec![0.0, 1.0, 0.0];
        planner.add(Constraint { sample: 150, direction, allowance: 0.0 }).unwrap();
        let (fourth, repeated) = round(&mut planner, 0.5);
        assert!(fourth.part_one.status.is_solved() && repeated != Some(true));
    }
}
