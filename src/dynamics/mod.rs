//! Dynamics: linear time-invariant systems, their exact sampled-data discretisation, and the
//! aircraft models (paper §4) linearised about a trim that moves along a steady trajectory.

pub mod discretize;
pub mod fixedwing;
pub mod lti;
mod math;
pub mod quadrotor;

pub use lti::LinearSystem;

use crate::linalg::{Mat, Vector};

/// A model linearised about a trim: `d/dt (x - x*(t)) = A (x - x*(t)) + B (u - u*)`, with the
/// steady trajectory `x*(t) = trim_state + t * trim_rate` in world coordinates.
///
/// Reach sets are computed for the deviation and shifted by `x*(t)`, so results are in world
/// coordinates (paper §2, last part). A plain LTI model has `x* = 0` and `u* = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearizedModel {
    /// State matrix `A` (`n x n`).
    pub a: Mat,
    /// Input matrix `B` (`n x m`).
    pub b: Mat,
    /// Disturbance matrix `G` (`n x q`), if the model has a disturbance input.
    pub g: Option<Mat>,
    /// Trim state at `t = 0`, `x*(0)`, in world coordinates.
    pub trim_state: Vector,
    /// Constant rate of the steady trajectory, `dx*/dt` (zero for hover).
    pub trim_rate: Vector,
    /// Trim input `u*`; control sets are given in absolute units and shifted by it.
    pub trim_input: Vector,
    /// Names of the states, in order (for output and plotting).
    pub state_names: Vec<String>,
    /// Names of the inputs, in order.
    pub input_names: Vec<String>,
    /// Indices of the position coordinates among the states (separation is measured there).
    pub position_axes: Vec<usize>,
}

impl LinearizedModel {
    /// Number of states `n`.
    pub fn state_dim(&self) -> usize {
        self.a.nrows()
    }

    /// Number of control inputs `m`.
    pub fn input_dim(&self) -> usize {
        self.b.ncols()
    }

    /// The steady trajectory `x*(t)`.
    pub fn trim_at(&self, t: f64) -> Vector {
        &self.trim_state + &self.trim_rate * t
    }

    /// The state-space vector of a position-space direction (zero off the position axes).
    pub fn embed_position(&self, l_pos: &[f64]) -> Vector {
        let mut l = Vector::zeros(self.state_dim());
        for (&axis, &v) in self.position_axes.iter().zip(l_pos) {
            l[axis] = v;
        }
        l
    }

    /// The position coordinates of a state.
    pub fn position_of(&self, x: &Vector) -> Vector {
        Vector::from_iterator(self.position_axes.len(), self.position_axes.iter().map(|&i| x[i]))
    }

    /// The linear system of the deviation dynamics.
    pub fn system(&self) -> LinearSystem {
        LinearSystem { a: self.a.clone(), b: self.b.clone(), g: self.g.clone() }
    }
}

/// Names `x1..xn`, used for custom models.
pub fn numbered_names(prefix: &str, count: usize) -> Vec<String> {
    (1..=count).map(|i| format!("{prefix}{i}")).collect()
}
