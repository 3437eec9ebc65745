//! `solve` or `reach` of a scenario `N` times in one process, on one thread, for the
//! instruction counts of `bench/count.mjs` (the counts of `N` calls less those of one are those
//! of `N - 1` calls, the process's set-up taken out):
//!
//! ```text
//! REACHGUARD_THREADS=1 cargo run --release --example call_loop -- solve|reach SCENARIO N
//! ```
//! `solve` is the benchmarks' (`solve_with`, outer initial tubes), `reach` the tubes of every
//! aircraft with their internal approximations (`compute_tubes`).
#![allow(missing_docs, clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use reachguard::scenario::{parse_scenario, prepare};
use reachguard::solve::{compute_tubes, solve_with, InitialTubes};

/// As in the benchmarks (Cargo.toml says why).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [mode, file, calls] = args.as_slice() else {
        panic!("usage: call_loop solve|reach SCENARIO N");
    };
    let text = std::fs::read_to_string(file).expect("the scenario file");
    let prepared = prepare(&parse_scenario(&text).expect("a scenario")).expect("a valid scenario");
    let calls: usize = calls.parse().expect("N, a count");
    for _ in 0..calls {
        match mode.as_str() {
            "solve" => drop(std::hint::black_box(solve_with(&prepared, InitialTubes::Outer).unwrap())),
            "reach" => drop(std::hint::black_box(compute_tubes(&prepared, &prepared.aircraft).unwrap())),
            _ => panic!("mode is solve or reach, not {mode}"),
        }
    }
}
