#!/usr/bin/env bash
# The threaded wasm build (`reachguard/threads`) into OUT_DIR: the same crate and profile as the
# package's module, compiled with wasm atomics on a shared memory, which needs the standard
# library rebuilt with them (nightly `-Z build-std`); then wasm-bindgen and wasm-opt with the
# package's flags (Cargo.toml) plus threads.
# Usage: scripts/build-threads.sh OUT_DIR
#        scripts/build-threads.sh --clippy   (clippy -D warnings of the same build instead: the
#                                             pool and allocator code is compiled only here)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/build-threads.sh OUT_DIR | --clippy}
export PATH="$PWD/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"
# RUSTFLAGS replaces .cargo/config.toml's wasm32 flags, so simd128 is named again. The link
# arguments give the module an imported, shared memory of up to 4 GiB (wasm32's whole range;
# the engine's own limits, src/limits.rs, stay far below) and export the thread-local storage
# hooks wasm-bindgen's thread start-up needs.
# Size: the rebuilt std with its `optimize_for_size` feature, and panics that trap at once
# (`immediate-abort`) instead of formatting a message first that wasm32-unknown-unknown has
# nowhere to print (the plain build's panics trap with no message either): 380,240 -> 333,312
# bytes gzipped, the same speed (Node, alternating runs, 2026-12-18).
export RUSTFLAGS="-C target-feature=+simd128,+atomics,+bulk-memory,+mutable-globals \
-C link-arg=--shared-memory -C link-arg=--import-memory -C link-arg=--max-memory=4294967296 \
-C link-arg=--export=__wasm_init_tls -C link-arg=--export=__tls_size \
-C link-arg=--export=__tls_align -C link-arg=--export=__tls_base \
-Z unstable-options -C panic=immediate-abort"
std=(-Z build-std=panic_abort,std -Z build-std-features=optimize_for_size)
if [[ "$out" == --clippy ]]; then
  # Nightly rustc warns that `atomics` is an unstable target feature: that line is not a lint.
  cargo +nightly clippy --quiet --lib --target wasm32-unknown-unknown --profile wasm-release \
    --target-dir target/wasm-threads-check "${std[@]}" -- -D warnings 2>&1 \
    | { grep -v "unstable feature specified\|^  |\|^  = note\|^$" || true; }
  exit
fi
cargo +nightly build --lib --target wasm32-unknown-unknown --profile wasm-release \
  --target-dir target/wasm-threads "${std[@]}"
mkdir -p "$out"
wasm-bindgen --target web --out-dir "$out" --out-name reachguard \
  target/wasm-threads/wasm32-unknown-unknown/wasm-release/reachguard.wasm
rm -f "$out/reachguard.d.ts" "$out/reachguard_bg.wasm.d.ts"
# The package's wasm-opt flags, read from Cargo.toml so that the two builds cannot drift.
read -r -a flags <<<"$(sed -n 's/^wasm-opt = \[\(.*\)\]$/\1/p' Cargo.toml | tr -d '",')"
wasm-opt "${flags[@]}" --enable-threads "$out/reachguard_bg.wasm" -o "$out/reachguard_bg.wasm"
