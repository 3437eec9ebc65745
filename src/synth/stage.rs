//! One synthesis stage as a conic program. Part I (the yielding aircraft, the paper's Problem
//! "Part I") and Part II (the other aircraft) share one form in the stage aircraft's normalised
//! control coordinates (the original set is the unit ball, the new one `E(q, Q^2)`):
//!
//! `maximise  margin_weight * s + k * log det Q`
//! `subject to  E(q, Q^2) ⊆ B,  margin_i(q, Q) >= s >= 0  for every margin row i`,
//!
//! with `margin_i(q, Q) = offset_i - <linear_i, q> - bound_i(Q)` and `bound_i(Q) >= int |Q g_i|`
//! by the chosen method ([`super::blocks::add_support_bound`]). With one row this is the paper's
//! problem: Part I has `margin_weight = 1` (how far the other aircraft's nominal position is
//! from this reach set at `tau`); Part II has `margin_weight = 0` and no `s` (the largest set
//! keeping the separation). More rows (other sample times and directions) make the synthesis
//! tube-wide ([`super::two_stage`]).
//!
//! Variables in order: `q` (m), `Q` (m(m+1)/2, or `r`), `lambda`, per row the method's own
//! (`s_norm` or one `t_k` per step), `s` (Part I), `Z`, `t_i`. Blocks in order: `lambda >= 0`,
//! the containment LMI (PSD `2m+1`), per row the method's cones (PSD `m`, or one SOC of size
//! `m^2+1` per step), the margin rows (nonnegative), the log-det PSD block (`2m`) and `m`
//! exponential cones.

use serde::Serialize;

use super::blocks::{add_containment, add_log_det, add_support_bound, ShapeVariable};
use super::conic::{Affine, Cone, ConicProgram, SolveStatus};
use super::data::SupportData;
use crate::error::Result;
use crate::linalg::{sym_eigen, Mat, Vector};
use crate::scenario::SynthesisMethod;

/// One margin row: `offset - <support.linear, q> - bound(Q) >= s`.
#[derive(Debug, Clone)]
pub struct MarginRow {
    /// Everything that does not depend on the new set (m).
    pub offset: f64,
    /// The stage aircraft's support data along the row's direction and time (only `linear`,
    /// `abs_integral`, `step_roots` and `h` enter; `constant` is already in `offset`).
    pub support: SupportData,
    /// The sample index the row belongs to (for reports).
    pub sample: usize,
}

/// The data of one stage.
#[derive(Debug, Clone)]
pub struct StageProblem {
    /// Method bounding `int |Q g|`.
    pub method: SynthesisMethod,
    /// Weight of `log det Q`.
    pub k: f64,
    /// Weight of the least margin in the objective (1 in Part I, 0 in Part II).
    pub margin_weight: f64,
    /// The margin rows (at least one).
    pub rows: Vec<MarginRow>,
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
    /// The least `margin_i(q, Q)` at the returned point, each `bound_i(Q)` evaluated from `Q` by
    /// the method's own formula.
    pub margin: f64,
    /// Number of margin rows.
    pub rows: usize,
}

impl StageProblem {
    /// Dimension `m` of the control.
    pub fn dim(&self) -> usize {
        self.rows.first().map_or(0, |r| r.support.linear.len())
    }

