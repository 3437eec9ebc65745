#!/usr/bin/env bash
# Build the npm package in pkg/ (offline): wasm-pack's web build, size-optimised by wasm-opt
# from the npm package binaryen (tools/), then the threaded build in pkg/threads/, then the
# overlay of pkg-config/.
# Needs wasm-pack 0.15.1 and wasm-bindgen-cli 0.2.130 on PATH, and for the threaded build the
# nightly toolchain with rust-src (scripts/install-tools.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ! -x tools/node_modules/.bin/wasm-opt ]]; then
  (cd tools && npm ci --no-audit --no-fund --silent)
fi
export PATH="$PWD/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"
wasm-pack build --profile wasm-release --target web --out-dir pkg --out-name reachguard
bash scripts/build-threads.sh pkg/threads
node pkg-config/assemble.mjs
ls -l pkg/reachguard_bg.wasm pkg/threads/reachguard_bg.wasm | awk '{print $9 ": " $5 " bytes"}'
