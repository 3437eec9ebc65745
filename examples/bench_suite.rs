//! The native half of issue 7's benchmark run (`scripts/bench.sh`): fixed timings on the
//! quadrotor scenario and scaling sweeps on random systems, as JSON for `bench/report.py`.
//!
//! ```text
//! cargo run --release --example bench_suite -- --out DIR [--quick]
//! ```
//! writes `DIR/native.json` and the scaling scenarios `DIR/scenarios/*.json` (for the wasm half,
//! `bench/wasm-point.mjs`). Random systems come from [`random_system`] with a fixed seed.
//! Peak memory is the process's peak resident set (`VmHWM`), reset before each measurement
//! through `/proc/self/clear_refs`; it includes the process's baseline.
#![allow(missing_docs, clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use reachguard::linalg::Mat;
use reachguard::reach::directions::SplitMix64;
use reachguard::reach::{compute_outer_tube, compute_tube};
use reachguard::scenario::{parse_scenario, prepare, PreparedScenario, SynthesisMethod};
use reachguard::solve::{certify, compute_tubes, solve, solve_with, InitialTubes};
use reachguard::synth::data::QuadratureCache;
use reachguard::synth::encounter::find_encounter;
use reachguard::synth::two_stage::{part_one, part_one_row, Constraint};
use serde_json::{json, Value};

/// Freed memory stays with the process for the next computation (Cargo.toml says why).
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Seed of every random system (documented in BENCHMARKS.md).
const SEED: u64 = 20261212;

struct Options {
    out: PathBuf,
    quick: bool,
}

fn options() -> Options {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.iter().position(|a| a == "--out").and_then(|i| args.get(i + 1)).expect("--out DIR");
    Options { out: PathBuf::from(out), quick: args.iter().any(|a| a == "--quick") }
}

/// Median, min and max of `runs` timings (ms) of `f`, after one warm-up call.
fn time_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> Value {
    std::hint::black_box(f());
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    json!({ "median": times[times.len() / 2], "min": times[0], "max": times[times.len() - 1], "runs": runs })
}

/// Peak resident set (bytes) while `f` runs, from `VmHWM` after resetting it; `None` off Linux.
fn peak_rss<T>(f: impl FnOnce() -> T) -> (T, Option<u64>) {
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let value = f();
    let peak = std::fs::read_to_string("/proc/self/status").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("VmHWM:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
    });
    (value, if reset { peak.map(|kb| kb * 1024) } else { None })
}

fn scenario_file(name: &str) -> PreparedScenario {
    let path = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    prepare(&parse_scenario(&std::fs::read_to_string(path).unwrap()).unwrap()).unwrap()
}

/// Flops of the tube recursions (both), per direction: counted from the lane kernels in
/// `kernels/src/` with the step matrices' actual non-zeros (`p`): per step `Phi^{-T} l` and its
/// norm; on the external shapes' pattern (`na` entries) `Phi X Phi'` as compiled, the products
/// `l_i l_j`, the weights' quadratic forms and the external sum; `Phi M`, `M' l`, per inner part
/// `S l`, the reflection and `M += S H`; per sample `M M'` (one triangle). Square roots and
/// divisions count one each. Entries that are structural zeros are not counted (nor computed).
fn tube_flops_per_direction(p: &reachguard::reach::Propagator, steps: usize, samples: usize) -> f64 {
    let n = p.kernel.packing.n as f64;
    let np = p.kernel.packing.len() as f64;
    let na = p.kernel.pattern.len() as f64;
    let parts = p.kernel.outer_active.len() as f64;
    let advance = 2.0 * p.kernel.phi_inv_t_rows.nnz() as f64 + 2.0 * n + 1.0 + n;
    let external = 2.0 * p.kernel.sandwich.madds() as f64
        + 2.0 * na
        + 2.0 * na * (1.0 + parts)
        + n
        + na * (1.0 + 2.0 * parts)
        + 4.0 * (1.0 + parts);
    let inner: f64 = p
        .kernel
        .inner_rows
        .iter()
        .map(|s| 2.0 * s.nnz() as f64 * 2.0 + 2.0 * n * 3.0 + 3.0 * n * n + n)
        .sum();
    let internal = 2.0 * p.kernel.phi_rows.nnz() as f64 * n + 2.0 * n * n + inner;
    let gram = 2.0 * n * np;
    (advance + external + internal) * steps as f64 + gram * samples as f64
}

