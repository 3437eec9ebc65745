//! The verifier's bounds against the exact support function (adaptive quadrature, independent
//! of the tubes): the margin it reports at a sample is never above the true margin along its
//! direction, and its bound between samples is never below the exact support at times between
//! samples; and on two far-apart aircraft it certifies, on two that meet it does not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Rng, Vector};
use reachguard::reach::ExactSupport;
use reachguard::scenario::{PreparedAircraft, PreparedScenario};
use reachguard::solve::{certify, compute_tubes};
use reachguard::verify::WorldTube;

fn embed(a: &PreparedAircraft, l_pos: &Vector) -> Vector {
    let mut l = Vector::zeros(a.model.state_dim());
    for (k, &axis) in a.model.position_axes.iter().enumerate() {
        l[axis] = l_pos[k];
    }
    l
}

/// The exact world support of aircraft `i` along position direction `l_pos` at time `t`.
fn exact_world_support(
    prepared: &PreparedScenario,
    exact: &mut ExactSupport,
    i: usize,
    l_pos: &Vector,
    t: f64,
) -> f64 {
    let a = &prepared.aircraft[i];
    let l = embed(a, l_pos);
    let s = exact.support(&l, t).unwrap();
    s.value + s.error + l.dot(&a.model.trim_at(t))
}

fn check_scenario(name: &str) {
    let prepared = common::scenario(name);
    let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
    let grid = prepared.grid;
    let mut rng = Rng::new(17);
    for (i, a) in prepared.aircraft.iter().enumerate() {
        let world = WorldTube::new(a, &tubes[i]);
        let mut exact = ExactSupport::new(&a.problem, grid.step(), 1e-10).unwrap();
        let dim = a.model.position_axes.len();
        let (mut largest_growth, mut largest_rise): (f64, f64) = (0.0, 0.0);
        for trial in 0..6 {
            let l_pos = if trial < dim {
                Vector::from_fn(dim, |k, _| if k == trial { 1.0 } else { 0.0 })
            } else {
                rng.unit(dim)
            };
            let l = embed(a, &l_pos);
            for j in (0..grid.samples).step_by(7) {
                let t = grid.time(j);
                let at_sample = tubes[i].outer_support(&l, j) + l.dot(&a.model.trim_at(t));
                let growth = world.growth(&l_pos, j);
                let bound = at_sample + growth;
                largest_growth = largest_growth.max(growth);
                let start = exact_world_support(&prepared, &mut exact, i, &l_pos, t);
                for sub in 1..=4 {
                    let s = t + grid.sample_step() * sub as f64 / 4.0;
                    let truth = exact_world_support(&prepared, &mut exact, i, &l_pos, s);
                    largest_rise = largest_rise.max(truth - start);
                    assert!(
                        truth <= bound + 1e-9 * (1.0 + bound.abs()),
                        "{name} {}: exact support {truth} at t = {s} above the interval bound {bound}",
                        a.name
                    );
                }
            }
        }
        eprintln!(
            "{name} {}: largest growth bound {largest_growth:.4} m, largest true rise {largest_rise:.4} m",
            a.name
        );
        // Not vacuous: within half again the largest true rise.
        assert!(
            largest_growth <= 1.5 * largest_rise + 1e-3,
            "{name} {}: {largest_growth} vs {largest_rise}",
            a.name
        );
    }
}

#[test]
fn the_interval_bound_holds_between_samples_quadrotor() {
    check_scenario("quadrotor-pair");
}

#[test]
fn the_interval_bound_holds_between_samples_fixedwing() {
    check_scenario("fixedwing-pair");
}

#[test]
fn reported_margins_are_below_the_true_margins() {
    for name in ["quadrotor-pair", "fixedwing-pair"] {
        let prepared = common::scenario(name);
        let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
        let certificate = certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[]).unwrap();
        let pair = &certificate.pairs[0];
        let dim = prepared.aircraft[0].model.position_axes.len();
        let step = prepared.grid.step();
        let mut exact: Vec<ExactSupport> =
            prepared.aircraft.iter().map(|a| ExactSupport::new(&a.problem, step, 1e-10).unwrap()).collect();
        for j in (0..=prepared.grid.samples).step_by(10) {
            let l = Vector::from_column_slice(&pair.directions[j * dim..(j + 1) * dim]);
            let t = prepared.grid.time(j);
            let (e0, rest) = exact.split_at_mut(1);
            let first = exact_world_support(&prepared, &mut e0[0], 0, &l, t);
            let second = exact_world_support(&prepared, &mut rest[0], 1, &(-&l), t);
            let truth = -second - first - prepared.scenario.separation;
            assert!(
                pair.sample_margins[j] <= truth + 1e-9 * (1.0 + truth.abs()),
                "{name} sample {j}: reported margin {} above the true margin {truth}",
                pair.sample_margins[j]
            );
        }
    }
}

#[test]
fn far_apart_aircraft_are_certified_and_meeting_ones_are_not() {
    let mut prepared = common::scenario("fixedwing-pair");
    // Move A 300 m up: the paths never come within 100 m.
    let mut s = prepared.scenario.clone();
    if let reachguard::scenario::ModelSpec::FixedWing { start, .. } = &mut s.aircraft[0].model {
        start[1] += 300.0;
    }
    if let Some(c) = s.aircraft[0].initial_set.center.as_mut() {
        c[1] += 300.0;
    }
    prepared = reachguard::scenario::prepare(&s).unwrap();
    let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
    let far = certify(&prepared.aircraft, &tubes, 10.0, &[]).unwrap();
    assert!(far.certified, "least margin {}", far.pairs[0].min_margin);
    let meeting = common::scenario("fixedwing-pair");
    let tubes = compute_tubes(&meeting, &meeting.aircraft).unwrap();
    let near = certify(&meeting.aircraft, &tubes, 10.0, &[]).unwrap();
    assert!(!near.certified);
    assert!(near.pairs[0].min_margin < 0.0);
}
