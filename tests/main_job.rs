//! The main job: `reachguard reach SCENARIO` prints the tubes as JSON, and on both paper
//! scenarios the initial reach sets at the closest time clearly overlap (as in the paper).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use reachguard::report::reach_report;

#[test]
fn paper_scenarios_collide_at_the_closest_time() {
    for (name, tau) in [("quadrotor-pair", 4.0), ("fixedwing-pair", 10.0)] {
        let report = reach_report(&common::scenario(name)).unwrap();
        assert_eq!(report.closest.len(), 1);
        let c = &report.closest[0];
        assert!((c.time - tau).abs() < 1e-9, "{name}: closest at {} s", c.time);
        assert!(!c.outer_sets_separated, "{name}: outer sets already separated");
        // Overlap is proven, not just unproven separation: reachable states closer than d.
        assert!(c.separation_violated, "{name}: inner sets {} apart", c.inner_distance_upper_bound);
        assert!(c.inner_distance_upper_bound < 0.5 * report.separation, "{name}: overlap not clear");
    }
}

#[test]
fn cli_prints_models_sets_and_tubes() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/quadrotor-pair.json");
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_reachguard")).args(["reach", path]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let times = json["times"].as_array().unwrap();
    assert_eq!(times.len(), 201);
    let a = &json["aircraft"][0];
    assert_eq!(a["model"]["a"].as_array().unwrap().len(), 10);
    assert_eq!(a["model"]["b"][0].as_array().unwrap().len(), 3);
    assert_eq!(a["centers"].as_array().unwrap().len(), 201 * 10);
    let per_shape = 201 * 100;
    assert_eq!(a["external"].as_array().unwrap().len(), 30 * per_shape);
    assert_eq!(a["internal"].as_array().unwrap().len(), 30 * per_shape);
    assert_eq!(json["closest"][0]["outerSetsSeparated"], false);
    // The first centre is the nominal start state.
    assert_eq!(a["centers"][0], 1.6);
}

#[test]
fn projections_for_drawing_nest_inner_inside_outer() {
    use reachguard::reach::{compute_tube, outer_outline_2d, project_sample};
    let prepared = common::scenario("quadrotor-pair");
    let a = &prepared.aircraft[0];
    let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
    let k = prepared.grid.nearest_sample(4.0);
    let offset = a.model.trim_at(prepared.grid.time(k));
    let xy = project_sample(&tube, k, &[0, 1], &offset).unwrap();
    assert_eq!(xy.external.len(), 30);
    // Every projected internal lies inside every projected external (inner ⊆ true ⊆ outer).
    for inner in &xy.internal {
        for p in inner.boundary_2d(64).unwrap() {
            let x = reachguard::linalg::Vector::from_vec(p.to_vec());
            assert!(xy.external.iter().all(|e| e.contains(&x, 1e-9)));
        }
    }
    assert_eq!(outer_outline_2d(&xy.external, 180).unwrap().len(), 180);
    // 3-D projections for the 3-D view.
    let xyz = project_sample(&tube, k, &[0, 1, 2], &offset).unwrap();
    assert!(xyz.external.iter().all(|e| e.dim() == 3));
}

#[test]
fn cli_solve_certifies_and_exports_its_programs() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/fixedwing-pair.json");
    let export = std::env::temp_dir().join(format!("reachguard-stages-{}.json", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_reachguard"))
        .args(["solve", path, "--export-problems", export.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["certified"], true);
    assert_eq!(json["outcome"], "certified");
    assert_eq!(json["initial"]["certified"], false);
    assert_eq!(json["controlSets"].as_array().unwrap().len(), 2);
    let stages: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&export).unwrap()).unwrap();
    let stages = stages["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 2);
    assert_eq!(stages[0]["stage"], "partI");
    assert!(!stages[0]["margins"][0]["stepRoots"].as_array().unwrap().is_empty());
    std::fs::remove_file(&export).ok();
}

#[test]
fn cli_solve_rejects_an_unknown_method() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/fixedwing-pair.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_reachguard"))
        .args(["solve", path, "--method", "fastest"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err: serde_json::Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(err["code"], "invalid_field");
}

#[test]
fn cli_draw_gives_projections_before_and_after_synthesis_from_stdin() {
    use std::io::Write;
    let text = common::scenario_text("quadrotor-pair");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_reachguard"))
        .args(["draw", "-", "--solve", "--stride", "20"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["axes"], serde_json::json!([0, 1, 2]));
    assert_eq!(json["axisNames"], serde_json::json!(["x", "y", "z"]));
    assert_eq!(json["before"]["certificate"]["certified"], false);
    assert_eq!(json["after"]["certificate"]["certified"], true);
    assert_eq!(json["synthesis"]["outcome"], "certified");
    for stage in ["before", "after"] {
        let a = &json[stage]["aircraft"][1];
        assert_eq!(a["samples"].as_array().unwrap().len(), 11, "samples 0, 20, ..., 200");
        assert_eq!(a["outer"].as_array().unwrap().len(), 11 * 9, "3x3 shapes");
        assert_eq!(a["centers"].as_array().unwrap().len(), 11 * 3);
    }
}

#[test]
fn cli_draw_rejects_bad_axes_with_a_json_error() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/fixedwing-pair.json");
    for (axes, path_field) in [("0,x", ""), ("0,0", "axes"), ("0,1,2,3", "axes")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_reachguard"))
            .args(["draw", path, "--axes", axes])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--axes {axes}");
        let error: serde_json::Value = serde_json::from_slice(&out.stderr).unwrap();
        assert_eq!(error["path"], path_field, "--axes {axes}: {error}");
    }
}

/// Directions anchored at the end of the window (the default) keep the drawn outer sets close
/// to the inner ones over the whole window; anchored at the start they collapse onto the fastest
/// mode of the stable fixed-wing model, and the outline at the end is about 100x too wide.
#[test]
fn drawn_outer_sets_stay_close_to_the_inner_ones_with_end_anchored_directions() {
    use reachguard::drawing::{draw, DrawingOptions, TubeArrays};
    use reachguard::report::reach_report;
    use reachguard::scenario::{prepare, DirectionAnchor};
    let widest_ratio = |anchor: DirectionAnchor, name: &str| {
        let mut scenario = common::scenario(name).scenario;
        scenario.directions.anchor = anchor;
        let report = reach_report(&prepare(&scenario).unwrap()).unwrap();
        let tubes: Vec<_> = report.aircraft.iter().map(TubeArrays::from).collect();
        let points = 72;
        let drawings = draw(&tubes, &DrawingOptions { axes: vec![0, 1], points, stride: 10 }).unwrap();
        let mut worst: f64 = 0.0;
        for d in &drawings {
            for s in 1..d.samples.len() {
                for axis in 0..2 {
                    let coords = (0..points).map(|p| d.outer[(s * points + p) * 2 + axis]);
                    let (lo, hi) =
                        coords.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
                    let inner_width = 2.0 * d.inner[4 * s + 3 * axis].sqrt();
                    worst = worst.max((hi - lo) / inner_width);
                }
            }
        }
        worst
    };
    for name in ["quadrotor-pair", "fixedwing-pair"] {
        let end = widest_ratio(DirectionAnchor::End, name);
        assert!(end < 4.0, "{name}: an outer outline is {end:.1}x as wide as the inner ellipse");
    }
    let start = widest_ratio(DirectionAnchor::Start, "fixedwing-pair");
    assert!(
        start > 50.0,
        "fixed-wing with start-anchored directions: {start:.1}x (the reason for the default)"
    );
}