    /// The conic program and the variables holding `q` and `Q`.
    pub fn program(&self) -> (ConicProgram, usize, ShapeVariable) {
        let m = self.dim();
        let mut program = ConicProgram::new();
        let q_first = program.add_variables(m);
        let shape = ShapeVariable::add(&mut program, self.method, m);
        add_containment(&mut program, q_first, &shape);
        let mut spectral = None;
        let margins: Vec<Affine> = self
            .rows
            .iter()
            .map(|row| {
                let bound = add_support_bound(&mut program, self.method, &shape, &row.support, &mut spectral);
                let linear = (0..m).fold(Affine::default(), |e, i| {
                    e.plus(&Affine::term(q_first + i, -row.support.linear[i]))
                });
                Affine::constant(row.offset).plus(&linear).plus(&bound.scaled(-1.0))
            })
            .collect();
        let mut objective = Affine::default();
        if self.margin_weight != 0.0 {
            let s = program.add_variables(1);
            program.add_block("s >= 0", Cone::Nonnegative, vec![Affine::term(s, 1.0)]);
            let rows = margins.into_iter().map(|e| e.plus(&Affine::term(s, -1.0))).collect();
            program.add_block("margin_i - s >= 0", Cone::Nonnegative, rows);
            objective = Affine::term(s, self.margin_weight);
        } else {
            program.add_block("margin_i >= 0", Cone::Nonnegative, margins);
        }
        let log_det = add_log_det(&mut program, &shape);
        program.minimise(&objective.plus(&log_det.scaled(self.k)).scaled(-1.0));
        (program, q_first, shape)
    }

    /// The method's bound of `int |Q g|` of `row` for a given `Q`, by formula.
    pub fn bound_at(&self, row: &MarginRow, shape_root: &Mat) -> f64 {
        match self.method {
            SynthesisMethod::ScaledInitialSet | SynthesisMethod::MatrixNorm => {
                spectral_norm(shape_root) * row.support.abs_integral
            }
            SynthesisMethod::ExactSupport => row.support.step_bound(shape_root),
        }
    }

    /// The least `margin_i(q, Q)`, by formula.
    pub fn margin_at(&self, q: &Vector, shape_root: &Mat) -> f64 {
        self.rows
            .iter()
            .map(|row| row.offset - row.support.linear.dot(q) - self.bound_at(row, shape_root))
            .fold(f64::INFINITY, f64::min)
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
        let shape_root = shape.value(&solution.x)?;
        Ok(self.outcome(solution.status, solution.iterations, q, shape_root))
    }

    /// When nothing the stage controls moves any margin (`l*` orthogonal to every input's
    /// influence, or a control set that is a point), the answer is known: keep the whole set if
    /// the margins are met, otherwise the stage is infeasible.
    ///
    /// And since `|q| <= 1` in the unit ball and every bound is `>= 0`, a row with
    /// `offset + |linear| < 0` cannot be met by any set: the stage is infeasible.
    fn decided_without_solver(&self) -> Option<StageOutcome> {
        let m = self.dim();
        if self.rows.iter().any(|row| row.offset + row.support.linear.norm() < 0.0) {
            return Some(self.outcome(SolveStatus::Infeasible, 0, Vector::zeros(m), Mat::zeros(m, m)));
        }
        let inert = self.rows.iter().all(|row| {
            row.support.linear.iter().all(|&c| c == 0.0)
                && row.support.abs_integral == 0.0
                && row.support.step_roots.iter().all(|r| r.iter().all(|&c| c == 0.0))
        });
        if !inert {
            return None;
        }
        let met = self.rows.iter().all(|row| row.offset >= 0.0);
        let status = if met { SolveStatus::Solved } else { SolveStatus::Infeasible };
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
            rows: self.rows.len(),
        }
    }
}

/// A stage's data and solution in the exchange format of the independent cross-check
/// (`python/tests/test_synthesis_crosscheck.py`); matrices as rows, step roots column-major.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct StageExport {
    /// `"partI"` or `"partII"`.
    pub stage: &'static str,
    /// Aircraft name.
    pub aircraft: String,
    /// Method.
    pub method: SynthesisMethod,
    /// Control dimension.
    pub m: usize,
    /// Weight of `log det Q`.
    pub k: f64,
    /// Weight of the least margin (`0`: no `s`, every margin `>= 0`).
    pub margin_weight: f64,
    /// The margin rows.
    pub margins: Vec<MarginExport>,
    /// The engine's solution.
    pub solution: ExportedSolution,
}

