//! A seeded sweep of scenarios that pass validation but sit at its edges: both paper scenarios
//! with short grids, few directions, control and initial sets scaled over many orders of
//! magnitude (some entries zero: degenerate sets), coincident or swapped starts, no separation
//! or a large one, every synthesis method, small and large `k`. Each goes through the whole
//! pipeline (parse, prepare, the tubes and the reach report, the certificate, `solve`); none
//! may panic, and each either succeeds or returns a structured error with a message. A `solve`
//! reported certified must carry a final certificate whose every margin is non-negative.
//!
//! Then random pairs of linear models (`A` up to strongly unstable, so that some tubes
//! overflow and must end in a structured error; some with disturbances) through the same
//! pipeline. Wherever `solve` certifies a scenario without a disturbance, pairs of trajectories
//! with the synthesised control sets are simulated, independently of the engine, as in
//! tests/certificate_soundness.rs: none may come closer than the separation, nor break the
//! certificate's own bound along its directions (a certificate inflated by half the separation
//! fails it at once).
//!
//! The invalid inputs have their own tests (tests/invalid_input.rs); this one looks for the
//! inputs that validation accepts and the numerics might not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use common::soundness::{campaign, describe, RELATIVE_SLACK};
use common::{scenario_text, Rng};
use reachguard::report::report_of;
use reachguard::scenario::{parse_scenario, prepare, PreparedScenario};
use reachguard::solve::{certify, compute_tubes, solve_with, InitialTubes, SolveRun};
use serde_json::Value;

/// Variants per paper scenario, and random linear pairs.
const CASES: usize = 60;
/// Simulated pairs per certified random system.
const SIMULATED_PAIRS: usize = 300;
const SEED: u64 = 0x0B05_7EE5;

/// `10^u`, `u` uniform in `[lo, hi)`.
fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    10f64.powf(lo + (hi - lo) * rng.uniform())
}

fn pick<'a>(rng: &mut Rng, options: &'a [&'a str]) -> &'a str {
    options[((rng.uniform() * options.len() as f64) as usize).min(options.len() - 1)]
}

/// Scales every diagonal entry of `shape` (a `{ "diagonal": [...] }`) by its own factor, and
/// sets some to zero (a degenerate set) with probability `zero`.
fn scale_diagonal(rng: &mut Rng, shape: &mut Value, lo: f64, hi: f64, zero: f64) {
    let Some(diagonal) = shape.get_mut("diagonal").and_then(Value::as_array_mut) else {
        return;
    };
    for d in diagonal.iter_mut() {
        let v = d.as_f64().unwrap();
        let scaled = if rng.uniform() < zero { 0.0 } else { v * log_uniform(rng, lo, hi) };
        *d = scaled.into();
    }
}

/// One edge-of-validity variant of `base` (a paper scenario as JSON).
fn variant(base: &Value, rng: &mut Rng) -> Value {
    let mut s = base.clone();
    s["samples"] = (1 + (rng.uniform() * 30.0) as u64).into();
    s["substeps"] = (1 + (rng.uniform() * 3.0) as u64).into();
    s["horizon"] = log_uniform(rng, -3.0, 2.5).into();
    s["separation"] = if rng.uniform() < 0.2 { 0.0 } else { log_uniform(rng, -6.0, 3.0) }.into();
    s["directions"]["count"] = (1 + (rng.uniform() * 12.0) as u64).into();
    s["synthesis"]["method"] = pick(rng, &["exactSupport", "scaledInitialSet", "matrixNorm"]).into();
    s["synthesis"]["k"] = log_uniform(rng, -9.0, 6.0).into();
    s["synthesis"]["yielding"] = pick(rng, &["A", "B"]).into();
    let start_mode = rng.uniform();
    let first_centre = s["aircraft"][0]["initialSet"]["center"].clone();
    let aircraft = s["aircraft"].as_array_mut().unwrap();
    let count = aircraft.len();
    for (i, a) in aircraft.iter_mut().enumerate() {
        scale_diagonal(rng, &mut a["controlSet"]["shape"], -14.0, 8.0, 0.15);
        scale_diagonal(rng, &mut a["initialSet"]["shape"], -14.0, 8.0, 0.1);
        if start_mode < 0.15 && i + 1 == count && !first_centre.is_null() {
            // Both aircraft start from the same point.
            a["initialSet"]["center"] = first_centre.clone();
        }
    }
    if (0.15..0.3).contains(&start_mode) {
        // The same aircraft, swapped: the yielding one is now the other.
        aircraft.reverse();
    }
    s
}

/// Runs `f`, failing the test (with the scenario) if it panics.
fn no_panic<T>(label: &str, text: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(value) => value,
        Err(_) => panic!("{label} panicked on\n{text}"),
    }
}

