//! Invalid input: every class of bad scenario is refused with the right `code` and the exact
//! `path` of the offending field, quickly (limits are checked before any heavy work), and the
//! CLI reports it as a JSON error with exit status 2.
//!
//! Each case starts from the shipped `scenarios/quadrotor-pair.json` and changes exactly one
//! thing, either in the JSON text (as a `serde_json::Value`) or, for NaN and infinities that
//! JSON cannot carry, in the parsed [`Scenario`].
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::Command;
use std::time::{Duration, Instant};

use reachguard::limits;
use reachguard::scenario::{parse_scenario, prepare, MatrixSpec, ModelSpec, Scenario};
use reachguard::{Error, ErrorCode};
use serde_json::{json, Value};

const QUADROTOR_PAIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/quadrotor-pair.json");

/// Guard against a hang or a huge allocation before a limit check (not a benchmark).
const QUICK: Duration = Duration::from_secs(1);

/// One invalid scenario: a label, the JSON text, the expected code and path.
struct Case {
    label: &'static str,
    text: String,
    code: ErrorCode,
    path: &'static str,
}

/// One invalid scenario built in Rust (NaN and infinities cannot be written in JSON).
struct StructCase {
    label: &'static str,
    scenario: Scenario,
    code: ErrorCode,
    path: &'static str,
}

fn shipped_text() -> String {
    std::fs::read_to_string(QUADROTOR_PAIR).unwrap()
}

fn shipped_value() -> Value {
    serde_json::from_str(&shipped_text()).unwrap()
}

fn shipped_scenario() -> Scenario {
    parse_scenario(&shipped_text()).unwrap()
}

/// The shipped scenario with one change, serialised.
fn mutated(change: impl FnOnce(&mut Value)) -> String {
    let mut v = shipped_value();
    change(&mut v);
    serde_json::to_string(&v).unwrap()
}

fn remove(v: &mut Value, key: &str) {
    v.as_object_mut().unwrap().remove(key).unwrap();
}

fn case(label: &'static str, text: String, code: ErrorCode, path: &'static str) -> Case {
    Case { label, text, code, path }
}

fn struct_case(
    label: &'static str,
    change: impl FnOnce(&mut Scenario),
    code: ErrorCode,
    path: &'static str,
) -> StructCase {
    let mut scenario = shipped_scenario();
    change(&mut scenario);
    StructCase { label, scenario, code, path }
}

/// Parses and prepares `text`, returning the error; panics if the scenario is accepted.
fn check(text: &str) -> Error {
    match parse_scenario(text).and_then(|s| prepare(&s)) {
        Ok(_) => panic!("the scenario was accepted: {}", abbreviated(text)),
        Err(e) => e,
    }
}

/// Prepares a scenario built in Rust, returning the error; panics if it is accepted.
fn check_scenario(scenario: &Scenario) -> Error {
    match prepare(scenario) {
        Ok(_) => panic!("the scenario was accepted: {scenario:?}"),
        Err(e) => e,
    }
}

fn abbreviated(text: &str) -> String {
    text.chars().take(300).collect()
}

fn assert_error(label: &str, e: &Error, code: ErrorCode, path: &str) {
    assert_eq!((e.code, e.path.as_str()), (code, path), "{label}: got {e}");
    assert!(!e.message.is_empty(), "{label}: empty message");
}

fn run_cases(cases: &[Case]) {
    for c in cases {
        assert_error(c.label, &check(&c.text), c.code, c.path);
    }
}

fn run_struct_cases(cases: &[StructCase]) {
    for c in cases {
        assert_error(c.label, &check_scenario(&c.scenario), c.code, c.path);
    }
}

// ---------------------------------------------------------------------------------------------
// The cases, by class.
// ---------------------------------------------------------------------------------------------

fn malformed_json_cases() -> Vec<Case> {
    let text = shipped_text();
    // Cut right after the second aircraft's `"controlSet":` (ASCII up to there, so a char boundary).
    let cut = text.rfind("\"controlSet\":").unwrap() + "\"controlSet\":".len();
    vec![
        case("truncated", text[..cut].to_string(), ErrorCode::MalformedJson, "aircraft[1].controlSet"),
        case(
            "truncated inside the description",
            text[..text.find("Zhou").unwrap()].to_string(),
            ErrorCode::MalformedJson,
            "description",
        ),
        case("trailing garbage", format!("{text} garbage"), ErrorCode::MalformedJson, ""),
        case("a second object", format!("{text}{{}}"), ErrorCode::MalformedJson, ""),
        case("not JSON at all", "this is not a scenario".to_string(), ErrorCode::MalformedJson, ""),
        case("empty text", String::new(), ErrorCode::MalformedJson, ""),
    ]
}

