//! The verifier's bounds against the exact support function (adaptive quadrature, independent
//! of the tubes): the margin it reports at a sample is never above the true margin along its
//! direction, and its bound between samples is never below the exact support at times between
//! samples; and on two far-apart aircraft it certifies, on two that meet it does not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::Vector;
use reachguard::reach::ExactSupport;
use reachguard::solve::{certify, compute_tubes};

#[test]
fn the_interval_bound_holds_between_samples_quadrotor() {
    common::verifier::check_scenario("quadrotor-pair");
}

#[test]
fn the_interval_bound_holds_between_samples_fixedwing() {
    common::verifier::check_scenario("fixedwing-pair");
}

#[test]
fn the_least_clamped_diagonal_is_its_scalar_definition_bit_for_bit() {
    common::kernels::check_least_clamped_diagonal();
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
            let first = common::verifier::exact_world_support(&prepared, &mut e0[0], 0, &l, t);
            let second = common::verifier::exact_world_support(&prepared, &mut rest[0], 1, &(-&l), t);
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

#[test]
fn aircraft_in_different_position_spaces_get_an_error_not_a_certificate() {
    let mut text: serde_json::Value =
        serde_json::from_str(include_str!("../scenarios/quadrotor-pair.json")).unwrap();
    // A planar double integrator beside the two quadrotors (three position axes each).
    text["aircraft"].as_array_mut().unwrap().push(serde_json::json!({
        "name": "C",
        "model": { "kind": "linear", "a": [[0,0,1,0],[0,0,0,1],[0,0,0,0],[0,0,0,0]],
                   "b": [[0,0],[0,0],[1,0],[0,1]], "positionAxes": [0, 1] },
        "initialSet": { "center": [5, 5, 0, 0], "shape": { "diagonal": [0.01, 0.01, 0.01, 0.01] } },
        "controlSet": { "shape": { "diagonal": [0.01, 0.01] } }
    }));
    let scenario = reachguard::scenario::parse_scenario(&text.to_string()).unwrap();
    let prepared = reachguard::scenario::prepare(&scenario).unwrap();
    let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
    let e = certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[]).unwrap_err();
    assert_eq!((e.code, e.path.as_str()), (reachguard::ErrorCode::DimensionMismatch, "aircraft"));
    assert!(e.message.contains("A and C"), "{}", e.message);
}

/// Two static 1-D aircraft, intervals `[a - 7, a + 7]` and `[b - 7, b + 7]`.
fn static_pair(a: f64, b: f64, separation: f64) -> reachguard::scenario::PreparedScenario {
    let aircraft = |name: &str, x: f64| {
        serde_json::json!({
            "name": name,
            "model": { "kind": "linear", "a": [[0.0]], "b": [[1.0]] },
            "initialSet": { "center": [x], "shape": [[49.0]] },
            "controlSet": { "shape": [[0.0]] }
        })
    };
    let text = serde_json::json!({
        "horizon": 1.0, "samples": 4, "separation": separation, "directions": { "count": 1 },
        "aircraft": [aircraft("A", a), aircraft("B", b)]
    });
    reachguard::scenario::prepare(&reachguard::scenario::parse_scenario(&text.to_string()).unwrap()).unwrap()
}

fn initial_certificate(prepared: &reachguard::scenario::PreparedScenario) -> reachguard::solve::Certificate {
    let tubes = compute_tubes(prepared, &prepared.aircraft).unwrap();
    certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[]).unwrap()
}

#[test]
fn far_from_the_origin_rounding_does_not_certify_overlapping_sets() {
    // An 18 m gap against 20 m of separation: margin -2 m near the origin. At 1e17 m, where
    // doubles are 16 m apart, the half-widths of 7 m round away: without the rounding
    // allowance every margin there came out +12 m, certified.
    let near = initial_certificate(&static_pair(0.0, 32.0, 20.0));
    assert!(!near.certified);
    assert!((near.pairs[0].min_margin + 2.0).abs() < 1e-6, "{}", near.pairs[0].min_margin);
    let far = initial_certificate(&static_pair(1e17, 1e17 + 32.0, 20.0));
    assert!(!far.certified, "least margin {}", far.pairs[0].min_margin);
    assert!(far.pairs.iter().all(|p| p.sample_margins.iter().all(|&m| m < 0.0)));
    let prepared = static_pair(1e17, 1e17 + 32.0, 20.0);
    let report = reachguard::report::reach_report(&prepared).unwrap();
    assert!(!report.closest[0].outer_sets_separated, "{}", report.closest[0].separation_margin);
    // Far from the origin but apart by much more than the allowance: still certified.
    let apart = initial_certificate(&static_pair(1e6, 1e6 + 100.0, 20.0));
    assert!(apart.certified, "least margin {}", apart.pairs[0].min_margin);
    let allowance = reachguard::verify::rounding_allowance(&[1e6], &[1e6 + 100.0], 20.0);
    assert!((apart.pairs[0].min_margin - (100.0 - 14.0 - 20.0 - allowance)).abs() < 1e-6);
}