/// Runs `f` with the tubes capped at one thread (see `reachguard::reach::tube::THREADS_VARIABLE`).
fn one_thread<T>(f: impl FnOnce() -> T) -> T {
    let variable = reachguard::reach::tube::THREADS_VARIABLE;
    let before = std::env::var(variable).ok();
    std::env::set_var(variable, "1");
    let out = f();
    match before {
        Some(v) => std::env::set_var(variable, v),
        None => std::env::remove_var(variable),
    }
    out
}

fn tube_flops(prepared: &PreparedScenario) -> f64 {
    prepared
        .aircraft
        .iter()
        .map(|a| {
            let p = reachguard::reach::Propagator::new(&a.problem, prepared.grid.step()).unwrap();
            let per_direction =
                tube_flops_per_direction(&p, prepared.grid.total_steps(), prepared.grid.samples + 1);
            per_direction * a.directions.len() as f64
        })
        .sum()
}

/// What the peers compute, timed here on the same problem: aircraft A's tube of each paper
/// scenario (the Ellipsoidal Toolbox's `reach_ea` is external only), and the final stage
/// programs of every method (cvxpy solves the same exported programs).
fn peer_comparable(quick: bool) -> Value {
    // A tube takes about a millisecond and this VM's timings jump when its other vCPU is busy:
    // more runs steady the median that the peer ratios use.
    let runs = if quick { 1 } else { 61 };
    let mut out = serde_json::Map::new();
    for (key, name) in [("quadrotor", "quadrotor-pair"), ("fixedwing", "fixedwing-pair")] {
        let mut prepared = scenario_file(name);
        let a = prepared.aircraft[0].clone();
        let mut stages = serde_json::Map::new();
        for method in
            [SynthesisMethod::ScaledInitialSet, SynthesisMethod::MatrixNorm, SynthesisMethod::ExactSupport]
        {
            prepared.scenario.synthesis.method = method;
            let run = solve(&prepared).unwrap();
            let timed: Vec<Value> = run
                .stages
                .iter()
                .map(|s| json!({ "stage": s.stage, "aircraft": s.aircraft, "solve": time_ms(if quick { 1 } else { 30 }, || s.problem.solve().unwrap()) }))
                .collect();
            stages.insert(serde_json::to_value(method).unwrap().as_str().unwrap().to_string(), json!(timed));
        }
        out.insert(
            key.to_string(),
            json!({
                "aircraft": a.name,
                "outer": time_ms(runs, || compute_outer_tube(&a.problem, &prepared.grid, &a.directions).unwrap()),
                "full": time_ms(runs, || compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap()),
                "outerOneThread": one_thread(|| time_ms(runs, || compute_outer_tube(&a.problem, &prepared.grid, &a.directions).unwrap())),
                "stages": stages,
            }),
        );
    }
    Value::Object(out)
}

fn fixed(quick: bool) -> Value {
    let prepared = scenario_file("quadrotor-pair");
    let runs = if quick { 1 } else { 15 };
    let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
    let encounter = find_encounter(&prepared, &tubes).unwrap();
    let at_tau = Constraint { sample: encounter.sample, direction: encounter.l_star.clone(), allowance: 0.0 };
    let row = part_one_row(&prepared, &tubes, &encounter, &at_tau, &mut QuadratureCache::default()).unwrap();
    let stage = part_one(prepared.scenario.synthesis.method, prepared.scenario.synthesis.k, vec![row]);
    let reach = time_ms(runs, || compute_tubes(&prepared, &prepared.aircraft).unwrap());
    let flops = tube_flops(&prepared);
    let reach_one_thread =
        one_thread(|| time_ms(runs, || compute_tubes(&prepared, &prepared.aircraft).unwrap()));
    json!({
        "reach": reach,
        "reachOneThread": reach_one_thread,
        "reachFlops": flops,
        "reachGflops": flops / (reach["median"].as_f64().unwrap() * 1e6),
        "certify": time_ms(runs, || certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[]).unwrap()),
        "partOne": time_ms(if quick { 1 } else { 50 }, || stage.solve().unwrap()),
        // What `reachguard solve` and the JS `solve(scenario)` run: no internal approximations
        // of the initial tubes, which only a display needs.
        "solve": time_ms(if quick { 1 } else { 30 }, || solve_with(&prepared, InitialTubes::Outer).unwrap()),
    })
}