fn assert_structured(label: &str, text: &str, e: &reachguard::Error) {
    assert!(!e.message.is_empty(), "{label}: an error without a message ({e:?}) on\n{text}");
}

/// The pipeline on one scenario text; returns the prepared scenario and `solve`'s run if it
/// ran to a report.
fn run_pipeline(text: &str) -> Option<(PreparedScenario, SolveRun)> {
    let prepared = no_panic("parse and prepare", text, || parse_scenario(text).and_then(|s| prepare(&s)));
    let prepared: PreparedScenario = match prepared {
        Ok(p) => p,
        Err(e) => {
            assert_structured("prepare", text, &e);
            return None;
        }
    };
    let separation = prepared.scenario.separation;
    match no_panic("reach", text, || compute_tubes(&prepared, &prepared.aircraft)) {
        Ok(tubes) => {
            if let Err(e) = no_panic("report", text, || report_of(&prepared, &tubes, false)) {
                assert_structured("report", text, &e);
            }
            if let Err(e) = no_panic("certify", text, || certify(&prepared.aircraft, &tubes, separation, &[]))
            {
                assert_structured("certify", text, &e);
            }
        }
        Err(e) => assert_structured("reach", text, &e),
    }
    match no_panic("solve", text, || solve_with(&prepared, InitialTubes::Outer)) {
        Ok(run) => {
            let report = &run.report;
            if report.certified {
                let c = report.final_certificate.as_ref().expect("a certified solve has a final certificate");
                assert!(c.certified, "certified without a certified final certificate on\n{text}");
                for pair in &c.pairs {
                    let margins = pair.sample_margins.iter().chain(&pair.interval_margins);
                    assert!(margins.into_iter().all(|m| *m >= 0.0), "a negative margin certified on\n{text}");
                }
            }
            serde_json::to_string(report).expect("the report serialises");
            Some((prepared, run))
        }
        Err(e) => {
            assert_structured("solve", text, &e);
            None
        }
    }
}

/// Simulated pairs (tests/common/soundness.rs) with the synthesised control sets of a certified
/// `run`, when the aircraft have no disturbance (the campaign simulates the control alone):
/// none may come closer than the separation, nor break the certificate's own bound. Returns
/// whether it ran.
fn simulate_certified(prepared: &PreparedScenario, run: &SolveRun, text: &str, seed: u64) -> bool {
    let report = &run.report;
    let (Some(certificate), true) = (&report.final_certificate, report.certified) else {
        return false;
    };
    if prepared.aircraft.iter().any(|a| a.problem.inputs.len() != 1) {
        return false;
    }
    let controls = [&report.control_sets[0].synthesised, &report.control_sets[1].synthesised];
    let c = campaign(prepared, report, controls, certificate, seed, SIMULATED_PAIRS);
    let d = report.separation;
    assert!(
        c.violating_pairs == 0 && c.closest.distance >= d * (1.0 - RELATIVE_SLACK),
        "certified, but {} of {SIMULATED_PAIRS} simulated pairs came closer than {d}: closest {} on\n{text}",
        c.violating_pairs,
        describe(&c.closest)
    );
    true
}

