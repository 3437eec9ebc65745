//! # reachguard
//!
//! Ellipsoidal reachable sets and tubes of linear(ised) UAV dynamics, after Zhou & Baras,
//! "Reachable Set Approach to Collision Avoidance for UAVs", with outer approximations that are
//! outer by construction (DESIGN.md §2).
//!
//! The data flows one way: [`scenario`] (JSON in, validated) → [`dynamics`] (models,
//! discretisation) → [`reach`] (tubes, exact and bounded support functions) → [`synth`]
//! (control-set synthesis) → [`verify`] (certificates) → [`report`], [`solve`] and [`drawing`]
//! (results as data). [`ellipsoid`] holds the set calculus every step uses. The core has no I/O
//! and no WebAssembly dependency; `wasm` (wasm32 only) is the JS API over it.

pub mod drawing;
pub mod dynamics;
pub mod ellipsoid;
pub mod error;
pub mod limits;
pub mod linalg;
pub mod reach;
pub mod report;
pub mod scenario;
pub mod solve;
pub mod synth;
pub mod verify;
#[cfg(target_arch = "wasm32")]
pub mod wasm;

pub use error::{Error, ErrorCode, Result};

// The threaded wasm build's allocator: the standard one behind a per-thread cache of small
// blocks, since the standard one spins on one lock for every call (alloc-cache).
#[cfg(all(target_arch = "wasm32", target_feature = "atomics"))]
#[global_allocator]
static ALLOCATOR: alloc_cache::ThreadCache<std::alloc::System> =
    alloc_cache::ThreadCache::new(std::alloc::System);

// Linked for its C symbol `log` alone (see libm-shim): natively, Clarabel's logarithms are then
// those of wasm32.
#[cfg(not(target_arch = "wasm32"))]
extern crate libm_shim as _;

#[cfg(all(test, not(target_arch = "wasm32")))]
mod platform_math_tests {
    /// The shim is in effect: `f64::ln` (the C library's `log`) gives libm's bits, on inputs
    /// where glibc's `log` differs from it about once in a hundred.
    #[test]
    fn the_natural_logarithm_is_libms() {
        let mut x = 1.0001_f64;
        for i in 0..200_000 {
            x = x * 1.000_013_7 + (i as f64) * 1e-9;
            let ln = std::hint::black_box(x).ln();
            assert_eq!(ln.to_bits(), libm::log(x).to_bits(), "ln({x})");
        }
    }
}