/// A random `n`-state system of `family`, with `m` inputs: `stable` (`A = Q D Q' + K`,
/// `D` uniform in `[-2, -0.1]`, `K` skew with entries up to 0.5), `marginal` (chains of double
/// integrators with a random coupling of the velocities, skew) or `stiff` (like stable, `D`
/// log-spaced from `-0.1` to `-1000`). `B` has normal entries / sqrt(n).
pub fn random_system(family: &str, n: usize, m: usize, rng: &mut SplitMix64) -> (Mat, Mat) {
    let normal = |rng: &mut SplitMix64, r, c| Mat::from_fn(r, c, |_, _| rng.normal());
    let skew = |rng: &mut SplitMix64, scale: f64| {
        let k = normal(rng, n, n) * (scale / (n as f64).sqrt());
        (&k - k.transpose()) * 0.5
    };
    let a = match family {
        "marginal" => {
            let mut a = Mat::zeros(n, n);
            for i in (0..n - 1).step_by(2) {
                a[(i, i + 1)] = 1.0;
            }
            let coupling = skew(rng, 0.3);
            for i in (1..n).step_by(2) {
                for j in (1..n).step_by(2) {
                    a[(i, j)] = coupling[(i, j)];
                }
            }
            a
        }
        _ => {
            let q = normal(rng, n, n).qr().q();
            let d = Mat::from_diagonal(&reachguard::linalg::Vector::from_fn(n, |i, _| {
                let t = if n > 1 { i as f64 / (n - 1) as f64 } else { 0.0 };
                if family == "stiff" {
                    -(10f64).powf(-1.0 + 4.0 * t)
                } else {
                    -0.1 - 1.9 * rng.uniform()
                }
            }));
            &q * d * q.transpose() + skew(rng, 0.5)
        }
    };
    (a, normal(rng, n, m) * (1.0 / (n as f64).sqrt()))
}

fn rows(m: &Mat) -> Value {
    json!(m.row_iter().map(|r| r.iter().copied().collect::<Vec<f64>>()).collect::<Vec<_>>())
}

/// A scenario of `aircraft` copies of one random system, starting 10 m apart along the first
/// position axis and drifting towards each other.
fn scaling_scenario(family: &str, n: usize, directions: usize, samples: usize, aircraft: usize) -> Value {
    let mut rng = SplitMix64(SEED ^ (n as u64) << 8 ^ directions as u64);
    let m = (n / 2).clamp(1, 3);
    let (a, b) = random_system(family, n, m, &mut rng);
    let planes: Vec<Value> = (0..aircraft)
        .map(|i| {
            let mut centre = vec![0.0; n];
            centre[0] = 10.0 * i as f64;
            if n > 2 {
                centre[1] = if i % 2 == 0 { 1.0 } else { -1.0 };
            }
            json!({
                "name": format!("P{i}"),
                "model": { "kind": "linear", "a": rows(&a), "b": rows(&b), "positionAxes": [0, 1] },
                "initialSet": { "center": centre, "shape": { "diagonal": vec![0.01; n] } },
                "controlSet": { "shape": { "diagonal": vec![0.04; m] } },
            })
        })
        .collect();
    json!({
        "name": format!("{family}-n{n}-d{directions}-s{samples}-a{aircraft}"),
        "horizon": 5.0,
        "samples": samples,
        "separation": 0.5,
        "directions": { "count": directions },
        "synthesis": { "method": "exactSupport", "k": 1.0 },
        "aircraft": planes,
    })
}