/// A pair of random linear models (the same `n` and `m`, `A` possibly unstable, position on the
/// first one or two states) with random sets and an optional disturbance.
fn linear_pair(rng: &mut Rng) -> Value {
    let n = 2 + (rng.uniform() * 6.0) as usize;
    let m = 1 + (rng.uniform() * 3.0) as usize;
    let axes: Vec<usize> = if n >= 4 && rng.uniform() < 0.7 { vec![0, 1] } else { vec![0] };
    let scale = log_uniform(rng, -3.0, 2.0);
    let aircraft: Vec<Value> = (0..2)
        .map(|i| {
            let a: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| rng.normal() * scale).collect()).collect();
            let b: Vec<Vec<f64>> = (0..n).map(|_| (0..m).map(|_| rng.normal()).collect()).collect();
            let centre: Vec<f64> =
                (0..n).map(|j| if j == 0 { 3.0 * i as f64 } else { rng.normal() }).collect();
            let x0: Vec<f64> = (0..n).map(|_| log_uniform(rng, -6.0, 0.0)).collect();
            let u: Vec<f64> =
                (0..m).map(|_| if rng.uniform() < 0.1 { 0.0 } else { log_uniform(rng, -6.0, 1.0) }).collect();
            let mut aircraft = serde_json::json!({
                "name": if i == 0 { "A" } else { "B" },
                "model": { "kind": "linear", "a": a, "b": b, "positionAxes": axes },
                "initialSet": { "center": centre, "shape": { "diagonal": x0 } },
                "controlSet": { "shape": { "diagonal": u } },
            });
            if rng.uniform() < 0.3 {
                let w: Vec<f64> = (0..n).map(|_| log_uniform(rng, -8.0, -2.0)).collect();
                aircraft["disturbance"] = serde_json::json!({ "set": { "shape": { "diagonal": w } } });
            }
            aircraft
        })
        .collect();
    serde_json::json!({
        "horizon": log_uniform(rng, -1.0, 2.0),
        "samples": 1 + (rng.uniform() * 30.0) as u64,
        "separation": log_uniform(rng, -2.0, 0.5),
        "directions": { "count": 1 + (rng.uniform() * 10.0) as u64 },
        "synthesis": { "method": pick(rng, &["exactSupport", "scaledInitialSet", "matrixNorm"]), "k": log_uniform(rng, -3.0, 1.0) },
        "aircraft": aircraft,
    })
}

#[test]
fn random_linear_pairs_never_panic_and_their_certified_sets_keep_the_separation_in_simulation() {
    let mut rng = Rng::new(SEED ^ 1);
    let (mut solved, mut simulated) = (0, 0);
    for case in 0..CASES {
        let text = serde_json::to_string_pretty(&linear_pair(&mut rng)).unwrap();
        if let Some((prepared, run)) = run_pipeline(&text) {
            solved += 1;
            simulated += usize::from(simulate_certified(&prepared, &run, &text, SEED + case as u64));
        }
    }
    eprintln!(
        "random linear pairs: {solved} of {CASES} solved to a report, {simulated} certified and simulated"
    );
    // Enough of each for the sweep to mean something: it is seeded, so these counts are fixed.
    assert!(solved >= CASES / 2 && simulated >= CASES / 6, "{solved} solved, {simulated} simulated");
}

#[test]
fn edge_of_validity_scenarios_never_panic_and_their_certified_sets_keep_the_separation_in_simulation() {
    let mut rng = Rng::new(SEED);
    for name in ["quadrotor-pair", "fixedwing-pair"] {
        let base: Value = serde_json::from_str(scenario_text(name)).unwrap();
        let (mut solved, mut simulated) = (0, 0);
        for case in 0..CASES {
            let text = serde_json::to_string_pretty(&variant(&base, &mut rng)).unwrap();
            if let Some((prepared, run)) = run_pipeline(&text) {
                solved += 1;
                simulated += usize::from(simulate_certified(&prepared, &run, &text, SEED + case as u64));
            }
        }
        eprintln!(
            "{name}: {solved} of {CASES} variants solved to a report, {simulated} certified and simulated"
        );
        // Most variants are valid and solve to a report (certified or not): the sweep exercises
        // the numerics, not only the validation.
        assert!(
            solved >= CASES / 2 && simulated >= CASES / 10,
            "{name}: {solved} solved, {simulated} simulated"
        );
    }
}
