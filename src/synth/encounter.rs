//! The encounter the synthesis plans for: which aircraft yields (the paper's B), the closest
//! time `tau` and the separating direction `l*` (DESIGN.md §3: from the nominal centre
//! trajectories, position coordinates only; both can be set in the scenario).

use serde::Serialize;

use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{unit, Vector};
use crate::reach::ReachTube;
use crate::scenario::PreparedScenario;

/// Who yields, when, and along which direction.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Encounter {
    /// Index of the yielding aircraft (Part I, the paper's B).
    pub yielding: usize,
    /// Index of the other aircraft (Part II, the paper's A).
    pub other: usize,
    /// Sample index of `tau`.
    pub sample: usize,
    /// `tau` (s), on the sample grid.
    pub tau: f64,
    /// `l*`: unit, position space, from the yielding aircraft towards the other.
    pub l_star: Vec<f64>,
    /// Distance of the nominal positions at `tau` (m).
    pub centre_distance: f64,
    /// Whether `tau` and `l*` were given in the scenario (`[tau, lStar]`).
    pub given: [bool; 2],
}

/// The nominal world position of aircraft `i` at sample `k`.
pub fn nominal_position(prepared: &PreparedScenario, tubes: &[ReachTube], i: usize, k: usize) -> Vector {
    let model = &prepared.aircraft[i].model;
    model.position_of(&(&tubes[i].centers[k] + model.trim_at(prepared.grid.time(k))))
}

/// The error of a scenario the two-stage synthesis cannot plan for: it needs exactly two
/// aircraft.
pub fn check_two_aircraft(prepared: &PreparedScenario) -> Result<()> {
    if prepared.aircraft.len() != 2 {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!(
                "the two-stage synthesis needs exactly two aircraft, the scenario has {}",
                prepared.aircraft.len()
            ),
        )
        .at("aircraft"));
    }
    Ok(())
}

/// Finds the encounter of a two-aircraft scenario from its initial tubes.
pub fn find_encounter(prepared: &PreparedScenario, tubes: &[ReachTube]) -> Result<Encounter> {
    check_two_aircraft(prepared)?;
    let options = &prepared.scenario.synthesis;
    let yielding = match &options.yielding {
        Some(name) => prepared.aircraft.iter().position(|a| &a.name == name).unwrap_or(1),
        None => 1,
    };
    let other = 1 - yielding;
    let dims = [0, 1].map(|i| prepared.aircraft[i].model.position_axes.len());
    if dims[0] != dims[1] || dims[0] == 0 {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("the aircraft must share a position space, they have {} and {} axes", dims[0], dims[1]),
        )
        .at("aircraft"));
    }
    let offset = |k: usize| {
        nominal_position(prepared, tubes, other, k) - nominal_position(prepared, tubes, yielding, k)
    };
    let sample = match options.tau {
        Some(tau) => prepared.grid.nearest_sample(tau),
        None => (0..=prepared.grid.samples)
            .min_by(|&a, &b| offset(a).norm().total_cmp(&offset(b).norm()))
            .unwrap_or(0),
    };
    let at_tau = offset(sample);
    let l_star = match &options.l_star {
        Some(l) => unit(&Vector::from_column_slice(l)).ok_or_else(|| {
            Error::new(ErrorCode::OutOfRange, "lStar must be non-zero").at("synthesis.lStar")
        })?,
        None if at_tau.norm() > 0.0 => at_tau.normalize(),
        // Coinciding nominal positions leave no preferred side: take the first axis.
        None => Vector::from_fn(dims[0], |i, _| if i == 0 { 1.0 } else { 0.0 }),
    };
    Ok(Encounter {
        yielding,
        other,
        sample,
        tau: prepared.grid.time(sample),
        l_star: l_star.as_slice().to_vec(),
        centre_distance: at_tau.norm(),
        given: [options.tau.is_some(), options.l_star.is_some()],
    })
}