/// The sweeps: each varies one size from the base (n = 10, 30 directions, 200 samples, two
/// aircraft) for every family.
fn sweep_points(quick: bool) -> Vec<(&'static str, &'static str, usize, usize, usize, usize)> {
    let mut points = Vec::new();
    let families: &[&str] = if quick { &["stable"] } else { &["stable", "marginal", "stiff"] };
    let dims: &[usize] = if quick { &[4, 6] } else { &[4, 8, 16, 32, 64] };
    let dirs: &[usize] = if quick { &[1, 2] } else { &[1, 4, 16, 64, 256, 512] };
    let samples: &[usize] = if quick { &[10, 20] } else { &[50, 200, 1000, 5000] };
    let craft: &[usize] = if quick { &[2, 3] } else { &[2, 4, 8, 16] };
    let (n0, d0, s0) = if quick { (4, 2, 10) } else { (10, 30, 200) };
    for &f in families {
        points.extend(dims.iter().map(|&n| ("stateDim", f, n, d0, s0, 2)));
        points.extend(dirs.iter().map(|&d| ("directions", f, n0, d, s0, 2)));
        points.extend(samples.iter().map(|&s| ("samples", f, n0, d0, s, 2)));
        points.extend(craft.iter().map(|&a| ("aircraft", f, n0, d0, s0, a)));
    }
    points
}

fn scaling(quick: bool, dir: &Path) -> Vec<Value> {
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    sweep_points(quick)
        .into_iter()
        .map(|(sweep, family, n, directions, samples, aircraft)| {
            let scenario = scaling_scenario(family, n, directions, samples, aircraft);
            let name = scenario["name"].as_str().unwrap().to_string();
            let text = serde_json::to_string(&scenario).unwrap();
            std::fs::write(dir.join("scenarios").join(format!("{name}.json")), &text).unwrap();
            let prepared = prepare(&parse_scenario(&text).unwrap()).unwrap();
            let runs = if quick { 1 } else { 3 };
            let (tubes, peak) = peak_rss(|| compute_tubes(&prepared, &prepared.aircraft).unwrap());
            let reach = time_ms(runs, || compute_tubes(&prepared, &prepared.aircraft).unwrap());
            let verify = time_ms(runs, || certify(&prepared.aircraft, &tubes, 0.5, &[]).unwrap());
            // The synthesis handles two aircraft; its rounds recompute tubes and certificates.
            let synthesis = (aircraft == 2 && n <= 32 && directions <= 64 && samples <= 1000).then(|| {
                let outcome = solve(&prepared).map(|r| r.report.outcome);
                let mut timing = time_ms(1, || solve(&prepared));
                timing["outcome"] = json!(outcome.ok());
                timing
            });
            let flops = tube_flops(&prepared);
            eprintln!("{sweep} {name}: reach {:.2} ms", reach["median"].as_f64().unwrap());
            json!({
                "sweep": sweep, "family": family, "scenario": name,
                "stateDim": n, "directions": directions, "samples": samples, "aircraft": aircraft,
                "reach": reach, "reachPeakBytes": peak, "reachFlops": flops,
                "reachGflops": flops / (reach["median"].as_f64().unwrap() * 1e6),
                "verify": verify, "synthesis": synthesis,
            })
        })
        .collect()
}

fn main() {
    let options = options();
    std::fs::create_dir_all(&options.out).unwrap();
    let result = json!({
        "quick": options.quick,
        "seed": SEED,
        "kernelIsa": format!("{:?}", reachguard_kernels::batch::Isa::detected()),
        "fixed": fixed(options.quick),
        "peerComparable": peer_comparable(options.quick),
        "scaling": scaling(options.quick, &options.out),
    });
    let path = options.out.join("native.json");
    std::fs::write(&path, serde_json::to_string_pretty(&result).unwrap()).unwrap();
    eprintln!("wrote {}", path.display());
}
