//! `reachguard`: the native command line.
//!
//! ```text
//! reachguard reach FILE [--output OUT] [--summary]   reach tubes as JSON
//! reachguard solve FILE [--output OUT] [--summary] [--method M] [--export-problems OUT]
//!                                                     synthesis and certificate as JSON
//! reachguard draw FILE [--axes I,J[,K]] [--stride N] [--points P] [--solve] [--method M] [--output OUT]
//!                                                     drawable projections (before and after synthesis)
//! reachguard validate FILE                            checks a scenario, prints {"valid": true}
//! reachguard schema                                   the scenario JSON Schema
//! ```
//! FILE `-` reads the scenario from standard input. Errors print a JSON error
//! `{code, message, path}` on stderr and exit with [`exit_status`]: 2 for invalid input (the
//! scenario or the arguments), 3 when the computation fails on a valid scenario (`numerical`,
//! `internal`), 4 when a file cannot be read or written (`io`).

use std::io::Write;
use std::process::ExitCode;

use reachguard::drawing::{draw_tubes, DrawingOptions};
use reachguard::report::{reach_report, report_of, ReachReport};
use reachguard::scenario::{parse_scenario, prepare, schema_json, PreparedScenario, Scenario};
use reachguard::solve::{certify, compute_tubes, solve, solve_with, InitialTubes, SolveReport};
use reachguard::{limits, Error, ErrorCode};

/// Freed memory stays with the process for the next computation (Cargo.toml says why).
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

const USAGE: &str = "usage: reachguard reach FILE [--output OUT] [--summary] \
| solve FILE [--output OUT] [--summary] [--method scaledInitialSet|matrixNorm|exactSupport] [--export-problems OUT] \
| draw FILE [--axes I,J[,K]] [--stride N] [--points P] [--solve] [--method M] [--output OUT] \
| validate FILE | schema (FILE - reads standard input)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let json = serde_json::to_string(&e).unwrap_or_else(|_| e.to_string());
            eprintln!("{json}");
            ExitCode::from(exit_status(e.code))
        }
    }
}

/// The exit status of an error: what a calling script needs to tell apart.
fn exit_status(code: ErrorCode) -> u8 {
    match code {
        ErrorCode::Numerical | ErrorCode::Internal => 3,
        ErrorCode::Io => 4,
        _ => 2,
    }
}

fn run(args: &[String]) -> Result<(), Error> {
    let usage = || Error::new(ErrorCode::InvalidField, USAGE);
    match args.first().map(String::as_str) {
        Some("schema") => write_out(None, &schema_json()),
        Some("validate") => {
            load(args.get(1).ok_or_else(usage)?)?;
            write_out(None, "{\"valid\": true}\n")
        }
        Some("reach") => {
            let file = args.get(1).ok_or_else(usage)?;
            let output = flag_value(args, "--output");
            let report = reach_report(&load(file)?)?;
            let text =
                if args.iter().any(|a| a == "--summary") { summary(&report) } else { to_json(&report)? };
            write_out(output.as_deref(), &text)?;
            if output.is_some() {
                // The JSON went to the file, so the terminal gets the summary.
                write_out(None, &summary(&report))?;
            }
            Ok(())
        }
        Some("draw") => {
            let scenario = scenario_with_flags(args.get(1).ok_or_else(usage)?, args)?;
            let text = to_json(&drawings(&prepare(&scenario)?, args)?)?;
            write_out(flag_value(args, "--output").as_deref(), &text)
        }
        Some("solve") => {
            let scenario = scenario_with_flags(args.get(1).ok_or_else(usage)?, args)?;
            // The report and the exported programs need no internal approximations.
            let run = solve_with(&prepare(&scenario)?, InitialTubes::Outer)?;
            if let Some(path) = flag_value(args, "--export-problems") {
                let stages: Vec<_> =
                    run.stages.iter().map(|s| s.problem.export(s.stage, &s.aircraft, &s.outcome)).collect();
                write_out(Some(&path), &to_json(&serde_json::json!({ "stages": stages }))?)?;
            }
            let output = flag_value(args, "--output");
            let text = if args.iter().any(|a| a == "--summary") {
                solve_summary(&run.report)
            } else {
                to_json(&run.report)?
            };
            write_out(output.as_deref(), &text)?;
            if output.is_some() {
                write_out(None, &solve_summary(&run.report))?;
            }
            Ok(())
        }
        _ => Err(usage()),
    }
}

