#!/usr/bin/env bash
# Every test of the project, in the order CI runs them. Numerical tests run optimised.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy --all-targets -- -D warnings"
cargo clippy --release --workspace --all-targets -- -D warnings
echo "== cargo build --target wasm32-unknown-unknown --release"
cargo build --release --lib --target wasm32-unknown-unknown
echo "== cargo test --release"
cargo test --release --workspace
echo "== Python cross-check of the synthesis (cvxpy + Clarabel, venv in .venv)"
bash scripts/python-env.sh
cargo build --release --bin reachguard
REACHGUARD_BIN="$PWD/target/release/reachguard" .venv/bin/python -m pytest python/tests -q
