//! Reach sets and tubes (DESIGN.md §2): the exact support function of the reach set, outer and
//! inner ellipsoidal tubes along good curves, and rigorous support upper bounds.
//!
//! Everything here works in the *deviation* coordinates of a [`LinearSystem`]; shifting by a
//! steady trajectory `x*(t)` into world coordinates is the caller's step (see
//! [`crate::dynamics::LinearizedModel`]).

pub mod directions;
pub mod grid;
pub mod parallel;
pub use reachguard_kernels::lanes;
pub mod projection;
pub mod propagator;
pub mod subspace_bound;
pub mod support;
pub mod tube;

pub use directions::default_directions;
pub use grid::TimeGrid;
pub use projection::{
    outer_outline_2d, outline_of_shapes, outline_rays, project_sample, ProjectedSample, Shape2,
};
pub use propagator::Propagator;
pub use subspace_bound::{AnchoredSums, SubspaceBound, SubspacePowers};
pub use support::{ExactSupport, SupportEstimate};
pub use tube::{
    compute_outer_tube, compute_outer_tube_reusing, compute_tube, compute_tubes, compute_tubes_reusing,
    InternalForm, PositionExternals, ReachTube, TubeJob,
};

use crate::dynamics::LinearSystem;
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::Mat;

/// One bounded input of the system: `matrix * u` with `u(t)` in `set` for all `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputChannel {
    /// `B` for the control, `G` for a disturbance (`n x m`).
    pub matrix: Mat,
    /// The set `E(p, P)` the input ranges over (`m`-dimensional).
    pub set: Ellipsoid,
}

/// A reachability problem: `x' = A x + sum_i B_i u_i`, `x(0)` in `initial`, `u_i` in their sets.
/// The control is channel 0; a disturbance, when present, is one more channel (DESIGN.md §1:
/// it enters exactly like a second input).
#[derive(Debug, Clone, PartialEq)]
pub struct ReachProblem {
    /// State matrix `A`.
    pub a: Mat,
    /// Initial set `E(x0, X0)`.
    pub initial: Ellipsoid,
    /// Bounded inputs: control first, then disturbance.
    pub inputs: Vec<InputChannel>,
}

impl ReachProblem {
    /// Builds the problem for `system` with control set `control` and optional disturbance set,
    /// checking every dimension.
    pub fn new(
        system: &LinearSystem,
        initial: Ellipsoid,
        control: Ellipsoid,
        disturbance: Option<Ellipsoid>,
    ) -> Result<Self> {
        system.validate()?;
        let n = system.state_dim();
        if initial.dim() != n {
            return Err(dim_error("initialSet", n, initial.dim()));
        }
        if control.dim() != system.b.ncols() {
            return Err(dim_error("controlSet", system.b.ncols(), control.dim()));
        }
        let mut inputs = vec![InputChannel { matrix: system.b.clone(), set: control }];
        match (&system.g, disturbance) {
            (Some(g), Some(v)) => {
                if v.dim() != g.ncols() {
                    return Err(dim_error("disturbance", g.ncols(), v.dim()));
                }
                inputs.push(InputChannel { matrix: g.clone(), set: v });
            }
            (None, Some(_)) => {
                return Err(Error::new(
                    ErrorCode::InvalidField,
                    "a disturbance set needs a disturbance matrix G",
                )
                .at("disturbance"))
            }
            (Some(_), None) => {
                return Err(Error::new(ErrorCode::InvalidField, "the matrix G needs a disturbance set")
                    .at("disturbance"))
            }
            (None, None) => {}
        }
        Ok(ReachProblem { a: system.a.clone(), initial, inputs })
    }

    /// State dimension `n`.
    pub fn state_dim(&self) -> usize {
        self.a.nrows()
    }
}

fn dim_error(field: &str, expected: usize, found: usize) -> Error {
    Error::new(
        ErrorCode::DimensionMismatch,
        format!("expected dimension {expected} for this model, got {found}"),
    )
    .at(field)
}