/// The scenario of `file` with `--method` applied.
fn scenario_with_flags(file: &str, args: &[String]) -> Result<Scenario, Error> {
    let mut scenario = parse_file(file)?;
    if let Some(method) = flag_value(args, "--method") {
        scenario.synthesis.method = serde_json::from_value(serde_json::Value::String(method.clone()))
            .map_err(|_| {
                Error::new(ErrorCode::InvalidField, format!("unknown method {method:?}; {USAGE}"))
            })?;
    }
    Ok(scenario)
}

/// `draw`'s options from the flags; the axes default to the first aircraft's position axes.
fn drawing_options(prepared: &PreparedScenario, args: &[String]) -> Result<DrawingOptions, Error> {
    let number = |flag: &str, default: usize| -> Result<usize, Error> {
        flag_value(args, flag).map_or(Ok(default), |v| {
            v.parse().map_err(|_| {
                Error::new(ErrorCode::InvalidField, format!("{flag} takes a whole number, not {v:?}"))
            })
        })
    };
    let axes = match flag_value(args, "--axes") {
        Some(list) => {
            list.split(',').map(|v| v.trim().parse()).collect::<Result<Vec<usize>, _>>().map_err(|_| {
                Error::new(ErrorCode::InvalidField, format!("--axes takes I,J or I,J,K, not {list:?}"))
            })?
        }
        None => prepared.aircraft[0].model.position_axes.clone(),
    };
    Ok(DrawingOptions { axes, points: number("--points", 72)?, stride: number("--stride", 1)? })
}

/// `draw`: the projected tubes and certificate of the original control sets ("before") and,
/// with `--solve`, of the synthesised ones ("after") with the synthesis outcome.
fn drawings(prepared: &PreparedScenario, args: &[String]) -> Result<serde_json::Value, Error> {
    let options = drawing_options(prepared, args)?;
    let times = prepared.grid.times();
    let separation = prepared.scenario.separation;
    // With --solve, the synthesis's own initial tubes and certificate are the "before".
    let run = if args.iter().any(|a| a == "--solve") { Some(solve(prepared)?) } else { None };
    let computed;
    let tubes = match &run {
        Some(run) => &run.initial_tubes,
        None => {
            computed = compute_tubes(prepared, &prepared.aircraft)?;
            &computed
        }
    };
    let report = report_of(prepared, tubes, false)?;
    let before_drawings = draw_tubes(&prepared.aircraft, tubes, &times, &options)?;
    let (before_certificate, after, synthesis) = match &run {
        Some(run) => {
            let after = match &run.final_tubes {
                Some((aircraft, _outer)) => serde_json::json!({
                    "certificate": run.report.final_certificate,
                    "aircraft": draw_tubes(aircraft, &compute_tubes(prepared, aircraft)?, &times, &options)?,
                }),
                None => serde_json::Value::Null,
            };
            let r = &run.report;
            let synthesis = serde_json::json!({
                "outcome": r.outcome, "certified": r.certified, "k": r.k, "method": r.method,
                "roles": r.roles, "encounter": r.encounter, "attempts": r.attempts, "controlSets": r.control_sets,
            });
            (serde_json::to_value(&r.initial).map_err(serialisation)?, after, synthesis)
        }
        None => {
            let certificate = certify(&prepared.aircraft, tubes, separation, &[])?;
            (
                serde_json::to_value(&certificate).map_err(serialisation)?,
                serde_json::Value::Null,
                serde_json::Value::Null,
            )
        }
    };
    let names = &prepared.aircraft[0].model.state_names;
    Ok(serde_json::json!({
        "engine": report.engine,
        "scenario": report.scenario,
        "times": times,
        "separation": separation,
        "axes": options.axes,
        "axisNames": options.axes.iter().map(|&a| names.get(a).cloned().unwrap_or_default()).collect::<Vec<_>>(),
        "closest": report.closest,
        "before": { "certificate": before_certificate, "aircraft": before_drawings },
        "after": after,
        "synthesis": synthesis,
    }))
}

fn serialisation(e: serde_json::Error) -> Error {
    Error::new(ErrorCode::Numerical, format!("cannot serialise the result: {e}"))
}

