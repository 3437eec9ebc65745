//! The inner loops of reachguard's tube recursions (DESIGN.md §2), run on [`lanes::LANES`] good
//! curves at once: the lane kernels ([`lanes`]), the external shapes' structural non-zeros and
//! `Phi X Phi'` on them ([`pattern`]), and one batch's external and internal recursions
//! ([`batch`]). reachguard's `reach::tube` splits a tube into batches, runs them
//! (on several threads natively) and owns everything else: checks, errors, accessors.
//!
//! The crate exists for one reason: the npm package's wasm is size-optimised (`opt-level = "s"`),
//! which leaves these loops unvectorised (the quadrotor tubes took 60 ms in Node instead of
//! 25 ms); as a crate of its own it is compiled for speed in every profile.

pub mod batch;
pub mod lanes;
pub mod pattern;

/// Dense matrices (column-major), as in reachguard.
pub type Mat = nalgebra::DMatrix<f64>;
/// Dense vectors, as in reachguard.
pub type Vector = nalgebra::DVector<f64>;
