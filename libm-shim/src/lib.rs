//! The natural logarithm of the process, made the same as in wasm32.
//!
//! Clarabel evaluates its exponential cones with `f64::ln` (in `logsafe`). Natively that is the
//! C library's `log` (glibc); on `wasm32-unknown-unknown` it is the pure-Rust port of musl's
//! `log` that the `libm` crate also holds. The two differ in the last bit on about one input in
//! a hundred, and the interior-point path amplifies that, so `solve` natively and in wasm would
//! agree only to about 1e-4. Defining the C symbol `log` here makes every native binary that
//! links reachguard resolve it to `libm::log` instead (a definition in the program wins over the
//! shared C library), so the native and wasm builds compute the same bits. Only `log`: it is the
//! one transcendental function Clarabel's cones call for reachguard's programs; the engine's own
//! code calls `libm` directly.

/// `log(x)` as `libm::log`: the C symbol, for native targets only (wasm32's std already uses it).
#[cfg(not(target_arch = "wasm32"))]
#[no_mangle]
pub extern "C" fn log(x: f64) -> f64 {
    libm::log(x)
}
