//! The paper's two stages as [`StageProblem`]s (DESIGN.md §3), all in world coordinates along
//! `l*` at `tau`:
//!
//! - Part I, the yielding aircraft B: keep the other aircraft's nominal position outside B's
//!   reach set and make it as far as possible, against `k log det Q_B`:
//!   `margin = <l*, c_A(tau)> - rho(l* | R_B(tau))`;
//! - Part II, the other aircraft A, once B's set is fixed: the largest set with
//!   `margin = -rho(-l* | R_A(tau)) - rho_up(l* | R_B(tau)) - d >= 0`, where `rho_up` is a sound
//!   upper bound of B's final support (the per-step bound), not the external ellipsoid of a
//!   safe set the paper used.
//!
//! The paper plans for `tau` alone. Here each stage takes a list of [`Constraint`]s, `(t_j, l_j)`
//! pairs, each giving one margin row; [`crate::solve`] starts from `(tau, l*)` and adds the
//! samples where the verifier finds the final tubes too close (a tube-wide synthesis by cutting
//! planes; with the one constraint it is the paper's problem).

use serde::Serialize;

use super::data::{step_support_data, support_data_cached, QuadratureCache, SupportData};
use super::encounter::{nominal_position, Encounter};
use super::stage::{MarginRow, StageOutcome, StageProblem};
use crate::ellipsoid::Ellipsoid;
use crate::error::Result;
use crate::linalg::{psd_sqrt, Mat, Vector};
use crate::reach::ReachTube;
use crate::scenario::{PreparedAircraft, PreparedScenario, SynthesisMethod};

/// A sample time and direction at which the stages keep the two aircraft apart.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Constraint {
    /// Sample index (`>= 1`: the initial sets are not the synthesis's to move).
    pub sample: usize,
    /// Unit direction in position space, from the yielding aircraft towards the other.
    pub direction: Vec<f64>,
    /// Extra margin Part II keeps at this sample (m): the verifier's bound on how much the two
    /// supports can grow until the next sample, so that the interval passes too.
    pub allowance: f64,
}

/// Margin Part II keeps beyond the allowance, for rounding between the stage's and the
/// verifier's evaluation of the same bound (m, plus the same fraction of the offset).
pub const MARGIN_SLACK: f64 = 1e-7;

/// Merging of steps for the exact-support cones ([`SupportData::merged`]): at most this much
/// looser at `Q = I`, and at most [`MAX_MERGED_STEPS`] steps per cone.
pub const MERGE_TOLERANCE: f64 = 3e-3;
/// See [`MERGE_TOLERANCE`].
pub const MAX_MERGED_STEPS: usize = 16;

fn stage_data(
    problem: &crate::reach::ReachProblem,
    l: &Vector,
    (h, steps): (f64, usize),
    cache: &mut QuadratureCache,
) -> Result<SupportData> {
    support_data_cached(problem, l, h, steps, cache)?.merged(MERGE_TOLERANCE, MAX_MERGED_STEPS)
}

fn steps_to(prepared: &PreparedScenario, sample: usize) -> (f64, usize) {
    (prepared.grid.step(), sample * prepared.grid.substeps)
}

/// Part I's margin row for `constraint`: `<l, c_A(t)> - rho(l | R_B(t))`. `tubes` are the
/// initial tubes (for the other aircraft's nominal position); `cache` keeps the yielding
/// aircraft's quadratures between constraints.
pub fn part_one_row(
    prepared: &PreparedScenario,
    tubes: &[ReachTube],
    encounter: &Encounter,
    constraint: &Constraint,
    cache: &mut QuadratureCache,
) -> Result<MarginRow> {
    let b = &prepared.aircraft[encounter.yielding];
    let l_b = b.model.embed_position(&constraint.direction);
    let support = stage_data(&b.problem, &l_b, steps_to(prepared, constraint.sample), cache)?;
    let l = Vector::from_column_slice(&constraint.direction);
    let other_nominal = l.dot(&nominal_position(prepared, tubes, encounter.other, constraint.sample));
    let b_constant = support.constant + l_b.dot(&b.model.trim_at(prepared.grid.time(constraint.sample)));
    Ok(MarginRow { offset: other_nominal - b_constant, support, sample: constraint.sample })
}

