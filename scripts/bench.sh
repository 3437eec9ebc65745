#!/usr/bin/env bash
# Regenerates BENCHMARKS.md and bench/plots/ from one run on this machine (issue 7): the native
# suite (examples/bench_suite.rs: the quadrotor targets and the scaling sweeps on random
# systems), the same in wasm under Node (bench/node-bench.mjs, bench/wasm-point.mjs per
# scenario), instruction counts (bench/count.mjs), the page in Chromium (bench/page-bench.mjs),
# the peers on identical problems (python/peers/), then bench/report.py writes the report and
# the plots.
#   bash scripts/bench.sh            full run (about 18-26 minutes here)
#   bash scripts/bench.sh --quick    tiny sizes, one run each (about 80 s): writes the report
#                                    into target/bench-quick/ and leaves BENCHMARKS.md alone; the
#                                    test command runs it so the scripts cannot rot
# Best run on an idle machine: timings share the cores with anything else running. The host's
# own speed is probed at the start and the end (bench/probe.mjs) and reported beside the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=""
[[ "${1:-}" == "--quick" ]] && quick="--quick"
bash scripts/install-tools.sh
export PATH="$PWD/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"

if [[ -n "$quick" ]]; then
  out=target/bench-quick
  md="$out/BENCHMARKS.md"
  plots="$out/plots"
  page_runs=2
  point_runs=1
else
  out=target/bench-full
  md=BENCHMARKS.md
  plots=bench/plots
  page_runs=15
  point_runs=3
fi
rm -rf "$out"
mkdir -p "$out"

echo "== bench: build (native suite, CLI, npm package, bench venv)"
cargo build --release --bin reachguard --example bench_suite --example call_loop
# The full run measures a fresh package; the quick one reuses the test command's build.
if [[ -z "$quick" || ! -f pkg/reachguard_bg.wasm ]]; then bash scripts/build-package.sh; fi
bash scripts/python-env.sh .venv-bench python/requirements-bench.txt
node bench/machine.mjs "$out/machine.json"
node bench/probe.mjs "$out/probe.json" start $quick

echo "== bench: native suite"
target/release/examples/bench_suite --out "$out" $quick

echo "== bench: wasm in Node"
node bench/node-bench.mjs $quick --json "$out/wasm-fixed.json"
node bench/wasm-sweep.mjs "$out" "$point_runs"
# Not part of the report: the A/B tool for comparing builds (bench/ab.mjs), kept from rotting.
if [[ -n "$quick" ]]; then
  node bench/ab.mjs reach 1 pkg pkg
  node bench/ab.mjs --threads reach-arrays 1 pkg
fi

echo "== bench: instruction counts (cachegrind)"
node bench/count.mjs "$out/counts.json" $quick

echo "== bench: the page in Chromium"
node bench/page-bench.mjs "$page_runs" --json "$out/page.json"

echo "== bench: peers (Ellipsoidal Toolbox port, cvxpy)"
REACHGUARD_BIN="$PWD/target/release/reachguard" .venv-bench/bin/python python/peers/ellipsoidal_toolbox_bench.py $quick --json "$out/peers-et.json"
REACHGUARD_BIN="$PWD/target/release/reachguard" .venv-bench/bin/python python/peers/cvxpy_bench.py $quick --json "$out/peers-cvxpy.json"

echo "== bench: report"
node bench/probe.mjs "$out/probe.json" end $quick
.venv-bench/bin/python bench/report.py --in "$out" --md "$md" --plots "$plots"
if [[ -n "$quick" ]] && grep -n "not measured" "$md"; then
  echo "bench --quick: a part of the benchmark run measured nothing (above)" >&2
  exit 1
fi
