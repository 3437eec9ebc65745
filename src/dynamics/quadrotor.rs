//! Quadrotor linearised about hover with yaw fixed at zero (paper §4.A, after Wolff et al.).
//!
//! States `(x, y, z, vx, vy, vz, phi, theta, p, q)`, inputs `(F, u1, u2)`: total thrust (N) and
//! roll and pitch torques (N m). Linearising `v' = -g e3 + (F/m) R e3`, `Omega' = J^{-1} u` about
//! hover (`F* = m g`, all angles and rates zero) gives `vx' = g theta`, `vy' = -g phi`,
//! `vz' = (F - m g)/m`, `p' = u1/Jxx`, `q' = u2/Jyy`: the paper's `A` and `B`.
//!
//! Default parameters are those of the AscTec Hummingbird in the UPenn `rotorpy` simulator
//! (`rotorpy/vehicles/hummingbird_params.py`): mass 0.500 kg, `Jxx = 3.65e-3`, `Jyy = 3.68e-3`
//! kg m^2. Gravity is 9.81 m/s^2.

use super::LinearizedModel;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{Mat, Vector};

/// Standard gravity used by the models (m/s^2).
pub const GRAVITY: f64 = 9.81;

/// Physical parameters of the quadrotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorParams {
    /// Mass (kg).
    pub mass: f64,
    /// Roll moment of inertia `Jxx` (kg m^2).
    pub jxx: f64,
    /// Pitch moment of inertia `Jyy` (kg m^2).
    pub jyy: f64,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        QuadrotorParams { mass: 0.5, jxx: 3.65e-3, jyy: 3.68e-3 }
    }
}

/// Names of the ten states.
pub const STATE_NAMES: [&str; 10] = ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "p", "q"];
/// Names of the three inputs.
pub const INPUT_NAMES: [&str; 3] = ["F", "u1", "u2"];

/// The range of the mass (kg) and the inertias (kg m^2): `B` holds their reciprocals, which
/// must stay within the model entries' bound (1e9), and the trim thrust `m g`.
pub const PARAMETER_RANGE: (f64, f64) = (1e-9, 1e6);

/// The hover linearisation; fails with `out_of_range` for a mass or inertia outside
/// [`PARAMETER_RANGE`] (a subnormal inertia made `B` infinite, reported at `B`).
pub fn hover_model(params: &QuadrotorParams) -> Result<LinearizedModel> {
    let (low, high) = PARAMETER_RANGE;
    for (name, value) in [("mass", params.mass), ("jxx", params.jxx), ("jyy", params.jyy)] {
        if !(value.is_finite() && (low..=high).contains(&value)) {
            let message = format!("{name} must be in [{low:e}, {high:e}], got {value}");
            return Err(Error::new(ErrorCode::OutOfRange, message).at(name));
        }
    }
    let mut a = Mat::zeros(10, 10);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0; // position' = velocity
    }
    a[(3, 7)] = GRAVITY; // vx' = g theta
    a[(4, 6)] = -GRAVITY; // vy' = -g phi
    a[(6, 8)] = 1.0; // phi' = p
    a[(7, 9)] = 1.0; // theta' = q
    let mut b = Mat::zeros(10, 3);
    b[(5, 0)] = 1.0 / params.mass;
    b[(8, 1)] = 1.0 / params.jxx;
    b[(9, 2)] = 1.0 / params.jyy;
    Ok(LinearizedModel {
        a,
        b,
        g: None,
        trim_state: Vector::zeros(10),
        trim_rate: Vector::zeros(10),
        trim_input: Vector::from_vec(vec![params.mass * GRAVITY, 0.0, 0.0]),
        state_names: STATE_NAMES.iter().map(|s| s.to_string()).collect(),
        input_names: INPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        position_axes: vec![0, 1, 2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_model_matches_the_paper_structure() {
        let m = hover_model(&QuadrotorParams::default()).unwrap();
        assert_eq!(m.state_dim(), 10);
        assert_eq!(m.input_dim(), 3);
        // A is nilpotent: a chain of integrators.
        let a4 = m.a.pow(5);
        assert!(a4.iter().all(|v| *v == 0.0));
        assert!((m.trim_input[0] - 0.5 * GRAVITY).abs() < 1e-12);
    }

    #[test]
    fn non_positive_mass_is_rejected() {
        let err = hover_model(&QuadrotorParams { mass: 0.0, ..Default::default() }).unwrap_err();
        assert_eq!(err.code, ErrorCode::OutOfRange);
        assert_eq!(err.path, "mass");
    }
}
