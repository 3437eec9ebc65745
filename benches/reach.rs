//! Reach tubes of the quadrotor scenario: both aircraft, 30 directions, external + internal,
//! 200 samples over 5 s (issue 2's benchmark). Run with `cargo bench --bench reach`.
#![allow(missing_docs, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use reachguard::scenario::{parse_scenario, prepare};
use reachguard::solve::compute_tubes;

/// Freed memory stays with the process for the next computation (Cargo.toml says why).
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn quadrotor_tubes(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/quadrotor-pair.json"))
        .expect("the shipped scenario");
    let prepared = prepare(&parse_scenario(&text).expect("parses")).expect("valid");
    c.bench_function("quadrotor-pair reach tubes (2 aircraft, 30 dirs, 200 samples)", |b| {
        b.iter(|| std::hint::black_box(compute_tubes(&prepared, &prepared.aircraft).expect("tubes")))
    });
}

criterion_group!(benches, quadrotor_tubes);
criterion_main!(benches);