fn solve_summary(r: &SolveReport) -> String {
    let mut out = format!(
        "{}: {} yields; tau = {:.3} s, l* = {:?}; method {:?}\n",
        r.scenario.as_deref().unwrap_or("scenario"),
        r.roles[0],
        r.encounter.tau,
        r.encounter.l_star.iter().map(|v| (v * 1e4).round() / 1e4).collect::<Vec<_>>(),
        r.method
    );
    out += &format!(
        "initial tubes: certified {} (least margin {:.4} m)\n",
        r.initial.certified,
        r.initial.min_margin()
    );
    for a in &r.attempts {
        out += &format!(
            "k = {:.3e}: {} round(s), {} constraint(s); part I {:?} (log det {:.4}, margin {:.4}), \
             part II {:?} (log det {:.4}){}\n",
            a.k,
            a.rounds,
            a.constraints,
            a.part_one.status,
            a.part_one.log_det,
            a.part_one.margin,
            a.part_two.status,
            a.part_two.log_det,
            a.certified.map_or(String::new(), |c| format!(
                "; certified {c} (least margin {:.4} m)",
                a.min_margin.unwrap_or(f64::NAN)
            ))
        );
    }
    out += &format!("outcome: {:?}, certified {}\n", r.outcome, r.certified);
    out
}

fn flag_value(args: &[String], flag: &str) -> Option<String> {
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned()
}

fn parse_file(file: &str) -> Result<Scenario, Error> {
    parse_scenario(&read_bounded(file)?)
}

/// The text of `file` (`-`: standard input), read up to one byte past the input limit: an
/// endless pipe or `/dev/zero` is refused without filling the memory first.
fn read_bounded(file: &str) -> Result<String, Error> {
    use std::io::Read;
    let cannot_read = |e: std::io::Error| Error::new(ErrorCode::Io, format!("cannot read {file}: {e}"));
    let source: Box<dyn Read> = if file == "-" {
        Box::new(std::io::stdin())
    } else {
        Box::new(std::fs::File::open(file).map_err(cannot_read)?)
    };
    let mut bytes = Vec::new();
    source.take(limits::MAX_INPUT_BYTES as u64 + 1).read_to_end(&mut bytes).map_err(cannot_read)?;
    if bytes.len() > limits::MAX_INPUT_BYTES {
        return Err(Error::new(
            ErrorCode::LimitExceeded,
            format!(
                "{} holds more than {} bytes, the limit of a scenario",
                if file == "-" { "standard input" } else { file },
                limits::MAX_INPUT_BYTES
            ),
        ));
    }
    String::from_utf8(bytes)
        .map_err(|_| Error::new(ErrorCode::InvalidField, format!("cannot read {file}: it is not UTF-8 text")))
}

fn load(file: &str) -> Result<PreparedScenario, Error> {
    prepare(&parse_file(file)?)
}

fn to_json<T: serde::Serialize>(report: &T) -> Result<String, Error> {
    serde_json::to_string(report).map(|s| s + "\n").map_err(serialisation)
}

fn summary(report: &ReachReport) -> String {
    let mut out = format!(
        "{}: {} aircraft, {} samples, step {:.4} s\n",
        report.scenario.as_deref().unwrap_or("scenario"),
        report.aircraft.len(),
        report.times.len(),
        report.step
    );
    for c in &report.closest {
        out += &format!(
            "closest approach {} - {} at t = {:.3} s: centres {:.3} m apart; separation margin {:.4} m ({}); \
             inner sets within {:.4} m ({})\n",
            c.pair[0],
            c.pair[1],
            c.time,
            c.centre_distance,
            c.separation_margin,
            if c.outer_sets_separated { "outer sets separated" } else { "outer sets NOT separated" },
            c.inner_distance_upper_bound,
            if c.separation_violated { "separation provably violated" } else { "no violation proven" },
        );
    }
    out
}

fn write_out(path: Option<&str>, text: &str) -> Result<(), Error> {
    let io = |e: std::io::Error| Error::new(ErrorCode::Io, format!("cannot write the output: {e}"));
    match path {
        Some(p) => std::fs::write(p, text).map_err(io),
        None => std::io::stdout().lock().write_all(text.as_bytes()).map_err(io),
    }
}
