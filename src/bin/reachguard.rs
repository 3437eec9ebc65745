//! `reachguard`: the native command line.
//!
//! ```text
//! reachguard reach FILE [--output OUT] [--summary]   reach tubes as JSON
//! reachguard solve FILE [--output OUT] [--summary] [--method M] [--export-problems OUT]
//!                                                     synthesis and certificate as JSON
//! reachguard validate FILE                            checks a scenario, prints {"valid": true}
//! reachguard schema                                   the scenario JSON Schema
//! ```
//! Invalid input exits with status 2 and a JSON error `{code, message, path}` on stderr.

use std::io::Write;
use std::process::ExitCode;

use reachguard::report::{reach_report, ReachReport};
use reachguard::scenario::{parse_scenario, prepare, schema_json, PreparedScenario, Scenario};
use reachguard::solve::{solve, SolveReport};
use reachguard::{Error, ErrorCode};

const USAGE: &str = "usage: reachguard reach FILE [--output OUT] [--summary] \
| solve FILE [--output OUT] [--summary] [--method scaledInitialSet|matrixNorm|exactSupport] [--export-problems OUT] \
| validate FILE | schema";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let json = serde_json::to_string(&e).unwrap_or_else(|_| e.to_string());
            eprintln!("{json}");
            ExitCode::from(2)
        }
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
        Some("solve") => {
            let file = args.get(1).ok_or_else(usage)?;
            let mut scenario = parse_file(file)?;
            if let Some(method) = flag_value(args, "--method") {
                scenario.synthesis.method = serde_json::from_value(serde_json::Value::String(method.clone()))
                    .map_err(|_| {
                        Error::new(ErrorCode::InvalidField, format!("unknown method {method:?}; {USAGE}"))
                    })?;
            }
            let run = solve(&prepare(&scenario)?)?;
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
    let text = std::fs::read_to_string(file)
        .map_err(|e| Error::new(ErrorCode::InvalidField, format!("cannot read {file}: {e}")))?;
    parse_scenario(&text)
}

fn load(file: &str) -> Result<PreparedScenario, Error> {
    prepare(&parse_file(file)?)
}

fn to_json<T: serde::Serialize>(report: &T) -> Result<String, Error> {
    serde_json::to_string(report)
        .map(|s| s + "\n")
        .map_err(|e| Error::new(ErrorCode::Numerical, format!("cannot serialise the result: {e}")))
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
    let io = |e: std::io::Error| Error::new(ErrorCode::InvalidField, format!("cannot write the output: {e}"));
    match path {
        Some(p) => std::fs::write(p, text).map_err(io),
        None => std::io::stdout().lock().write_all(text.as_bytes()).map_err(io),
    }
}
