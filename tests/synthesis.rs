//! Control-set synthesis end to end (issue 3): the paper's two scenarios go from uncertified
//! initial tubes to certified final tubes; every synthesised set lies inside its original set
//! (checked by `Ellipsoid::contains_ellipsoid`, not by the LMI that produced it); the exact-support
//! method is at least as good as the matrix-norm method on the same programs; and impossible or
//! degenerate problems end with a clear status, never a panic or a wrong certificate.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use reachguard::scenario::{parse_scenario, prepare, SynthesisMethod};
use reachguard::solve::{solve, solve_with, InitialTubes, SolveOutcome, SolveRun};
use reachguard::synth::stage::StageProblem;
use reachguard::synth::SolveStatus;
use reachguard::ErrorCode;

#[test]
fn quadrotor_pair_is_certified_after_exact_support_synthesis() {
    common::synthesis::check_paper_scenario("quadrotor-pair");
}

#[test]
fn fixedwing_pair_is_certified_after_exact_support_synthesis() {
    common::synthesis::check_paper_scenario("fixedwing-pair");
}

/// `maximise log det Q` subject to every margin row of `stage` at least `required` (Part II as
/// it is; Part I with its margin fixed at the level the exact method reached), by `method`.
fn largest_set(stage: &StageProblem, method: SynthesisMethod, required: f64) -> f64 {
    let mut p = stage.clone();
    p.method = method;
    p.margin_weight = 0.0;
    p.k = 1.0;
    for row in &mut p.rows {
        row.offset -= required;
    }
    let out = p.solve().unwrap();
    assert!(out.status.is_solved(), "{method:?}: {:?}", out.status);
    out.log_det
}

#[test]
fn exact_support_keeps_larger_sets_than_matrix_norm_on_the_same_programs() {
    for name in ["quadrotor-pair", "fixedwing-pair"] {
        let (_, run) = common::synthesis::solved(name, SynthesisMethod::ExactSupport);
        for record in &run.stages {
            let required = if record.stage == "partI" { record.outcome.margin.max(0.0) * 0.999 } else { 0.0 };
            let exact = largest_set(&record.problem, SynthesisMethod::ExactSupport, required);
            let norm = largest_set(&record.problem, SynthesisMethod::MatrixNorm, required);
            let scaled = largest_set(&record.problem, SynthesisMethod::ScaledInitialSet, required);
            eprintln!(
                "{name} {} ({}, {} rows): log det exact {exact:.4}, matrix norm {norm:.4}, scaled {scaled:.4}",
                record.stage,
                record.aircraft,
                record.problem.rows.len()
            );
            assert!(exact >= norm - 1e-6, "{name} {}: exact {exact} < matrix norm {norm}", record.stage);
            assert!(norm >= scaled - 1e-6, "{name} {}: matrix norm {norm} < scaled {scaled}", record.stage);
        }
    }
}

#[test]
fn every_method_ends_with_a_status_and_a_certificate_only_when_true() {
    for name in ["quadrotor-pair", "fixedwing-pair"] {
        for method in [SynthesisMethod::ScaledInitialSet, SynthesisMethod::MatrixNorm] {
            let (_, run) = common::synthesis::solved(name, method);
            let r = &run.report;
            eprintln!("{name} {method:?}: {:?}", r.outcome);
            assert_eq!(r.certified, r.outcome == SolveOutcome::Certified);
            if r.certified {
                assert!(r.final_certificate.as_ref().unwrap().pairs.iter().all(|p| p.min_margin >= 0.0));
            }
        }
    }
}

fn scenario_text(separation: f64, control_a: &str, control_b: &str) -> String {
    // Two double integrators in the plane, states (x, y, vx, vy), inputs (ax, ay); B flies along
    // +x at y = 0, A along -x at y = 0.5.
    format!(
        r#"{{
        "horizon": 4.0, "samples": 80, "separation": {separation},
        "synthesis": {{ "yielding": "B" }},
        "aircraft": [
          {{ "name": "A",
             "model": {{ "kind": "linear", "a": [[0,0,1,0],[0,0,0,1],[0,0,0,0],[0,0,0,0]],
                        "b": [[0,0],[0,0],[1,0],[0,1]], "positionAxes": [0, 1] }},
             "initialSet": {{ "center": [2, 0.5, -0.5, 0], "shape": {{ "diagonal": [1e-4, 1e-4, 1e-4, 1e-4] }} }},
             "controlSet": {control_a} }},
          {{ "name": "B",
             "model": {{ "kind": "linear", "a": [[0,0,1,0],[0,0,0,1],[0,0,0,0],[0,0,0,0]],
                        "b": [[0,0],[0,0],[1,0],[0,1]], "positionAxes": [0, 1] }},
             "initialSet": {{ "center": [0, 0, 0.5, 0], "shape": {{ "diagonal": [1e-4, 1e-4, 1e-4, 1e-4] }} }},
             "controlSet": {control_b} }}
        ]
      }}"#
    )
}

