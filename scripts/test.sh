#!/usr/bin/env bash
# Every test of the project, in the order CI runs them. Numerical tests run optimised.
# Installs the wasm and npm tools first if they are missing (scripts/install-tools.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-tools.sh
export PATH="$PWD/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"
echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy --all-targets -- -D warnings (native, and the wasm32 API and tests)"
cargo clippy --release --workspace --all-targets -- -D warnings
cargo clippy --release --target wasm32-unknown-unknown --lib --test wasm -- -D warnings
echo "== cargo clippy of the threaded wasm build (nightly, atomics: its pool and allocator code)"
bash scripts/build-threads.sh --clippy
echo "== cargo doc (every intra-doc link resolves)"
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --workspace --quiet
echo "== cargo test --release"
cargo test --release --workspace
echo "== wasm-pack test --node (the core's tests on wasm32, shared bodies)"
wasm-pack test --node --release -- --test wasm
echo "== the npm package: build, pack, install, use (node --test tests/js)"
bash scripts/build-package.sh
cargo build --release --bin reachguard
node --test tests/js/
echo "== the page in headless Chromium (node --test tests/browser; screenshots in test-artifacts/browser)"
node --test tests/browser/
echo "== Python tests: the synthesis cross-check (cvxpy + Clarabel) and the viser demo (venv in .venv)"
bash scripts/python-env.sh
REACHGUARD_BIN="$PWD/target/release/reachguard" .venv/bin/python -m pytest python/tests -q
echo "== the benchmark run in smoke mode (tiny sizes; report in target/bench-quick/, BENCHMARKS.md untouched)"
bash scripts/bench.sh --quick
