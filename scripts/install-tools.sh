#!/usr/bin/env bash
# Installs what building and testing the wasm package needs, skipping what is there:
# the wasm32 target, wasm-pack 0.15.1, wasm-bindgen-cli 0.2.130 (about 3 minutes each from
# source), and the npm tools of tools/ (binaryen's wasm-opt, TypeScript).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
if ! wasm-pack --version 2>/dev/null | grep -q "0.15.1"; then
  cargo install wasm-pack --version 0.15.1 --locked
fi
# Without --locked: a dependency in its lock file is missing from the registry.
if ! wasm-bindgen --version 2>/dev/null | grep -q "0.2.130"; then
  cargo install wasm-bindgen-cli --version 0.2.130
fi
if [[ ! -x tools/node_modules/.bin/wasm-opt || ! -x tools/node_modules/.bin/tsc ]]; then
  (cd tools && npm ci --no-audit --no-fund --silent)
fi