fn invalid_field_cases() -> Vec<Case> {
    vec![
        case(
            "horizon is a string",
            mutated(|v| v["horizon"] = json!("five")),
            ErrorCode::InvalidField,
            "horizon",
        ),
        case("samples negative", mutated(|v| v["samples"] = json!(-3)), ErrorCode::InvalidField, "samples"),
        case(
            "samples fractional",
            mutated(|v| v["samples"] = json!(2.5)),
            ErrorCode::InvalidField,
            "samples",
        ),
        case("missing horizon", mutated(|v| remove(v, "horizon")), ErrorCode::InvalidField, ""),
        case(
            "missing aircraft[0].model",
            mutated(|v| remove(&mut v["aircraft"][0], "model")),
            ErrorCode::InvalidField,
            "aircraft[0]",
        ),
        case(
            "unknown aircraft[0].colour",
            mutated(|v| v["aircraft"][0]["colour"] = json!("red")),
            ErrorCode::InvalidField,
            "aircraft[0].colour",
        ),
        case("unknown top-level field", mutated(|v| v["wind"] = json!(3)), ErrorCode::InvalidField, "wind"),
        case(
            "unknown model kind",
            mutated(|v| v["aircraft"][0]["model"] = json!({"kind": "helicopter"})),
            ErrorCode::InvalidField,
            "aircraft[0].model.kind",
        ),
        case(
            "shape is a string",
            mutated(|v| v["aircraft"][0]["initialSet"]["shape"] = json!("round")),
            ErrorCode::InvalidField,
            "aircraft[0].initialSet.shape",
        ),
        case(
            "a diagonal with an unknown member",
            mutated(|v| {
                v["aircraft"][0]["initialSet"]["shape"] = json!({"diagonal": vec![1e-4; 10], "note": "x"})
            }),
            ErrorCode::InvalidField,
            "aircraft[0].initialSet.shape.note",
        ),
        case(
            "unknown synthesis method",
            mutated(|v| v["synthesis"]["method"] = json!("magic")),
            ErrorCode::InvalidField,
            "synthesis.method",
        ),
        case(
            "aircraft is an object",
            mutated(|v| v["aircraft"] = json!({})),
            ErrorCode::InvalidField,
            "aircraft",
        ),
        case("a number, not an object", "42".to_string(), ErrorCode::InvalidField, ""),
        case("a string, not an object", "\"scenario\"".to_string(), ErrorCode::InvalidField, ""),
    ]
}

fn zeros(rows: usize, cols: usize) -> Value {
    json!(vec![vec![0.0; cols]; rows])
}

fn dimension_cases() -> Vec<Case> {
    vec![
        case(
            "initialSet.center with 9 entries",
            mutated(|v| v["aircraft"][0]["initialSet"]["center"] = json!(vec![0.0; 9])),
            ErrorCode::DimensionMismatch,
            "aircraft[0].initialSet.center",
        ),
        case(
            "controlSet.shape 2x2 for 3 inputs",
            mutated(|v| v["aircraft"][1]["controlSet"]["shape"] = json!([[0.01, 0.0], [0.0, 9e-10]])),
            ErrorCode::DimensionMismatch,
            "aircraft[1].controlSet.shape",
        ),
        case(
            "controlSet.shape diagonal of 2 for 3 inputs",
            mutated(|v| v["aircraft"][1]["controlSet"]["shape"] = json!({"diagonal": [0.01, 9e-10]})),
            ErrorCode::DimensionMismatch,
            "aircraft[1].controlSet.shape",
        ),
        case(
            "controlSet.center with 2 entries",
            mutated(|v| v["aircraft"][1]["controlSet"]["center"] = json!([4.9, 0.0])),
            ErrorCode::DimensionMismatch,
            "aircraft[1].controlSet.center",
        ),
        case(
            "ragged rows",
            mutated(|v| {
                v["aircraft"][1]["controlSet"]["shape"] =
                    json!([[0.01, 0.0, 0.0], [0.0, 9e-10], [0.0, 0.0, 9e-10]])
            }),
            ErrorCode::DimensionMismatch,
            "aircraft[1].controlSet.shape[1]",
        ),
        case(
            "linear model with a non-square A",
            mutated(|v| {
                v["aircraft"][0]["model"] = json!({"kind": "linear", "a": zeros(3, 2), "b": zeros(3, 1)})
            }),
            ErrorCode::DimensionMismatch,
            "aircraft[0].model.a",
        ),
        case(
            "linear model with B of the wrong rows",
            mutated(|v| {
                v["aircraft"][0]["model"] = json!({"kind": "linear", "a": zeros(10, 10), "b": zeros(9, 3)})
            }),
            ErrorCode::DimensionMismatch,
            "aircraft[0].model.b",
        ),
        case(
            "linear model with an empty A",
            mutated(|v| v["aircraft"][0]["model"] = json!({"kind": "linear", "a": [], "b": zeros(10, 3)})),
            ErrorCode::DimensionMismatch,
            "aircraft[0].model.a",
        ),
        // `directions` is a top-level field shared by the aircraft; its errors name it there.
        // (Checked against the first aircraft's state dimension.)
        case(
            "explicit direction of the wrong length",
            mutated(|v| v["directions"] = json!({"vectors": [[1.0, 0.0, 0.0]]})),
            ErrorCode::DimensionMismatch,
            "directions.vectors[0]",
        ),
        case(
            "lStar of the wrong length",
            mutated(|v| v["synthesis"]["lStar"] = json!([1.0, 0.0])),
            ErrorCode::DimensionMismatch,
            "synthesis.lStar",
        ),
        case(
            "disturbance matrix with the wrong rows",
            mutated(|v| {
                v["aircraft"][0]["disturbance"] =
                    json!({"matrix": zeros(9, 1), "set": {"shape": {"diagonal": [1.0]}}})
            }),
            ErrorCode::DimensionMismatch,
            "aircraft[0].disturbance.matrix",
        ),
    ]
}

