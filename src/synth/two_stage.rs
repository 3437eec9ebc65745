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

use super::data::{support_data_with, QuadratureCache, SupportData};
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

/// The support data `method` reads: the exact-support programs read the step roots alone, and
/// `abs_integral` is then the per-step bound, not the (costlier) quadrature.
fn computed_data(
    method: SynthesisMethod,
    problem: &crate::reach::ReachProblem,
    l: &Vector,
    (h, steps): (f64, usize),
    cache: &mut QuadratureCache,
) -> Result<SupportData> {
    support_data_with(problem, l, h, steps, cache, method != SynthesisMethod::ExactSupport)
}

fn steps_to(prepared: &PreparedScenario, sample: usize) -> (f64, usize) {
    (prepared.grid.step(), sample * prepared.grid.substeps)
}

/// The yielding aircraft B's support data along a constraint, as computed (not merged): its
/// Part I row follows from it ([`YieldingSupport::part_one_row`]), and so, once Part I is
/// solved, does the bound on B's final support ([`YieldingSupport::final_bound`]).
#[derive(Debug, Clone)]
pub struct YieldingSupport {
    /// B's support data along `l_B` at the constraint's sample, on its original control set.
    pub data: SupportData,
    /// `<l_B, trim(t)>`: the trim that world coordinates add to B's deviation coordinates.
    pub trim: f64,
    /// The constraint's sample.
    pub sample: usize,
}

/// B's support data along `constraint`; `cache` keeps B's quadratures between constraints.
pub fn yielding_support(
    prepared: &PreparedScenario,
    encounter: &Encounter,
    constraint: &Constraint,
    cache: &mut QuadratureCache,
) -> Result<YieldingSupport> {
    let b = &prepared.aircraft[encounter.yielding];
    let l_b = b.model.embed_position(&constraint.direction);
    let data = computed_data(
        prepared.scenario.synthesis.method,
        &b.problem,
        &l_b,
        steps_to(prepared, constraint.sample),
        cache,
    )?;
    let trim = l_b.dot(&b.model.trim_at(prepared.grid.time(constraint.sample)));
    Ok(YieldingSupport { data, trim, sample: constraint.sample })
}

impl YieldingSupport {
    /// Part I's margin row: `<l, c_A(t)> - rho(l | R_B(t))`, with the steps merged for fewer
    /// cones. `tubes` are the initial tubes (for the other aircraft's nominal position).
    pub fn part_one_row(
        &self,
        prepared: &PreparedScenario,
        tubes: &[ReachTube],
        encounter: &Encounter,
        constraint: &Constraint,
    ) -> Result<MarginRow> {
        let support = self.data.merged(MERGE_TOLERANCE, MAX_MERGED_STEPS)?;
        let l = Vector::from_column_slice(&constraint.direction);
        let other_nominal = l.dot(&nominal_position(prepared, tubes, encounter.other, constraint.sample));
        let b_constant = support.constant + self.trim;
        Ok(MarginRow { offset: other_nominal - b_constant, support, sample: self.sample })
    }

    /// An upper bound of `rho(l | R_B(t))` in world coordinates for B's final control set
    /// `E(q, Q^2)` of Part I's `outcome`: the per-step Cauchy–Schwarz bound
    /// `constant + <linear, q> + sum_k sqrt(h) |Q R_k|_F + remainder`, which is the verifier's
    /// rigorous bound too (so the two agree up to rounding). It is the bound of B's final
    /// problem computed afresh, `|Q R_k|_F` being `|R'_k|_F` for any root `R'_k` of the final
    /// set's step Gramian; only the cleaning of rounding noise differs.
    pub fn final_bound(&self, outcome: &StageOutcome) -> f64 {
        let m = outcome.q.len();
        let q = Vector::from_column_slice(&outcome.q);
        let q_root = Mat::from_column_slice(m, m, &outcome.shape_root);
        // The remainder bounds what cleaning dropped for |Q|_2 <= 1; the solver meets the
        // containment only to its tolerance, and |Q|_2 <= |Q|_F.
        let excess = (q_root.norm() - 1.0).max(0.0) * self.data.step_remainder;
        self.data.support_upper_bound(&q, &q_root) + excess + self.trim
    }
}

/// Part I's margin row for `constraint` ([`YieldingSupport::part_one_row`]).
pub fn part_one_row(
    prepared: &PreparedScenario,
    tubes: &[ReachTube],
    encounter: &Encounter,
    constraint: &Constraint,
    cache: &mut QuadratureCache,
) -> Result<MarginRow> {
    yielding_support(prepared, encounter, constraint, cache)?
        .part_one_row(prepared, tubes, encounter, constraint)
}

/// Part I from its rows.
pub fn part_one(method: SynthesisMethod, k: f64, rows: Vec<MarginRow>) -> StageProblem {
    StageProblem { method, k, margin_weight: 1.0, rows }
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
    let l_a = a.model.embed_position(&towards_b);
    let method = prepared.scenario.synthesis.method;
    computed_data(method, &a.problem, &l_a, steps_to(prepared, constraint.sample), cache)?
        .merged(MERGE_TOLERANCE, MAX_MERGED_STEPS)
}

/// Part II's margin row for `constraint` against B's final set, whose support along it is at
/// most `b_upper` ([`YieldingSupport::final_bound`]):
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};
    use crate::synth::data::step_support_data;
    use crate::synth::encounter::find_encounter;

    /// B's final bound from its original support data against the same bound computed afresh on
    /// B's final problem (the final set's own step Gramians), for the paper's two scenarios.
    #[test]
    fn the_final_bound_is_the_per_step_bound_of_the_final_problem() {
        for text in [
            include_str!("../../scenarios/quadrotor-pair.json"),
            include_str!("../../scenarios/fixedwing-pair.json"),
        ] {
            let prepared = prepare(&parse_scenario(text).unwrap()).unwrap();
            let tubes = crate::solve::compute_outer_tubes(&prepared, &prepared.aircraft).unwrap();
            let encounter = find_encounter(&prepared, &tubes).unwrap();
            let c =
                Constraint { sample: encounter.sample, direction: encounter.l_star.clone(), allowance: 0.0 };
            let support =
                yielding_support(&prepared, &encounter, &c, &mut QuadratureCache::default()).unwrap();
            let row = support.part_one_row(&prepared, &tubes, &encounter, &c).unwrap();
            let outcome = part_one(prepared.scenario.synthesis.method, 0.25, vec![row]).solve().unwrap();
            assert!(outcome.status.is_solved());
            let b_final = with_new_control_set(&prepared.aircraft[encounter.yielding], &outcome).unwrap();
            let l_b = b_final.model.embed_position(&c.direction);
            let (h, steps) = steps_to(&prepared, c.sample);
            let fresh = step_support_data(&b_final.problem, &l_b, h, steps).unwrap();
            let m = fresh.linear.len();
            let afresh = fresh.constant
                + fresh.step_bound(&Mat::identity(m, m))
                + l_b.dot(&b_final.model.trim_at(prepared.grid.time(c.sample)));
            let bound = support.final_bound(&outcome);
            assert!((bound - afresh).abs() <= 1e-9 * afresh.abs().max(1.0), "{bound} vs {afresh}");
        }
    }
}
