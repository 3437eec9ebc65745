#!/usr/bin/env bash
# Installs what building and testing the wasm package needs, skipping what is there:
# the wasm32 target, wasm-pack 0.15.1, wasm-bindgen-cli 0.2.130 (about 3 minutes each from
# source), the nightly toolchain with the standard library's source (the threaded wasm build,
# scripts/build-threads.sh, rebuilds std with atomics), the npm tools of tools/ (binaryen's
# wasm-opt, TypeScript, playwright-core) and Debian's chromium for the browser tests (tests/browser/; playwright's own browser downloads
# cannot work here).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
  rustup toolchain install nightly --profile minimal
fi
if ! rustup component list --toolchain nightly --installed 2>/dev/null | grep -qx rust-src; then
  rustup component add rust-src --toolchain nightly
fi
if ! wasm-pack --version 2>/dev/null | grep -q "0.15.1"; then
  cargo install wasm-pack --version 0.15.1 --locked
fi
# Without --locked: a dependency in its lock file is missing from the registry.
if ! wasm-bindgen --version 2>/dev/null | grep -q "0.2.130"; then
  cargo install wasm-bindgen-cli --version 0.2.130
fi
if [[ ! -x tools/node_modules/.bin/wasm-opt || ! -x tools/node_modules/.bin/tsc \
      || ! -d tools/node_modules/playwright-core ]]; then
  (cd tools && npm ci --no-audit --no-fund --silent)
fi
if [[ ! -x /usr/bin/chromium ]]; then
  SUDO=()
  if [[ "$(id -u)" -ne 0 ]]; then SUDO=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  if ! "${SUDO[@]}" apt-get install -y chromium; then
    "${SUDO[@]}" apt-get update
    "${SUDO[@]}" apt-get install -y chromium
  fi
fi