fn shape_cases() -> Vec<Case> {
    vec![
        case(
            "negative diagonal entry",
            mutated(|v| v["aircraft"][1]["controlSet"]["shape"] = json!({"diagonal": [0.01, -9e-10, 9e-10]})),
            ErrorCode::NotPositiveSemidefinite,
            "aircraft[1].controlSet.shape",
        ),
        case(
            "indefinite symmetric rows",
            mutated(|v| {
                v["aircraft"][1]["controlSet"]["shape"] =
                    json!([[0.01, 0.02, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 9e-10]])
            }),
            ErrorCode::NotPositiveSemidefinite,
            "aircraft[1].controlSet.shape",
        ),
        case(
            "not symmetric",
            mutated(|v| {
                v["aircraft"][1]["controlSet"]["shape"] =
                    json!([[0.01, 1e-3, 0.0], [0.0, 9e-10, 0.0], [0.0, 0.0, 9e-10]])
            }),
            ErrorCode::NotSymmetric,
            "aircraft[1].controlSet.shape",
        ),
    ]
}

/// The shipped text with the number `marker` (put in by `change`) replaced by `literal`.
fn with_literal(change: impl FnOnce(&mut Value), marker: &str, literal: &str) -> String {
    let text = mutated(change);
    assert_eq!(text.matches(marker).count(), 1, "marker {marker} must occur once");
    text.replace(marker, literal)
}

fn non_finite_text_cases() -> Vec<Case> {
    vec![
        case(
            "horizon 1e999",
            with_literal(|v| v["horizon"] = json!(12345.678), "12345.678", "1e999"),
            ErrorCode::NonFinite,
            "horizon",
        ),
        case(
            "separation -1e999",
            with_literal(|v| v["separation"] = json!(12345.678), "12345.678", "-1e999"),
            ErrorCode::NonFinite,
            "separation",
        ),
        case(
            "centre entry 1e999",
            with_literal(
                |v| v["aircraft"][0]["initialSet"]["center"][3] = json!(12345.678),
                "12345.678",
                "1e999",
            ),
            ErrorCode::NonFinite,
            "aircraft[0].initialSet.center[3]",
        ),
    ]
}

fn set_diagonal(m: &mut MatrixSpec, i: usize, value: f64) {
    match m {
        MatrixSpec::Diagonal { diagonal } => diagonal[i] = value,
        MatrixSpec::Rows(rows) => rows[i][i] = value,
    }
}

fn dense(m: &MatrixSpec) -> Vec<Vec<f64>> {
    match m {
        MatrixSpec::Diagonal { diagonal } => (0..diagonal.len())
            .map(|i| (0..diagonal.len()).map(|j| if i == j { diagonal[i] } else { 0.0 }).collect())
            .collect(),
        MatrixSpec::Rows(rows) => rows.clone(),
    }
}

fn non_finite_struct_cases() -> Vec<StructCase> {
    vec![
        struct_case(
            "NaN in initialSet.center",
            |s| {
                let mut c = vec![0.0; 10];
                c[4] = f64::NAN;
                s.aircraft[0].initial_set.center = Some(c);
            },
            ErrorCode::NonFinite,
            "aircraft[0].initialSet.center",
        ),
        struct_case(
            "NaN in a diagonal shape",
            |s| set_diagonal(&mut s.aircraft[0].initial_set.shape, 2, f64::NAN),
            ErrorCode::NonFinite,
            "aircraft[0].initialSet.shape.diagonal",
        ),
        struct_case(
            "NaN in a row-matrix shape",
            |s| {
                let mut rows = dense(&s.aircraft[1].control_set.shape);
                rows[1][2] = f64::NAN;
                s.aircraft[1].control_set.shape = MatrixSpec::Rows(rows);
            },
            ErrorCode::NonFinite,
            "aircraft[1].controlSet.shape[1][2]",
        ),
        struct_case(
            "infinite control-set centre",
            |s| s.aircraft[1].control_set.center = Some(vec![f64::INFINITY, 0.0, 0.0]),
            ErrorCode::NonFinite,
            "aircraft[1].controlSet.center",
        ),
        struct_case("infinite horizon", |s| s.horizon = f64::INFINITY, ErrorCode::NonFinite, "horizon"),
        struct_case("NaN horizon", |s| s.horizon = f64::NAN, ErrorCode::NonFinite, "horizon"),
        struct_case(
            "infinite separation",
            |s| s.separation = f64::INFINITY,
            ErrorCode::NonFinite,
            "separation",
        ),
        struct_case("NaN separation", |s| s.separation = f64::NAN, ErrorCode::NonFinite, "separation"),
        struct_case("NaN k", |s| s.synthesis.k = f64::NAN, ErrorCode::NonFinite, "synthesis.k"),
        struct_case(
            "NaN in paretoK",
            |s| s.synthesis.pareto_k = vec![1.0, f64::NAN],
            ErrorCode::NonFinite,
            "synthesis.paretoK[1]",
        ),
        struct_case(
            "infinite tau",
            |s| s.synthesis.tau = Some(f64::INFINITY),
            ErrorCode::NonFinite,
            "synthesis.tau",
        ),
        struct_case(
            "NaN in lStar",
            |s| s.synthesis.l_star = Some(vec![1.0, f64::NAN, 0.0]),
            ErrorCode::NonFinite,
            "synthesis.lStar",
        ),
        struct_case(
            "NaN in an explicit direction",
            |s| {
                let mut d = vec![1.0; 10];
                d[0] = f64::NAN;
                s.directions.vectors = Some(vec![d]);
            },
            ErrorCode::NonFinite,
            "directions.vectors[0]",
        ),
        struct_case(
            "infinity in a custom A",
            |s| {
                let mut a = vec![vec![0.0; 10]; 10];
                a[3][7] = f64::INFINITY;
                s.aircraft[0].model = ModelSpec::Linear {
                    a: MatrixSpec::Rows(a),
                    b: MatrixSpec::Rows(vec![vec![1.0, 0.0, 0.0]; 10]),
                    state_names: None,
                    position_axes: None,
                };
            },
            ErrorCode::NonFinite,
            "aircraft[0].model.a[3][7]",
        ),
    ]
}

