//! Synthesis of the quadrotor scenario (issue 3's benchmark): the whole `solve` (initial tubes
//! and certificate, Part I and Part II under the k schedule with its rounds, final tubes and
//! certificate), Part I alone at `(tau, l*)`, and one certificate of two tubes.
//! Run with `cargo bench --bench solve`.
#![allow(missing_docs, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use reachguard::scenario::{parse_scenario, prepare, PreparedScenario};
use reachguard::solve::{certify, compute_tubes, solve_with, InitialTubes};
use reachguard::synth::data::QuadratureCache;
use reachguard::synth::encounter::find_encounter;
use reachguard::synth::two_stage::{part_one, part_one_row, Constraint};

/// Freed memory stays with the process for the next computation (Cargo.toml says why).
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn quadrotor() -> PreparedScenario {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/quadrotor-pair.json"))
        .expect("the shipped scenario");
    prepare(&parse_scenario(&text).expect("parses")).expect("valid")
}

fn synthesis(c: &mut Criterion) {
    let prepared = quadrotor();
    let mut group = c.benchmark_group("quadrotor-pair");
    group.sample_size(10);
    group.bench_function("solve (whole pipeline)", |b| {
        b.iter(|| std::hint::black_box(solve_with(&prepared, InitialTubes::Outer).expect("solve")))
    });
    let tubes = compute_tubes(&prepared, &prepared.aircraft).expect("tubes");
    let encounter = find_encounter(&prepared, &tubes).expect("encounter");
    let at_tau = Constraint { sample: encounter.sample, direction: encounter.l_star.clone(), allowance: 0.0 };
    let method = prepared.scenario.synthesis.method;
    group.bench_function("part I data (support data at tau)", |b| {
        b.iter(|| {
            std::hint::black_box(
                part_one_row(&prepared, &tubes, &encounter, &at_tau, &mut QuadratureCache::default())
                    .expect("row"),
            )
        })
    });
    let row =
        part_one_row(&prepared, &tubes, &encounter, &at_tau, &mut QuadratureCache::default()).expect("row");
    let stage = part_one(method, prepared.scenario.synthesis.k, vec![row]);
    group.bench_function("part I solve (Clarabel, tau only)", |b| {
        b.iter(|| std::hint::black_box(stage.solve().expect("solve")))
    });
    group.bench_function("certificate of two tubes", |b| {
        b.iter(|| std::hint::black_box(certify(&prepared.aircraft, &tubes, 1.0, &[]).expect("certify")))
    });
    group.finish();
}

criterion_group!(benches, synthesis);
criterion_main!(benches);