fn run_text(text: &str) -> SolveRun {
    solve(&prepare(&parse_scenario(text).unwrap()).unwrap()).unwrap()
}

const BALL: &str = r#"{ "shape": { "diagonal": [0.04, 0.04] } }"#;

#[test]
fn a_solvable_planar_encounter_is_certified() {
    let run = run_text(&scenario_text(0.8, BALL, BALL));
    assert_eq!(run.report.outcome, SolveOutcome::Certified, "{:?}", run.report.attempts);
}

#[test]
fn an_impossible_separation_ends_infeasible_without_a_certificate() {
    let run = run_text(&scenario_text(50.0, BALL, BALL));
    let r = &run.report;
    assert!(!r.certified);
    assert_ne!(r.outcome, SolveOutcome::Certified);
    let last = r.attempts.last().unwrap();
    assert!(
        last.part_one.status.is_infeasible() || last.part_two.status.is_infeasible(),
        "{:?} / {:?}",
        last.part_one.status,
        last.part_two.status
    );
    assert!(r.control_sets.is_empty());
}

#[test]
fn control_sets_that_are_points_end_with_a_status() {
    let point = r#"{ "shape": { "diagonal": [0, 0] } }"#;
    let run = run_text(&scenario_text(1.0, point, point));
    let r = &run.report;
    assert!(!r.certified, "the nominal paths pass 0.5 m apart, closer than 1 m");
    let first = &r.attempts[0];
    // Nothing to shrink or move: decided without the solver.
    assert_eq!(first.part_one.iterations, 0);
    assert!(first.part_two.status.is_infeasible() || first.part_two.status == SolveStatus::NotRun);
}

#[test]
fn l_star_orthogonal_to_every_input_ends_with_a_status() {
    // Only x is actuated; the encounter needs y.
    let x_only = r#"{ "shape": { "diagonal": [0.04, 0] } }"#;
    let run = run_text(&scenario_text(1.0, x_only, x_only).replace(
        r#""synthesis": { "yielding": "B" }"#,
        r#""synthesis": { "yielding": "B", "lStar": [0, 1], "tau": 2.0 }"#,
    ));
    let r = &run.report;
    assert!(!r.certified);
    assert!(r.attempts.iter().all(|a| !a.part_two.status.is_solved() || a.certified == Some(false)));
}

#[test]
fn synthesis_needs_exactly_two_aircraft() {
    let mut s = parse_scenario(&scenario_text(1.0, BALL, BALL)).unwrap();
    let mut third = s.aircraft[1].clone();
    third.name = "C".into();
    s.aircraft.push(third);
    let err = solve(&prepare(&s).unwrap()).unwrap_err();
    assert_eq!((err.code, err.path.as_str()), (ErrorCode::OutOfRange, "aircraft"));
}

#[test]
fn a_pareto_sweep_trades_margin_for_volume() {
    let mut s = parse_scenario(&scenario_text(0.8, BALL, BALL)).unwrap();
    s.synthesis.pareto_k = vec![1.0, 0.1, 0.01];
    let run = solve(&prepare(&s).unwrap()).unwrap();
    let points = &run.report.pareto;
    assert_eq!(points.len(), 3);
    for w in points.windows(2) {
        // Smaller k: the yielding aircraft gives up volume for margin.
        assert!(w[1].part_one.margin >= w[0].part_one.margin - 1e-7, "{:?}", points);
        assert!(w[1].part_one.log_det <= w[0].part_one.log_det + 1e-7, "{:?}", points);
    }
}

#[test]
fn outer_initial_tubes_give_the_same_report_at_less_work() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/fixedwing-pair.json"))
        .unwrap();
    let prepared = prepare(&parse_scenario(&text).unwrap()).unwrap();
    let full = solve_with(&prepared, InitialTubes::Full).unwrap();
    let outer = solve_with(&prepared, InitialTubes::Outer).unwrap();
    let json = |run: &SolveRun| serde_json::to_string(&run.report).unwrap();
    assert_eq!(json(&full), json(&outer));
    for (f, o) in full.initial_tubes.iter().zip(&outer.initial_tubes) {
        assert!(!f.internal.is_empty() && o.internal.is_empty());
        assert_eq!(f.external, o.external);
    }
}