/// Part I from its rows.
pub fn part_one(method: SynthesisMethod, k: f64, rows: Vec<MarginRow>) -> StageProblem {
    StageProblem { method, k, margin_weight: 1.0, rows }
}

/// An upper bound of `rho(l | R_B(t_sample))` in world coordinates for B's final control set:
/// the per-step Cauchy–Schwarz bound, which is the verifier's rigorous bound too (so the two
/// agree up to rounding).
pub fn yielding_support_bound(
    prepared: &PreparedScenario,
    yielding_final: &PreparedAircraft,
    constraint: &Constraint,
) -> Result<f64> {
    let l_b = yielding_final.model.embed_position(&constraint.direction);
    let (h, steps) = steps_to(prepared, constraint.sample);
    let data = step_support_data(&yielding_final.problem, &l_b, h, steps)?;
    // In B's final coordinates its set is the unit ball: q = 0, Q = I.
    let m = data.linear.len();
    Ok(data.constant
        + data.step_bound(&Mat::identity(m, m))
        + l_b.dot(&yielding_final.model.trim_at(prepared.grid.time(constraint.sample))))
}

/// The other aircraft's support data along `-l` at the constraint's sample (it does not depend
/// on B's final set, so it can be kept between rounds); `cache` keeps that aircraft's
/// quadratures between constraints.
pub fn part_two_support(
    prepared: &PreparedScenario,
    encounter: &Encounter,
    constraint: &Constraint,
    cache: &mut QuadratureCache,
) -> Result<SupportData> {
    let a = &prepared.aircraft[encounter.other];
    let towards_b: Vec<f64> = constraint.direction.iter().map(|v| -v).collect();
    stage_data(&a.problem, &a.model.embed_position(&towards_b), steps_to(prepared, constraint.sample), cache)
}

/// Part II's margin row for `constraint` against B's final set, whose support along it is at
/// most `b_upper` ([`yielding_support_bound`]):
/// `-rho(-l | R_A(t)) - rho_up(l | R_B(t)) - d - allowance`, less [`MARGIN_SLACK`].
pub fn part_two_row(
    prepared: &PreparedScenario,
    encounter: &Encounter,
    constraint: &Constraint,
    a_support: SupportData,
    b_upper: f64,
) -> MarginRow {
    let a = &prepared.aircraft[encounter.other];
    let towards_b: Vec<f64> = constraint.direction.iter().map(|v| -v).collect();
    let l_a = a.model.embed_position(&towards_b);
    let a_constant = a_support.constant + l_a.dot(&a.model.trim_at(prepared.grid.time(constraint.sample)));
    let offset = -a_constant - b_upper - prepared.scenario.separation - constraint.allowance;
    let slack = MARGIN_SLACK * (1.0 + offset.abs());
    MarginRow { offset: offset - slack, support: a_support, sample: constraint.sample }
}

/// Part II from its rows.
pub fn part_two(method: SynthesisMethod, rows: Vec<MarginRow>) -> StageProblem {
    StageProblem { method, k: 1.0, margin_weight: 0.0, rows }
}

/// `aircraft` with its control set replaced by the stage's `E(q, Q^2)` (normalised), in
/// absolute units `E(p + P^{1/2} q, P^{1/2} Q^2 P^{1/2})`.
pub fn with_new_control_set(aircraft: &PreparedAircraft, outcome: &StageOutcome) -> Result<PreparedAircraft> {
    let m = outcome.q.len();
    let root_p = psd_sqrt(aircraft.control_set.shape())?;
    let q = Vector::from_column_slice(&outcome.q);
    let root_q = Mat::from_column_slice(m, m, &outcome.shape_root);
    let centre = aircraft.control_set.center() + &root_p * q;
    let factor = &root_p * &root_q;
    let control_set = Ellipsoid::new(centre, &factor * factor.transpose())?;
    let mut updated = aircraft.clone();
    updated.problem.inputs[0].set =
        Ellipsoid::new(control_set.center() - &aircraft.model.trim_input, control_set.shape().clone())?;
    updated.control_set = control_set;
    Ok(updated)
}
