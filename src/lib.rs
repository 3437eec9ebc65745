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
