//! Tightness: along each good curve, the external and internal supports agree with the exact
//! support within 1e-3 of the set's half-width at the default step, and the gap shrinks at
//! least 3x when the step is halved (DESIGN.md §2: the gap is O(h^2)).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

#[test]
fn quadrotor_tubes_are_tight_and_converge() {
    common::tightness::check("quadrotor-pair");
}

#[test]
fn fixedwing_tubes_are_tight_and_converge() {
    common::tightness::check("fixedwing-pair");
}
