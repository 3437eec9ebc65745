//! Certificate soundness: when `solve` reports `certified: true`, simulated pairs of trajectories
//! whose controls stay in the synthesised control sets never come closer than the separation.
//!
//! Everything on the simulation side is independent of the engine: the synthesised sets come
//! from the report (absolute units), the dynamics are integrated by nalgebra's matrix exponential
//! on a grid four times finer than the samples (controls constant on each piece), and the nominal
//! trajectories are simulated from the sets' centres. Initial points are drawn on and in the
//! initial sets; controls on the boundary of (bang-bang) and inside the control sets, and, for
//! most pairs, adversarially: each aircraft plays the control that pushes it furthest towards the
//! other at a target time `T` (the exact maximiser of `<l, x(T)>` over controls constant on the
//! pieces, and the initial point maximising it too). The adversary aims `l` along the nominal
//! offset at and near the encounter, along the certificate's direction at its tightest samples
//! and intervals, and, for most of these pairs, along the direction of closest approach: at every
//! fine time the test maximises `min <l, p_second> - max <l, p_first>` over unit `l` (the
//! positions reachable with such controls, from the same costates; concave in `l`), whose
//! maximum is the distance of the two reachable position sets and is realised by the extremal
//! pair along the maximiser. The adversary targets the times where that distance is least,
//! times near them, and times anywhere on the horizon.
//!
//! Checked at every fine time point of the horizon:
//! - the distance of the two world positions is at least the separation;
//! - along the certificate's direction `l_j` (first aircraft towards the second), the gap
//!   `<l_j, p_second - p_first>` is at least `separation + margin` of the sample or interval
//!   (the certificate's bound itself, which holds for any controls in the sets).
//!
//! Negative control: the same strategy with the original control sets (whose tubes are not
//! certified) must bring some pair closer than the separation, or this test could not fail.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::soundness::{campaign, check_containment, describe, RELATIVE_SLACK};
use common::Rng;
use reachguard::solve::solve;

const PAIRS_PER_SCENARIO: usize = 2_000;

fn check_scenario(name: &str, seed: u64) {
    let start = std::time::Instant::now();
    let prepared = common::scenario(name);
    assert_eq!(prepared.aircraft.len(), 2);
    let run = solve(&prepared).unwrap();
    let report = &run.report;
    assert!(report.certified, "{name}: not certified ({:?})", report.outcome);
    let certificate = report.final_certificate.as_ref().expect("a certified report has a certificate");
    assert!(certificate.certified);
    assert_eq!(report.control_sets.len(), 2);
    for (set, a) in report.control_sets.iter().zip(&prepared.aircraft) {
        assert_eq!(set.name, a.name);
    }
    let solved = start.elapsed();
    let d = report.separation;
    let pair_cert = &certificate.pairs[0];
    eprintln!(
        "{name}: solved in {:.2} s; separation {d} m; certificate min margin {:.6e} m at t = {} s ({})",
        solved.as_secs_f64(),
        pair_cert.min_margin,
        pair_cert.min_margin_time,
        pair_cert.min_margin_at
    );
    let mut rng = Rng::new(seed ^ 0x5EED);
    for set in &report.control_sets {
        check_containment(&format!("{name}[{}]", set.name), &set.synthesised, &set.original, &mut rng);
    }

    // The synthesised control sets: no pair may come closer than the separation.
    let synthesised = [&report.control_sets[0].synthesised, &report.control_sets[1].synthesised];
    let c = campaign(&prepared, report, synthesised, certificate, seed, PAIRS_PER_SCENARIO);
    eprintln!(
        "{name}: synthesised sets, {PAIRS_PER_SCENARIO} pairs: closest {} (distance - separation = {:.3e} m, \
         certificate margin {:.3e} m); reachable position sets closest at t = {:.4} s, {:.9} m apart; worst \
         shortfall along a certificate direction {:.3e} m ({})",
        describe(&c.closest),
        c.closest.distance - d,
        pair_cert.min_margin,
        c.predicted.0,
        c.predicted.1,
        c.worst_bound_excess,
        c.worst_bound_at
    );
    assert!(
        c.violating_pairs == 0 && c.closest.distance >= d * (1.0 - RELATIVE_SLACK),
        "{name}: certified, but {} of {PAIRS_PER_SCENARIO} simulated pairs came closer than {d} m; closest {}",
        c.violating_pairs,
        describe(&c.closest)
    );

    // Negative control: the original control sets, the same strategy, aimed by the initial
    // (failing) certificate. Some pair must come closer than the separation.
    assert!(!report.initial.certified, "{name}: the initial tubes are already certified");
    let original = [&report.control_sets[0].original, &report.control_sets[1].original];
    let o = campaign(&prepared, report, original, &report.initial, seed + 1, PAIRS_PER_SCENARIO);
    eprintln!(
        "{name}: original sets, {PAIRS_PER_SCENARIO} pairs: {} came closer than {d} m; closest {}; reachable \
         position sets closest at t = {:.4} s (gap {:.6} m); worst shortfall along a certificate direction \
         {:.3e} m",
        o.violating_pairs,
        describe(&o.closest),
        o.predicted.0,
        o.predicted.1,
        o.worst_bound_excess
    );
    assert!(
        o.violating_pairs > 0 && o.closest.distance < d,
        "{name}: with the original control sets no simulated pair came closer than {d} m (closest {}): \
         the strategy is too weak for this test to fail",
        describe(&o.closest)
    );
    eprintln!("{name}: total {:.2} s", start.elapsed().as_secs_f64());
}

#[test]
fn quadrotor_certified_control_sets_keep_the_separation() {
    check_scenario("quadrotor-pair", 0xC0FFEE);
}

#[test]
fn fixedwing_certified_control_sets_keep_the_separation() {
    check_scenario("fixedwing-pair", 0xFEED);
}
