//! One synthesis stage as a conic program. Part I (the yielding aircraft, paper Problem "Part I")
//! and Part II (the other aircraft) share one form in the stage aircraft's normalised control
//! coordinates:
//!
//! `maximise  margin_weight * margin(q, Q) + k * log det Q`
//! `subject to  E(q, Q^2) ⊆ B,  margin(q, Q) >= 0`,
//!
//! with `margin(q, Q) = offset - <linear, q> - bound(Q)` and `bound(Q) >= int |Q g|` by the
//! chosen method ([`super::blocks::add_support_bound`]). Part I has `margin_weight = 1` (the
//! distance of the other aircraft's nominal position from this reach set); Part II has
//! `margin_weight = 0`, `k = 1` (largest set keeping the separation).
//!
//! Cone layout, in order: `q, Q, lambda, [s | t_k], Z, t_i` are the variables; blocks are
//! `lambda >= 0`, the containment LMI (PSD `2m+1`), the method's cones (PSD `m`, or `steps`
//! SOCs of size `m^2+1`), `margin >= 0`, the log-det PSD block (`2m`) and `m` exponential cones.

use serde::Serialize;

use super::blocks::{add_containment, add_log_det, add_support_bound, ShapeVariable};
use super::conic::{Affine, Cone, ConicProgram, SolveStatus};
use super::data::SupportData;
use crate::error::Result;
use crate::linalg::{sym_eigen, Mat, Vector};
use crate::scenario::SynthesisMethod;

/// The data of one stage.
#[derive(Debug, Clone)]
pub struct StageProblem {
    /// Method bounding `int |Q g|`.
    pub method: SynthesisMethod,
    /// Weight of `log det Q`.
    pub k: f64,
    /// Weight of the margin in the objective (1 in Part I, 0 in Part II).
    pub margin_weight: f64,
    /// `margin(q, Q) = offset - <support.linear, q> - bound(Q)`.
    pub offset: f64,
    /// The support data of the stage aircraft along its direction (only `linear`,
    /// `abs_integral`, `step_roots` and `h` enter; `constant` is already in `offset`).
    pub support: SupportData,
}

/// What a stage returned.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct StageOutcome {
    /// Solver status.
    pub status: SolveStatus,
    /// Interior-point iterations (0 when decided without the solver).
    pub iterations: u32,
    /// `margin_weight * margin + k * log det Q` at the solution (NaN when not solved).
    pub objective: f64,
    /// New centre `q` (normalised coordinates).
    pub q: Vec<f64>,
    /// New shape `Q`, column-major `m x m` (normalised coordinates).
    pub shape_root: Vec<f64>,
    /// `log det Q`, from the eigenvalues of the returned `Q`.
    pub log_det: f64,
    /// `margin(q, Q)` at the returned point, with `bound(Q)` evaluated from `Q` by the method's
    /// own formula.
    pub margin: f64,
}

impl StageProblem {
    /// Dimension `m` of the control.
    pub fn dim(&self) -> usize {
        self.support.linear.len()
    }

    /// The conic program and the variables holding `q` and `Q`.
    pub fn program(&self) -> (ConicProgram, usize, ShapeVariable) {
        let m = self.dim();
        let mut program = ConicProgram::new();
        let q_first = program.add_variables(m);
        let shape = ShapeVariable::add(&mut program, self.method, m);
        add_containment(&mut program, q_first, &shape);
        let bound = add_support_bound(&mut program, self.method, &shape, &self.support);
        let linear = (0..m)
            .fold(Affine::default(), |e, i| e.plus(&Affine::term(q_first + i, -self.support.linear[i])));
        let margin = Affine::constant(self.offset).plus(&linear).plus(&bound.scaled(-1.0));
        program.add_block("margin >= 0", Cone::Nonnegative, vec![margin.clone()]);
        let log_det = add_log_det(&mut program, &shape);
        let objective = margin.scaled(self.margin_weight).plus(&log_det.scaled(self.k));
        program.minimise(&objective.scaled(-1.0));
        (program, q_first, shape)
    }

    /// The method's bound of `int |Q g|` for a given `Q` (column-major), by formula.
    pub fn bound_at(&self, shape_root: &Mat) -> f64 {
        match self.method {
            SynthesisMethod::ScaledInitialSet | SynthesisMethod::MatrixNorm => {
                spectral_norm(shape_root) * self.support.abs_integral
            }
            SynthesisMethod::ExactSupport => self.support.step_bound(shape_root),
        }
    }

    /// `margin(q, Q)` by formula.
    pub fn margin_at(&self, q: &Vector, shape_root: &Mat) -> f64 {
        self.offset - self.support.linear.dot(q) - self.bound_at(shape_root)
    }

    /// Solves the stage.
    pub fn solve(&self) -> Result<StageOutcome> {
        let m = self.dim();
        if let Some(outcome) = self.decided_without_solver() {
            return Ok(outcome);
        }
        let (program, q_first, shape) = self.program();
        let solution = program.solve()?;
        let q = Vector::from_column_slice(&solution.x[q_first..q_first + m]);
        let shape_root = Mat::from_column_slice(m, m, &shape.value(&solution.x));
        Ok(self.outcome(solution.status, solution.iterations, q, shape_root))
    }

    /// When nothing the stage controls moves the margin (`l*` orthogonal to every input's
    /// influence, or a control set that is a point), the answer is known: keep the whole set if
    /// the margin is met, otherwise the stage is infeasible.
    fn decided_without_solver(&self) -> Option<StageOutcome> {
        let inert = self.support.linear.iter().all(|&c| c == 0.0)
            && self.support.abs_integral == 0.0
            && self.support.step_roots.iter().all(|r| r.iter().all(|&c| c == 0.0));
        if !inert {
            return None;
        }
        let m = self.dim();
        let status = if self.offset >= 0.0 { SolveStatus::Solved } else { SolveStatus::Infeasible };
        Some(self.outcome(status, 0, Vector::zeros(m), Mat::identity(m, m)))
    }