fn fixed_wing(airspeed: f64, heading: f64) -> Value {
    json!({"kind": "fixedWing", "airspeed": airspeed, "heading": heading, "start": [0.0, 0.0]})
}

fn out_of_range_cases() -> Vec<Case> {
    vec![
        case("negative horizon", mutated(|v| v["horizon"] = json!(-5.0)), ErrorCode::OutOfRange, "horizon"),
        case("zero horizon", mutated(|v| v["horizon"] = json!(0.0)), ErrorCode::OutOfRange, "horizon"),
        case(
            "horizon above the maximum",
            mutated(|v| v["horizon"] = json!(limits::MAX_HORIZON * 2.0)),
            ErrorCode::OutOfRange,
            "horizon",
        ),
        case(
            "negative separation",
            mutated(|v| v["separation"] = json!(-1.0)),
            ErrorCode::OutOfRange,
            "separation",
        ),
        case("zero samples", mutated(|v| v["samples"] = json!(0)), ErrorCode::OutOfRange, "samples"),
        case("zero substeps", mutated(|v| v["substeps"] = json!(0)), ErrorCode::OutOfRange, "substeps"),
        case("k = 0", mutated(|v| v["synthesis"]["k"] = json!(0.0)), ErrorCode::OutOfRange, "synthesis.k"),
        case("k < 0", mutated(|v| v["synthesis"]["k"] = json!(-1.0)), ErrorCode::OutOfRange, "synthesis.k"),
        case(
            "zero in paretoK",
            mutated(|v| v["synthesis"]["paretoK"] = json!([0.5, 0.0])),
            ErrorCode::OutOfRange,
            "synthesis.paretoK[1]",
        ),
        case(
            "too many paretoK values",
            mutated(|v| v["synthesis"]["paretoK"] = json!(vec![0.5; 65])),
            ErrorCode::LimitExceeded,
            "synthesis.paretoK",
        ),
        case(
            "tau after the horizon",
            mutated(|v| v["synthesis"]["tau"] = json!(6.0)),
            ErrorCode::OutOfRange,
            "synthesis.tau",
        ),
        case(
            "negative tau",
            mutated(|v| v["synthesis"]["tau"] = json!(-0.1)),
            ErrorCode::OutOfRange,
            "synthesis.tau",
        ),
        case(
            "duplicate aircraft names",
            mutated(|v| v["aircraft"][1]["name"] = json!("A")),
            ErrorCode::OutOfRange,
            "aircraft[1].name",
        ),
        case(
            "blank aircraft name",
            mutated(|v| v["aircraft"][0]["name"] = json!("  ")),
            ErrorCode::OutOfRange,
            "aircraft[0].name",
        ),
        case("no aircraft", mutated(|v| v["aircraft"] = json!([])), ErrorCode::OutOfRange, "aircraft"),
        case(
            "yielding names no aircraft",
            mutated(|v| v["synthesis"]["yielding"] = json!("C")),
            ErrorCode::OutOfRange,
            "synthesis.yielding",
        ),
        case(
            "fixed-wing heading 0.5",
            mutated(|v| v["aircraft"][0]["model"] = fixed_wing(16.0, 0.5)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.heading",
        ),
        case(
            "fixed-wing airspeed past stall",
            mutated(|v| v["aircraft"][0]["model"] = fixed_wing(10.0, 1.0)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.airspeed",
        ),
        case(
            "fixed-wing airspeed 0",
            mutated(|v| v["aircraft"][0]["model"] = fixed_wing(0.0, 1.0)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.airspeed",
        ),
        case(
            "fixed-wing airspeed with a throttle above 1",
            mutated(|v| v["aircraft"][0]["model"] = fixed_wing(80.0, 1.0)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.airspeed",
        ),
        case(
            "quadrotor mass 0",
            mutated(|v| v["aircraft"][0]["model"]["mass"] = json!(0.0)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.mass",
        ),
        case(
            "quadrotor jxx subnormal",
            mutated(|v| v["aircraft"][0]["model"]["jxx"] = json!(5e-324)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.jxx",
        ),
        case(
            "quadrotor mass 1e308",
            mutated(|v| v["aircraft"][0]["model"]["mass"] = json!(1e308)),
            ErrorCode::OutOfRange,
            "aircraft[0].model.mass",
        ),
        case(
            "quadrotor negative inertia",
            mutated(|v| v["aircraft"][1]["model"]["jyy"] = json!(-1e-3)),
            ErrorCode::OutOfRange,
            "aircraft[1].model.jyy",
        ),
        case(
            "zero direction count",
            mutated(|v| v["directions"]["count"] = json!(0)),
            ErrorCode::OutOfRange,
            "directions.count",
        ),
        case(
            "zero direction vector",
            mutated(|v| v["directions"] = json!({"vectors": [vec![0.0; 10]]})),
            ErrorCode::OutOfRange,
            "directions.vectors[0]",
        ),
        case(
            "zero lStar",
            mutated(|v| v["synthesis"]["lStar"] = json!([0.0, 0.0, 0.0])),
            ErrorCode::OutOfRange,
            "synthesis.lStar",
        ),
        case(
            "custom A entry above the documented bound",
            mutated(|v| {
                let mut a = vec![vec![0.0; 10]; 10];
                a[0][3] = limits::MAX_MATRIX_ENTRY * 10.0;
                v["aircraft"][0]["model"] = json!({"kind": "linear", "a": a, "b": zeros(10, 3)});
            }),
            ErrorCode::OutOfRange,
            "aircraft[0].model.a",
        ),
        case(
            "position axis out of range",
            mutated(|v| {
                v["aircraft"][0]["model"] =
                    json!({"kind": "linear", "a": zeros(10, 10), "b": zeros(10, 3), "positionAxes": [0, 10]})
            }),
            ErrorCode::OutOfRange,
            "aircraft[0].model.positionAxes[1]",
        ),
    ]
}

/// The fixed-wing model at an airspeed far below stall: Newton finds no level trim. The code is
/// `numerical` (documented on `level_trim` and on `ErrorCode::Numerical`: "a trim that does not
/// converge"), not `out_of_range` as at 10 m/s; the path names the airspeed either way.
#[test]
fn fixed_wing_airspeed_without_trim_names_the_airspeed() {
    for airspeed in [3.0, 5.0] {
        let e = check(&mutated(|v| v["aircraft"][0]["model"] = fixed_wing(airspeed, 1.0)));
        assert_error(
            "fixed-wing airspeed far below stall",
            &e,
            ErrorCode::Numerical,
            "aircraft[0].model.airspeed",
        );
    }
}

fn limit_cases() -> Vec<Case> {
    vec![
        case(
            "samples 10^7",
            mutated(|v| v["samples"] = json!(10_000_000)),
            ErrorCode::LimitExceeded,
            "samples",
        ),
        case(
            "samples above the limit by one",
            mutated(|v| v["samples"] = json!(limits::MAX_SAMPLES + 1)),
            ErrorCode::LimitExceeded,
            "samples",
        ),
        case(
            "substeps 10^4",
            mutated(|v| v["substeps"] = json!(10_000)),
            ErrorCode::LimitExceeded,
            "substeps",
        ),
        case(
            "direction count 10^5",
            mutated(|v| v["directions"]["count"] = json!(100_000)),
            ErrorCode::LimitExceeded,
            "directions.count",
        ),
        case(
            "explicit directions above the limit",
            mutated(|v| v["directions"] = json!({"vectors": vec![[1.0; 10]; limits::MAX_DIRECTIONS + 1]})),
            ErrorCode::LimitExceeded,
            "directions.vectors",
        ),
        case(
            "work above the limit, directions to carry back from the end",
            mutated(|v| {
                // n = 64: carrying 512 directions back over 5,000 samples took about 2 s before
                // the work limit was checked first.
                let mut b = vec![vec![0.0]; 64];
                b[0][0] = 1.0;
                v["aircraft"] = json!([{
                    "name": "P",
                    "model": { "kind": "linear", "a": { "diagonal": vec![-0.001; 64] }, "b": b },
                    "initialSet": { "center": vec![0.0; 64], "shape": { "diagonal": vec![1e-4; 64] } },
                    "controlSet": { "shape": { "diagonal": [1.0] } }
                }]);
                v["samples"] = json!(5000);
                v["directions"] = json!({ "count": 512, "anchor": "end" });
            }),
            ErrorCode::LimitExceeded,
            "samples",
        ),
        case(
            "17 aircraft",
            mutated(|v| {
                let template = v["aircraft"][0].clone();
                v["aircraft"] = Value::Array(
                    (0..=limits::MAX_AIRCRAFT)
                        .map(|i| {
                            let mut a = template.clone();
                            a["name"] = json!(format!("A{i}"));
                            a
                        })
                        .collect(),
                );
            }),
            ErrorCode::LimitExceeded,
            "aircraft",
        ),
        case(
            "100x100 custom A",
            mutated(|v| {
                v["aircraft"][0]["model"] =
                    json!({"kind": "linear", "a": zeros(100, 100), "b": zeros(100, 3)})
            }),
            ErrorCode::LimitExceeded,
            "aircraft[0].model.a",
        ),
        case(
            "custom B with 100 inputs",
            mutated(|v| {
                v["aircraft"][0]["model"] = json!({"kind": "linear", "a": zeros(10, 10), "b": zeros(10, 100)})
            }),
            ErrorCode::LimitExceeded,
            "aircraft[0].model.b",
        ),
        case(
            "text above MAX_INPUT_BYTES",
            mutated(|v| v["description"] = json!("x".repeat(limits::MAX_INPUT_BYTES))),
            ErrorCode::LimitExceeded,
            "",
        ),
        case(
            "work estimate above MAX_WORK",
            mutated(|v| {
                v["directions"]["count"] = json!(limits::MAX_DIRECTIONS);
                v["samples"] = json!(limits::MAX_SAMPLES);
                v["substeps"] = json!(limits::MAX_SUBSTEPS);
            }),
            ErrorCode::LimitExceeded,
            "samples",
        ),
        case(
            // Within MAX_WORK (2 x 512 x 5000 x 10^3 = 5.1e9) but 8.4e8 stored numbers (6.8 GB).
            "tube storage above MAX_STORED_NUMBERS",
            mutated(|v| {
                v["directions"]["count"] = json!(limits::MAX_DIRECTIONS);
                v["samples"] = json!(limits::MAX_SAMPLES);
            }),
            ErrorCode::LimitExceeded,
            "samples",
        ),
    ]
}

// ---------------------------------------------------------------------------------------------
// One test per class.
// ---------------------------------------------------------------------------------------------

#[test]
fn the_shipped_scenario_is_valid() {
    prepare(&shipped_scenario()).unwrap();
    prepare(&parse_scenario(&mutated(|_| {})).unwrap()).unwrap();
}

#[test]
fn malformed_json_is_malformed_json() {
    run_cases(&malformed_json_cases());
}

/// When JSON ends where a top-level key is expected, no field is being read: the path is empty
/// (not a placeholder such as `?`).
#[test]
fn truncated_top_level_object_has_an_empty_path() {
    run_cases(&[
        case("truncated after one brace", "{".to_string(), ErrorCode::MalformedJson, ""),
        case("truncated after a comma", "{\"horizon\": 5,".to_string(), ErrorCode::MalformedJson, ""),
        case(
            "double comma",
            mutated(|_| {}).replacen("\"samples\":200,", "\"samples\":200,,", 1),
            ErrorCode::MalformedJson,
            "",
        ),
    ]);
}

#[test]
fn wrong_types_missing_and_unknown_fields_are_invalid_field() {
    run_cases(&invalid_field_cases());
}

#[test]
fn wrong_dimensions_are_dimension_mismatch() {
    run_cases(&dimension_cases());
}

/// A set shape with more rows than the model's dimension is as much a dimension mismatch as one
/// with fewer; the code reports `limit_exceeded` because `to_matrix` is given the model's
/// dimension as its size limit.
#[test]
fn oversized_set_shapes_are_dimension_mismatch() {
    let cases = vec![
        case(
            "initialSet.shape diagonal of 11 for 10 states",
            mutated(|v| v["aircraft"][0]["initialSet"]["shape"] = json!({"diagonal": vec![1e-4; 11]})),
            ErrorCode::DimensionMismatch,
            "aircraft[0].initialSet.shape",
        ),
        case(
            "controlSet.shape 4x4 for 3 inputs",
            mutated(|v| v["aircraft"][1]["controlSet"]["shape"] = zeros(4, 4)),
            ErrorCode::DimensionMismatch,
            "aircraft[1].controlSet.shape",
        ),
    ];
    run_cases(&cases);
}

#[test]
fn bad_shape_matrices_are_not_symmetric_or_not_psd() {
    run_cases(&shape_cases());
}

/// Finite entries near `f64::MAX` overflow in the symmetrisation `(M + M') / 2` of
/// `validated_shape`: the eigenvalues become NaN, the PSD test (`min_eig < ...`) is then false, and
/// a clearly indefinite matrix is accepted with an infinite stored shape.
#[test]
fn huge_finite_shape_entries_do_not_bypass_validation() {
    let indefinite = mutated(|v| {
        v["aircraft"][1]["controlSet"]["shape"] =
            json!([[1e308, 0.0, 0.0], [0.0, 1e308, 0.0], [0.0, 0.0, -1e308]])
    });
    assert_error(
        "indefinite with entries near f64::MAX",
        &check(&indefinite),
        // Beyond the documented bound on shape entries (linalg::MAX_SHAPE_ENTRY) the set is
        // refused before its eigenvalues are computed, where (M + M')/2 could overflow.
        ErrorCode::OutOfRange,
        "aircraft[1].controlSet.shape",
    );
    let psd = mutated(|v| {
        v["aircraft"][1]["controlSet"]["shape"] =
            json!([[1.5e308, 1.5e308, 0.0], [1.5e308, 1.5e308, 0.0], [0.0, 0.0, 1.0]])
    });
    match parse_scenario(&psd).and_then(|s| prepare(&s)) {
        Ok(p) => {
            let shape = p.aircraft[1].control_set.shape();
            assert!(shape.iter().all(|v| v.is_finite()), "stored shape is not finite: {shape}");
        }
        Err(e) => assert_eq!(e.path, "aircraft[1].controlSet.shape", "{e}"),
    }
}

#[test]
fn numbers_out_of_f64_range_in_the_text_are_non_finite() {
    run_cases(&non_finite_text_cases());
}

#[test]
fn nan_and_infinity_in_a_built_scenario_are_non_finite() {
    run_struct_cases(&non_finite_struct_cases());
}

/// Model parameters that are NaN or infinite should be `non_finite` like every other number
/// (`ErrorCode::NonFinite`: "A number is NaN or infinite"), and the fixed-wing start's path should
/// name the input field `start[0]`.
#[test]
fn nan_model_parameters_are_non_finite() {
    let cases = vec![
        struct_case(
            "NaN quadrotor mass",
            |s| s.aircraft[0].model = ModelSpec::Quadrotor { mass: Some(f64::NAN), jxx: None, jyy: None },
            ErrorCode::NonFinite,
            "aircraft[0].model.mass",
        ),
        struct_case(
            "infinite fixed-wing airspeed",
            |s| {
                s.aircraft[0].model =
                    ModelSpec::FixedWing { airspeed: f64::INFINITY, heading: 1.0, start: [0.0, 0.0] }
            },
            ErrorCode::NonFinite,
            "aircraft[0].model.airspeed",
        ),
        struct_case(
            "NaN fixed-wing start",
            |s| {
                s.aircraft[0].model =
                    ModelSpec::FixedWing { airspeed: 16.0, heading: 1.0, start: [f64::NAN, 0.0] }
            },
            ErrorCode::NonFinite,
            "aircraft[0].model.start[0]",
        ),
    ];
    run_struct_cases(&cases);
}

#[test]
fn values_out_of_range_are_out_of_range() {
    run_cases(&out_of_range_cases());
}

#[test]
fn absurd_sizes_are_limit_exceeded_quickly() {
    for c in limit_cases() {
        let start = Instant::now();
        let e = check(&c.text);
        let elapsed = start.elapsed();
        assert_error(c.label, &e, c.code, c.path);
        assert!(elapsed < QUICK, "{}: took {elapsed:?}", c.label);
    }
}

/// One-state aircraft at `positions` (far apart), with `inputs` controls each.
fn one_state_aircraft(positions: &[f64], inputs: usize) -> Scenario {
    let aircraft: Vec<Value> = (positions.iter().enumerate())
        .map(|(i, &x)| {
            json!({
                "name": format!("U{i}"),
                "model": { "kind": "linear", "a": { "diagonal": [0.0] }, "b": [vec![1.0; inputs]] },
                "initialSet": { "center": [x], "shape": { "diagonal": [1e-4] } },
                "controlSet": { "shape": { "diagonal": vec![1e-6; inputs] } }
            })
        })
        .collect();
    let text = json!({
        "horizon": 10.0, "samples": 250, "separation": 1.0, "directions": { "count": 1 },
        "aircraft": aircraft
    });
    parse_scenario(&text.to_string()).unwrap()
}

fn many_input_pair(inputs: usize) -> Scenario {
    one_state_aircraft(&[100.0, 0.0], inputs)
}

#[test]
fn solve_refuses_other_than_two_aircraft() {
    for positions in [&[0.0][..], &[0.0, 100.0, 200.0]] {
        let prepared = prepare(&one_state_aircraft(positions, 1)).unwrap();
        let e = reachguard::solve::solve(&prepared).expect_err("solve needs two aircraft");
        assert_error("aircraft count", &e, ErrorCode::OutOfRange, "aircraft");
    }
}

#[test]
fn solve_refuses_more_control_inputs_than_it_can_design_quickly() {
    let over = many_input_pair(limits::MAX_SYNTHESIS_INPUTS + 1);
    let prepared = prepare(&over).expect("reach takes up to MAX_INPUT_DIM inputs");
    reachguard::report::reach_report(&prepared).expect("reach runs");
    let start = Instant::now();
    let e = reachguard::solve::solve(&prepared).expect_err("solve must refuse the inputs");
    assert!(start.elapsed() < QUICK, "took {:?}", start.elapsed());
    assert_error("solve inputs", &e, ErrorCode::LimitExceeded, "aircraft[0].controlSet.shape");
    let at_limit = prepare(&many_input_pair(limits::MAX_SYNTHESIS_INPUTS)).unwrap();
    let run = reachguard::solve::solve(&at_limit).expect("solve runs at the limit");
    assert!(run.report.certified, "the far-apart pair is certified");
}

#[test]
fn a_scenario_of_exactly_max_input_bytes_is_not_refused_for_its_size() {
    let text = mutated(|_| {});
    let padded = text.replacen(
        "\"description\":\"",
        &format!("\"description\":\"{}", "x".repeat(limits::MAX_INPUT_BYTES - text.len())),
        1,
    );
    assert_eq!(padded.len(), limits::MAX_INPUT_BYTES);
    prepare(&parse_scenario(&padded).unwrap()).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The command line.
// ---------------------------------------------------------------------------------------------

/// A temp file holding `text`, removed on drop.
struct TempScenario(std::path::PathBuf);

impl TempScenario {
    fn new(tag: &str, text: &str) -> Self {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
        let path = std::env::temp_dir()
            .join(format!("reachguard-invalid-{tag}-{}-{nanos}.json", std::process::id()));
        std::fs::write(&path, text).unwrap();
        TempScenario(path)
    }
}

impl Drop for TempScenario {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn reachguard(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_reachguard"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// Exit status 2 and stderr a JSON object `{code, message, path}`; returns it.
fn json_failure(out: &std::process::Output) -> Value {
    json_failure_with(out, 2)
}

/// [`json_failure`] with exit status `status`.
fn json_failure_with(out: &std::process::Output, status: i32) -> Value {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(status), "stderr: {stderr}");
    let err: Value =
        serde_json::from_str(stderr.trim()).unwrap_or_else(|e| panic!("stderr is not JSON ({e}): {stderr}"));
    for key in ["code", "message", "path"] {
        assert!(err[key].is_string(), "missing {key}: {stderr}");
    }
    assert!(!err["message"].as_str().unwrap().is_empty(), "{stderr}");
    err
}

#[test]
fn cli_validate_reports_bad_scenarios_as_json_with_status_2() {
    let bad = [
        (
            "psd",
            mutated(|v| v["aircraft"][1]["controlSet"]["shape"] = json!({"diagonal": [0.01, -9e-10, 9e-10]})),
            "not_positive_semidefinite",
            "aircraft[1].controlSet.shape",
        ),
        ("malformed", "not a scenario".to_string(), "malformed_json", ""),
        ("samples", mutated(|v| v["samples"] = json!(10_000_000)), "limit_exceeded", "samples"),
    ];
    for (tag, text, code, path) in bad {
        let file = TempScenario::new(tag, &text);
        let out = reachguard(&["validate", file.0.to_str().unwrap()]);
        let err = json_failure(&out);
        assert_eq!(err["code"], code, "{tag}: {err}");
        assert_eq!(err["path"], path, "{tag}: {err}");
        assert!(out.stdout.is_empty(), "{tag}: stdout {:?}", String::from_utf8_lossy(&out.stdout));
    }
}

#[test]
fn cli_reads_no_more_than_the_input_limit() {
    // An endless file: before, the CLI read it whole (1 GB of input took 1.6 GB of memory).
    let start = Instant::now();
    let err = json_failure(&reachguard(&["validate", "/dev/zero"]));
    assert_eq!(err["code"], "limit_exceeded", "{err}");
    assert!(start.elapsed() < QUICK * 5, "took {:?}", start.elapsed());
    // A scenario of exactly the limit is read whole and accepted.
    let text = mutated(|_| {});
    let padded = text.replacen(
        "\"description\":\"",
        &format!("\"description\":\"{}", "\u{e9}".repeat((limits::MAX_INPUT_BYTES - text.len()) / 2)),
        1,
    );
    assert!(padded.len() > limits::MAX_INPUT_BYTES - 2 && padded.len() <= limits::MAX_INPUT_BYTES);
    let file = TempScenario::new("at-limit", &padded);
    let out = reachguard(&["validate", file.0.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn cli_validate_accepts_the_shipped_scenario() {
    let out = reachguard(&["validate", "scenarios/quadrotor-pair.json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let stdout: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(stdout, json!({"valid": true}));
}

#[test]
fn cli_reach_on_a_missing_file_is_a_json_error() {
    let missing =
        std::env::temp_dir().join(format!("reachguard-invalid-missing-{}.json", std::process::id()));
    let out = reachguard(&["reach", missing.to_str().unwrap()]);
    let err = json_failure_with(&out, 4);
    assert_eq!(err["code"], "io", "{err}");
    assert!(err["message"].as_str().unwrap().contains("cannot read"), "{err}");
}

/// Each kind of failure has its own exit status: an output that cannot be written 4 (`io`), a
/// valid scenario whose computation fails 3 (`numerical`: `e^{A h}` overflows, named at the
/// model with either anchor of the directions).
#[test]
fn cli_exit_statuses_tell_input_computation_and_io_failures_apart() {
    let unwritable = std::env::temp_dir().join("reachguard-no-such-directory").join("out.json");
    let out =
        reachguard(&["reach", "scenarios/fixedwing-pair.json", "--output", unwritable.to_str().unwrap()]);
    let err = json_failure_with(&out, 4);
    assert_eq!(err["code"], "io", "{err}");
    assert!(err["message"].as_str().unwrap().contains("cannot write"), "{err}");
    for anchor in ["end", "start"] {
        let text = json!({
            "horizon": 10.0, "samples": 50, "separation": 1.0,
            "directions": { "count": 1, "anchor": anchor },
            "aircraft": [{
                "name": "U0",
                "model": { "kind": "linear", "a": { "diagonal": [1e9] }, "b": [[1.0]] },
                "initialSet": { "center": [0.0], "shape": { "diagonal": [1e-4] } },
                "controlSet": { "shape": { "diagonal": [1e-6] } }
            }]
        });
        let file = TempScenario::new(&format!("fast-{anchor}"), &text.to_string());
        let err = json_failure_with(&reachguard(&["reach", file.0.to_str().unwrap()]), 3);
        assert_eq!(err["code"], "numerical", "{anchor}: {err}");
        assert_eq!(err["path"], "aircraft[0].model", "{anchor}: {err}");
    }
}

#[test]
fn cli_without_arguments_is_a_json_usage_error() {
    let err = json_failure(&reachguard(&[]));
    assert!(err["message"].as_str().unwrap().contains("usage"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Every error, rendered.
// ---------------------------------------------------------------------------------------------

#[test]
fn every_error_has_a_message_and_displays_as_code_path_message() {
    let text_cases = [
        malformed_json_cases(),
        invalid_field_cases(),
        dimension_cases(),
        shape_cases(),
        non_finite_text_cases(),
        out_of_range_cases(),
        limit_cases(),
    ];
    let mut errors: Vec<(&str, Error)> =
        text_cases.iter().flatten().map(|c| (c.label, check(&c.text))).collect();
    errors.extend(non_finite_struct_cases().iter().map(|c| (c.label, check_scenario(&c.scenario))));
    assert!(errors.len() > 80, "{} errors", errors.len());
    for (label, e) in &errors {
        assert!(!e.message.trim().is_empty(), "{label}: empty message");
        let expected = if e.path.is_empty() {
            format!("{}: {}", e.code.as_str(), e.message)
        } else {
            format!("{}: {}: {}", e.code.as_str(), e.path, e.message)
        };
        assert_eq!(e.to_string(), expected, "{label}");
        // The serialised form carries the same code string as `as_str`.
        let json = serde_json::to_value(e).unwrap();
        assert_eq!(json["code"], e.code.as_str(), "{label}");
        assert_eq!(json["path"], e.path.as_str(), "{label}");
    }
}

#[test]
fn huge_and_tiny_directions_are_scaled_not_refused() {
    // Their norms overflow or underflow: l* became 0 (a silent "part II failed") or NaN, and a
    // direction passed `validate` but `reach` called it zero.
    let e1 = |scale: f64| {
        let mut v = vec![0.0; 10];
        v[0] = scale;
        v
    };
    for scale in [1e200, 1e-200] {
        for anchor in ["start", "end"] {
            let text =
                mutated(|v| v["directions"] = json!({ "vectors": [e1(scale), e1(1.0)], "anchor": anchor }));
            let prepared = prepare(&parse_scenario(&text).unwrap()).unwrap();
            let directions = &prepared.aircraft[0].directions;
            assert_eq!(directions[0], directions[1], "{scale} {anchor}");
        }
    }
    let l_star_of = |l: Value| {
        let text = mutated(|v| v["synthesis"]["lStar"] = l);
        let run = reachguard::solve::solve(&prepare(&parse_scenario(&text).unwrap()).unwrap()).unwrap();
        (run.report.encounter.l_star.clone(), run.report.certified)
    };
    let plain = l_star_of(json!([1.0, 1.0, 0.0]));
    assert!(plain.1, "the shipped scenario with l* = (1, 1, 0) is certified");
    assert_eq!(l_star_of(json!([1e200, 1e200, 0.0])), plain);
    assert_eq!(l_star_of(json!([1e-200, 1e-200, 0.0])), plain);
}
