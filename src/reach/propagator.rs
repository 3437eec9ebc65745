//! Per-step matrices shared by every direction of a tube, and the rigorous support upper bound
//! (DESIGN.md §2) built from them.
//!
//! One step of the sampled reach set is exact: `R_{k+1} = Phi R_k ⊕ S`, where the input set of a
//! step satisfies `E(F B p, F B P B' F') ⊆ S ⊆ E(F B p, h W)` (constant controls inside;
//! Cauchy–Schwarz outside, `W` the one-step Gramian of `B P B'`).

use super::ReachProblem;
use crate::dynamics::discretize::discretize;
use crate::ellipsoid::minkowski::{weight_floor, WEIGHT_FLOOR};
use crate::error::Result;
use crate::linalg::{psd_sqrt, sqrt_quad_form, Mat, Vector};
use reachguard_kernels::batch::StepMatrices;
use reachguard_kernels::lanes::{Packing, SparseRows};
use reachguard_kernels::pattern::{Sandwich, SymmetricPattern};

/// Relative cut-off of singular values of `Phi'` when stepping a good curve backwards in time.
/// Only stiff modes (`e^{lambda h}` below rounding) fall under it; the good curve then simply
/// drops them, which changes which direction is tight but never the outer property.
const PINV_CUTOFF: f64 = 1e-13;

/// Entries of `Phi^{-T}` below this fraction of its largest are rounding residue of the
/// pseudo-inverse (a quadrotor's has 13 of size 1e-17 where `e^{-A' h}` has zeros) and are
/// skipped: they only tilt the good curve, which any direction may be.
const GOOD_CURVE_CUTOFF: f64 = 1e-14;

/// Matrices of one recursion step of length `h`, for one problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Propagator {
    /// Step length `h`.
    pub h: f64,
    /// `Phi = e^{A h}`.
    pub phi: Mat,
    /// `Phi'`.
    pub phi_t: Mat,
    /// `Phi'`, its structural zeros skipped (steps the rigorous bound's directions).
    pub phi_t_rows: SparseRows,
    /// Pseudo-inverse of `Phi'`: advances a good curve, `l_{k+1} = Phi^{-T} l_k`.
    pub phi_inv_t: Mat,
    /// Centre shift of one step, `sum_i F B_i p_i`.
    pub centre_shift: Vector,
    /// Outer input-set shapes of one step, `h W_i`, one per input channel.
    pub outer_parts: Vec<Mat>,
    /// Symmetric square root of `X0`.
    pub initial_factor: Mat,
    /// The step matrices in the lane kernels' form (sparse rows, the external shapes' pattern),
    /// with the weight floors of `outer_parts` and the inner input-set factors
    /// `(F B_i P_i B_i' F')^{1/2}`.
    pub kernel: StepMatrices,
}

impl Propagator {
    /// Discretises `problem` with step `h`.
    pub fn new(problem: &ReachProblem, h: f64) -> Result<Self> {
        let weights: Vec<Mat> =
            problem.inputs.iter().map(|c| &c.matrix * c.set.shape() * c.matrix.transpose()).collect();
        let step = discretize(&problem.a, &weights, h)?;
        let n = problem.state_dim();
        let mut centre_shift = Vector::zeros(n);
        let mut inner_factors = Vec::with_capacity(problem.inputs.len());
        for channel in &problem.inputs {
            let gamma = &step.phi_integral * &channel.matrix;
            centre_shift += &gamma * channel.set.center();
            inner_factors.push(psd_sqrt(&(&gamma * channel.set.shape() * gamma.transpose()))?);
        }
        let outer_parts: Vec<Mat> = step.gramians.iter().map(|w| w * h).collect();
        let outer_floors: Vec<Option<f64>> = outer_parts.iter().map(weight_floor).collect();
        let phi_t = step.phi.transpose();
        let phi_inv_t = pseudo_inverse(&phi_t)?;
        let packing = Packing::new(n);
        let phi_rows = SparseRows::new(&step.phi);
        let seeds: Vec<&Mat> = std::iter::once(problem.initial.shape()).chain(&outer_parts).collect();
        let pattern = SymmetricPattern::closure(&phi_rows, &seeds, &packing);
        let kernel = StepMatrices {
            sandwich: Sandwich::compile(&phi_rows, &pattern, &packing),
            outer_active: outer_parts.iter().map(|w| pattern.gather(w)).collect(),
            pattern,
            phi_rows,
            phi_inv_t_rows: SparseRows::with_cutoff(
                &phi_inv_t,
                GOOD_CURVE_CUTOFF * crate::linalg::max_abs(&phi_inv_t),
            ),
            outer_floors,
            weight_floor: WEIGHT_FLOOR,
            inner_rows: inner_factors.iter().map(SparseRows::new).collect(),
            inner_nonzero_rows: inner_factors.iter().map(|s| SparseRows::new(s).nonzero_rows()).collect(),
            inner_factors,
            packing,
        };
        Ok(Propagator {
            h,
            phi_t_rows: SparseRows::new(&phi_t),
            kernel,
            phi: step.phi,
            phi_t,
            phi_inv_t,
            centre_shift,
            outer_parts,
            initial_factor: psd_sqrt(problem.initial.shape())?,
        })
    }

    /// Advances a centre by one step: `Phi c + F sum_i B_i p_i`.
    pub fn step_centre(&self, c: &Vector) -> Vector {
        &self.phi * c + &self.centre_shift
    }

    /// Rigorous upper bound on `rho(l | R(k h)) - <l, c_k>` for any `l`: the support of the
    /// Minkowski sum of the per-step outer sets, `sqrt(l' Phi^k X0 Phi^k' l) +
    /// sum_{j<k} sum_i sqrt(l' Phi^j h W_i Phi^j' l)`. Cost `O(k n^2)` at most: per step one
    /// product with `Phi'` on its non-zeros and the `h W_i` on the external shapes' pattern
    /// (which holds their non-zeros), with no allocation, since the verifier calls it at every
    /// sample that the externals alone do not prove.
    pub fn half_width_upper_bound(&self, initial_shape: &Mat, l: &Vector, steps: usize) -> f64 {
        let pattern = &self.kernel.pattern;
        let mut v = l.as_slice().to_vec();
        let mut next = vec![0.0; v.len()];
        let mut sum = 0.0;
        for _ in 0..steps {
            sum += self
                .kernel
                .outer_active
                .iter()
                .map(|w| pattern.quad_form(w, &v).max(0.0).sqrt())
                .sum::<f64>();
            self.phi_t_rows.mul_slice(&mut next, &v);
            std::mem::swap(&mut v, &mut next);
        }
        sum + sqrt_quad_form(initial_shape, &Vector::from_vec(v))
    }
}

fn pseudo_inverse(m: &Mat) -> Result<Mat> {
    crate::linalg::pseudo_inverse(m, PINV_CUTOFF)
}