    fn outcome(&self, status: SolveStatus, iterations: u32, q: Vector, shape_root: Mat) -> StageOutcome {
        let log_det = sym_eigen(&shape_root)
            .map_or(f64::NAN, |e| e.eigenvalues.iter().map(|&x| x.max(0.0).ln()).sum::<f64>());
        let margin = self.margin_at(&q, &shape_root);
        let objective =
            if status.is_solved() { self.margin_weight * margin + self.k * log_det } else { f64::NAN };
        StageOutcome {
            status,
            iterations,
            objective,
            q: q.as_slice().to_vec(),
            shape_root: shape_root.as_slice().to_vec(),
            log_det,
            margin,
        }
    }
}

fn spectral_norm(m: &Mat) -> f64 {
    // The singular values bound the norm of any matrix, symmetric or not.
    m.singular_values().iter().fold(0.0, |acc: f64, &e| acc.max(e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn support(m: usize, steps: usize) -> SupportData {
        // Rank-one roots g_k g_k' / |g_k| whose direction turns from step to step, as when l*
        // sees different inputs over time; then int |g| = sum sqrt(h) |g_k| exactly.
        let h = 0.025;
        let step_roots = (0..steps)
            .map(|k| {
                let angle = k as f64 / steps as f64 * std::f64::consts::PI;
                let g = Vector::from_fn(m, |i, _| match i {
                    0 => angle.cos(),
                    1 => angle.sin(),
                    _ => 0.3,
                });
                &g * g.transpose() / g.norm()
            })
            .collect();
        let mut data = SupportData {
            constant: 0.0,
            linear: Vector::from_fn(m, |i, _| 0.2 * (i as f64 + 1.0)),
            abs_integral: 0.0,
            step_roots,
            h,
        };
        // Scale so that int |g| = 1.
        let at_identity = data.step_bound(&Mat::identity(m, m));
        for r in &mut data.step_roots {
            *r /= at_identity;
        }
        data.abs_integral = 1.0;
        data
    }

    fn stage(method: SynthesisMethod, offset: f64) -> StageProblem {
        StageProblem { method, k: 1.0, margin_weight: 1.0, offset, support: support(3, 40) }
    }

    #[test]
    fn every_method_meets_its_margin_and_containment() {
        for method in
            [SynthesisMethod::ScaledInitialSet, SynthesisMethod::MatrixNorm, SynthesisMethod::ExactSupport]
        {
            let s = stage(method, 0.5);
            let out = s.solve().unwrap();
            assert_eq!(out.status, SolveStatus::Solved, "{method:?}");
            assert!(out.margin >= -1e-7, "{method:?}: margin {}", out.margin);
            // Containment by an independent test: |q| + |Q|_2 <= 1 is sufficient for
            // E(q, Q^2) in the unit ball and necessary when q is an eigenvector direction; check
            // the exact criterion by sampling the boundary.
            let q = Vector::from_column_slice(&out.q);
            let root = Mat::from_column_slice(3, 3, &out.shape_root);
            let worst = crate::ellipsoid::Ellipsoid::new(q.clone(), &root * &root).unwrap();
            let unit = crate::ellipsoid::Ellipsoid::ball(Vector::zeros(3), 1.0).unwrap();
            assert!(unit.contains_ellipsoid(&worst, 1e-7).unwrap(), "{method:?}");
            // The objective is the formula at the returned point.
            assert!((out.objective - (out.margin + out.log_det)).abs() < 1e-9);
        }
    }

    #[test]
    fn exact_support_is_at_least_as_good_as_matrix_norm() {
        let exact = stage(SynthesisMethod::ExactSupport, 0.5).solve().unwrap();
        let norm = stage(SynthesisMethod::MatrixNorm, 0.5).solve().unwrap();
        let scaled = stage(SynthesisMethod::ScaledInitialSet, 0.5).solve().unwrap();
        assert!(exact.objective >= norm.objective - 1e-7, "{} vs {}", exact.objective, norm.objective);
        assert!(norm.objective >= scaled.objective - 1e-7, "{} vs {}", norm.objective, scaled.objective);
    }

    #[test]
    fn an_unreachable_margin_is_infeasible() {
        // Even the centre pushed to the unit sphere along `linear` cannot make up -10.
        let out = stage(SynthesisMethod::ExactSupport, -10.0).solve().unwrap();
        assert!(out.status.is_infeasible(), "{:?}", out.status);
        assert!(out.objective.is_nan());
    }

    #[test]
    fn an_inert_stage_is_decided_without_the_solver() {
        let mut s = stage(SynthesisMethod::ExactSupport, 0.5);
        s.support.linear.fill(0.0);
        s.support.abs_integral = 0.0;
        for r in &mut s.support.step_roots {
            r.fill(0.0);
        }
        let kept = s.solve().unwrap();
        assert_eq!((kept.status, kept.iterations), (SolveStatus::Solved, 0));
        assert!(kept.log_det.abs() < 1e-12);
        s.offset = -0.5;
        assert_eq!(s.solve().unwrap().status, SolveStatus::Infeasible);
    }

    #[test]
    fn part_two_maximises_the_volume_only() {
        let mut s = stage(SynthesisMethod::ExactSupport, 3.0);
        s.margin_weight = 0.0;
        let out = s.solve().unwrap();
        // With a loose margin the whole unit ball is kept.
        assert_eq!(out.status, SolveStatus::Solved);
        assert!(out.log_det > -1e-6, "{}", out.log_det);
    }
}