/// One margin row: `margin = offset - <linear, q> - bound(Q)`.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct MarginExport {
    /// Sample index.
    pub sample: usize,
    /// Offset.
    pub offset: f64,
    /// Linear term.
    pub linear: Vec<f64>,
    /// Rigorous `int |g|`.
    pub abs_integral: f64,
    /// Step.
    pub h: f64,
    /// `R_k` (cleaned `G_k^{1/2}`), each column-major `m x m`.
    pub step_roots: Vec<Vec<f64>>,
    /// Added to the exact-support bound (what the cleaning dropped).
    pub step_remainder: f64,
}

/// The engine's solution of an exported stage.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ExportedSolution {
    /// Status.
    pub status: SolveStatus,
    /// Objective.
    pub objective: f64,
    /// `q`.
    pub q: Vec<f64>,
    /// `Q`, rows.
    #[serde(rename = "Q")]
    pub shape_root: Vec<Vec<f64>>,
    /// `log det Q`.
    pub log_det: f64,
    /// The least margin.
    pub margin: f64,
    /// Iterations.
    pub iterations: u32,
}

impl StageProblem {
    /// The stage in the exchange format.
    pub fn export(&self, stage: &'static str, aircraft: &str, outcome: &StageOutcome) -> StageExport {
        let m = self.dim();
        let root = Mat::from_column_slice(m, m, &outcome.shape_root);
        StageExport {
            stage,
            aircraft: aircraft.to_string(),
            method: self.method,
            m,
            k: self.k,
            margin_weight: self.margin_weight,
            margins: self
                .rows
                .iter()
                .map(|row| MarginExport {
                    sample: row.sample,
                    offset: row.offset,
                    linear: row.support.linear.as_slice().to_vec(),
                    abs_integral: row.support.abs_integral,
                    h: row.support.h,
                    step_roots: row.support.step_roots.iter().map(|r| r.as_slice().to_vec()).collect(),
                    step_remainder: row.support.step_remainder,
                })
                .collect(),
            solution: ExportedSolution {
                status: outcome.status,
                objective: outcome.objective,
                q: outcome.q.clone(),
                shape_root: root.row_iter().map(|r| r.iter().copied().collect()).collect(),
                log_det: outcome.log_det,
                margin: outcome.margin,
                iterations: outcome.iterations,
            },
        }
    }
}

/// `|m|_2`, the square root of the largest eigenvalue of `m' m` (a full SVD would add its own
/// kilobytes to the wasm module for one number), computed on `m` scaled to entries of at most 1
/// so that `m' m` neither overflows nor underflows; the Frobenius norm, an upper bound, should
/// the eigen-decomposition fail or give a non-finite value.
fn spectral_norm(m: &Mat) -> f64 {
    let scale = m.amax();
    if scale == 0.0 || !scale.is_finite() {
        return m.norm();
    }
    let unit = m / scale;
    let largest = sym_eigen(&(unit.transpose() * &unit))
        .ok()
        .filter(|eig| eig.eigenvalues.iter().all(|e| e.is_finite()))
        .map(|eig| eig.eigenvalues.iter().copied().fold(0.0_f64, f64::max));
    match largest {
        Some(e) => e.sqrt() * scale,
        None => m.norm(),
    }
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
            step_remainder: 0.0,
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
        StageProblem {
            method,
            k: 1.0,
            margin_weight: 1.0,
            rows: vec![MarginRow { offset, support: support(3, 40), sample: 0 }],
        }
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
        let row = &mut s.rows[0];
        row.support.linear.fill(0.0);
        row.support.abs_integral = 0.0;
        for r in &mut row.support.step_roots {
            r.fill(0.0);
        }
        let kept = s.solve().unwrap();
        assert_eq!((kept.status, kept.iterations), (SolveStatus::Solved, 0));
        assert!(kept.log_det.abs() < 1e-12);
        s.rows[0].offset = -0.5;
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
