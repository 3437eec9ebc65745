#!/usr/bin/env bash
# Set up and run the main job: build the engine, compute the reach tubes of the paper's two
# quadrotors (or of the scenario given as $1), then synthesise their control sets and certify
# the final tubes. Full JSON goes to target/<name>.reach.json and target/<name>.solve.json,
# summaries to the terminal.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-scenarios/quadrotor-pair.json}"
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)" >&2; exit 1; }
cargo build --release --quiet
name="$(basename "$scenario" .json)"
./target/release/reachguard reach "$scenario" --output "target/$name.reach.json"
./target/release/reachguard solve "$scenario" --output "target/$name.solve.json"
echo "full results (JSON): target/$name.reach.json, target/$name.solve.json"
