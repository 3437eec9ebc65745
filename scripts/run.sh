#!/usr/bin/env bash
# The main job: set up what is missing, build the engine and the npm package, compute and
# certify the paper's two quadrotors (or the scenario given as $1) natively, and serve the page
# on that scenario, printing its URL. Full JSON goes to target/<name>.reach.json and
# target/<name>.solve.json. Stop the server with Ctrl-C. PORT overrides the port (8080).
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-scenarios/quadrotor-pair.json}"
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)" >&2; exit 1; }
command -v node >/dev/null || { echo "Node 20 with npm is required" >&2; exit 1; }
bash scripts/install-tools.sh
cargo build --release --quiet
name="$(basename "$scenario" .json)"
./target/release/reachguard reach "$scenario" --output "target/$name.reach.json"
./target/release/reachguard solve "$scenario" --output "target/$name.solve.json"
echo "full results (JSON): target/$name.reach.json, target/$name.solve.json"
bash scripts/build-package.sh
exec node scripts/serve.mjs --port "${PORT:-8080}" --scenario "$name"
