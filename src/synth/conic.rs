//! A small builder for conic programs in Clarabel's standard form
//!
//! `minimise c'x  subject to  b - A x = s,  s in K = K_1 x ... x K_p`,
//!
//! written block by block: each block is a cone with a name and one affine expression of the
//! variables per row, `s_i = e_i(x)`. The synthesis programs (Part I, Part II) are assembled from
//! these blocks by [`super::blocks`]; their layout is printed by [`ConicProgram::layout`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus as ClarabelStatus, SupportedConeT,
};
use serde::Serialize;

use crate::error::{Error, ErrorCode, Result};
use crate::linalg::stable_order;

/// Iteration limit of every conic solve (a resource limit: the programs here converge in
/// 10–40 iterations).
pub const MAX_SOLVER_ITERATIONS: u32 = 200;
/// Clarabel's gap and feasibility tolerances (its defaults).
const TOLERANCE: f64 = 1e-8;

/// An affine expression `constant + sum_i coefficient_i * x[variable_i]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Affine {
    /// The constant term.
    pub constant: f64,
    /// `(variable, coefficient)` pairs; a variable may appear more than once (they add).
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    /// The constant `c`.
    pub fn constant(c: f64) -> Self {
        Affine { constant: c, terms: Vec::new() }
    }

    /// `coefficient * x[variable]`.
    pub fn term(variable: usize, coefficient: f64) -> Self {
        Affine { constant: 0.0, terms: vec![(variable, coefficient)] }
    }

    /// `self + other`.
    pub fn plus(mut self, other: &Affine) -> Self {
        self.constant += other.constant;
        self.terms.extend_from_slice(&other.terms);
        self
    }

    /// `factor * self`.
    pub fn scaled(mut self, factor: f64) -> Self {
        self.constant *= factor;
        for t in &mut self.terms {
            t.1 *= factor;
        }
        self
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.terms.iter().map(|&(v, c)| c * x[v]).sum::<f64>()
    }

    /// Whether no variable has a non-zero coefficient.
    pub fn is_constant(&self) -> bool {
        self.terms.iter().all(|&(_, c)| c == 0.0)
    }
}

/// The cones a block can lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// `s = 0`.
    Zero,
    /// `s >= 0`.
    Nonnegative,
    /// `s_0 >= |s_1..|`.
    SecondOrder,
    /// `(x, y, z)` with `y e^{x/y} <= z`, `y > 0` (three rows).
    Exponential,
    /// Symmetric `n x n` matrices `⪰ 0`, rows the upper triangle column by column with the
    /// off-diagonal entries scaled by `sqrt(2)`.
    PsdTriangle(usize),
}

#[derive(Debug, Clone)]
struct Block {
    name: &'static str,
    cone: Cone,
    rows: Vec<Affine>,
}

/// A conic program under construction.
#[derive(Debug, Clone, Default)]
pub struct ConicProgram {
    variable_count: usize,
    objective: Vec<(usize, f64)>,
    blocks: Vec<Block>,
}

/// Outcome of a conic solve, as data (never an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// Solved to full accuracy.
    Solved,
    /// Solved to reduced accuracy.
    AlmostSolved,
    /// The constraints cannot be met (with a certificate from the solver, or decided before
    /// solving when a constraint holds no variable).
    Infeasible,
    /// Infeasible to reduced accuracy.
    AlmostInfeasible,
    /// The objective is unbounded (cannot happen for a well-posed synthesis program).
    Unbounded,
    /// The iteration limit [`MAX_SOLVER_ITERATIONS`] was reached.
    MaxIterations,
    /// The solver stopped on a numerical problem or made no progress.
    NumericalIssue,
    /// The stage was not attempted (an earlier stage failed).
    NotRun,
}

impl SolveStatus {
    /// Whether the solution can be used.
    pub fn is_solved(self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::AlmostSolved)
    }

    /// Whether the solver proved (or nearly proved) infeasibility.
    pub fn is_infeasible(self) -> bool {
        matches!(self, SolveStatus::Infeasible | SolveStatus::AlmostInfeasible)
    }

    fn from_clarabel(status: ClarabelStatus) -> Self {
        match status {
            ClarabelStatus::Solved => SolveStatus::Solved,
            ClarabelStatus::AlmostSolved => SolveStatus::AlmostSolved,
            ClarabelStatus::PrimalInfeasible => SolveStatus::Infeasible,
            ClarabelStatus::AlmostPrimalInfeasible => SolveStatus::AlmostInfeasible,
            ClarabelStatus::DualInfeasible | ClarabelStatus::AlmostDualInfeasible => SolveStatus::Unbounded,
            ClarabelStatus::MaxIterations | ClarabelStatus::MaxTime => SolveStatus::MaxIterations,
            _ => SolveStatus::NumericalIssue,
        }
    }
}

/// The solver's answer.
#[derive(Debug, Clone)]
pub struct ConicSolution {
    /// Status.
    pub status: SolveStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// `c'x` at the returned point.
    pub objective: f64,
    /// The primal point.
    pub x: Vec<f64>,
}

impl ConicProgram {
    /// An empty program.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `count` variables and returns the index of the first.
    pub fn add_variables(&mut self, count: usize) -> usize {
        let first = self.variable_count;
        self.variable_count += count;
        first
    }

    /// Number of variables.
    pub fn variable_count(&self) -> usize {
        self.variable_count
    }

    /// Adds `expression` to the objective to be minimised (its constant is dropped).
    pub fn minimise(&mut self, expression: &Affine) {
        self.objective.extend_from_slice(&expression.terms);
    }

    /// Adds a block of rows that must lie in `cone`.
    pub fn add_block(&mut self, name: &'static str, cone: Cone, rows: Vec<Affine>) {
        self.blocks.push(Block { name, cone, rows });
    }

    /// Adds the constraint that the symmetric `n x n` matrix with upper-triangle entries
    /// `entry(i, j)` (`i <= j`) is positive semidefinite.
    pub fn add_psd(&mut self, name: &'static str, n: usize, entry: impl Fn(usize, usize) -> Affine) {
        let mut rows = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            for i in 0..=j {
                let e = entry(i, j);
                rows.push(if i == j { e } else { e.scaled(std::f64::consts::SQRT_2) });
            }
        }
        self.add_block(name, Cone::PsdTriangle(n), rows);
    }

    /// The blocks in order: `(name, cone, rows)`.
    pub fn layout(&self) -> Vec<(&'static str, Cone, usize)> {
        self.blocks.iter().map(|b| (b.name, b.cone, b.rows.len())).collect()
    }

    /// Solves with Clarabel, trying the `SOLVE_LADDER` in order until one answer is solved or
    /// infeasible, and returning the best of those tried.
    pub fn solve(&self) -> Result<ConicSolution> {
        let mut best: Option<ConicSolution> = None;
        for &options in SOLVE_LADDER {
            let answer = self.solve_with(options)?;
            if answer.status == SolveStatus::Solved || answer.status.is_infeasible() {
                return Ok(answer);
            }
            if best.as_ref().is_none_or(|b| rank(answer.status) < rank(b.status)) {
                best = Some(answer);
            }
        }
        best.ok_or_else(|| Error::new(ErrorCode::Numerical, "no conic solve was run"))
    }

    fn solve_with(&self, options: SolveOptions) -> Result<ConicSolution> {
        let n = self.variable_count;
        let mut q = vec![0.0; n];
        for &(v, c) in &self.objective {
            q[v] += c;
        }
        let (a, b) = self.constraint_matrix();
        let cones: Vec<SupportedConeT<f64>> = self.blocks.iter().map(clarabel_cone).collect();
        let p = CscMatrix::zeros((n, n));
        let settings = DefaultSettings {
            verbose: false,
            max_iter: MAX_SOLVER_ITERATIONS,
            tol_gap_abs: TOLERANCE,
            tol_gap_rel: TOLERANCE,
            tol_feas: TOLERANCE,
            equilibrate_enable: options.equilibrate,
            iterative_refinement_enable: options.refine,
            // The PSD blocks are small (at most 2m + 1); splitting them buys nothing and its
            // completion step cost accuracy in tests.
            chordal_decomposition_enable: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| {
            Error::new(ErrorCode::Numerical, format!("the conic program is malformed: {e:?}"))
        })?;
        solver.solve();
        let solution = &solver.solution;
        Ok(ConicSolution {
            status: SolveStatus::from_clarabel(solution.status),
            iterations: solution.iterations,
            objective: solution.obj_val,
            x: solution.x.clone(),
        })
    }

    /// `A` (compressed columns) and `b` of `b - A x = s`.
    fn constraint_matrix(&self) -> (CscMatrix<f64>, Vec<f64>) {
        let mut b = Vec::new();
        let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); self.variable_count];
        for row in self.blocks.iter().flat_map(|block| &block.rows) {
            let r = b.len();
            b.push(row.constant);
            for &(v, c) in &row.terms {
                columns[v].push((r, -c));
            }
        }
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for column in columns {
            let rows: Vec<f64> = column.iter().map(|&(r, _)| r as f64).collect();
            let sorted = stable_order(&rows, false).into_iter().map(|i| column[i]).collect();
            for (r, c) in merge_duplicates(sorted) {
                rowval.push(r);
                nzval.push(c);
            }
            colptr.push(rowval.len());
        }
        (CscMatrix::new(b.len(), self.variable_count, colptr, rowval, nzval), b)
    }
}

/// How one Clarabel run is set up.
#[derive(Debug, Clone, Copy)]
struct SolveOptions {
    /// Row and column scaling of the data.
    equilibrate: bool,
    /// Iterative refinement of every KKT solve.
    refine: bool,
}

/// The runs [`ConicProgram::solve`] tries, in order.
///
/// First without iterative refinement: on the synthesis programs it takes about half of
/// Clarabel's time (a quadrotor Part II: 3.5 against 7.2 ms, 19 against 20 iterations), and a
/// status of solved or infeasible is still Clarabel's check of the unregularised residuals, so
/// it can be trusted as is. Where that run ends otherwise, Clarabel's defaults (refinement on).
/// Then without equilibration: it helps some of the synthesis programs and stalls others (seen
/// on both scenarios, with Clarabel's Python build on real LAPACK as well).
const SOLVE_LADDER: &[SolveOptions] = &[
    SolveOptions { equilibrate: true, refine: false },
    SolveOptions { equilibrate: true, refine: true },
    SolveOptions { equilibrate: false, refine: true },
];

/// Preference between two answers: lower is better.
fn rank(status: SolveStatus) -> u8 {
    match status {
        SolveStatus::Solved => 0,
        SolveStatus::Infeasible => 1,
        SolveStatus::AlmostSolved => 2,
        SolveStatus::AlmostInfeasible => 3,
        _ => 4,
    }
}

/// Sums the entries of a row-sorted column that share a row, dropping exact zeros.
fn merge_duplicates(column: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    let mut merged: Vec<(usize, f64)> = Vec::with_capacity(column.len());
    for (r, c) in column {
        match merged.last_mut() {
            Some(last) if last.0 == r => last.1 += c,
            _ => merged.push((r, c)),
        }
    }
    merged.retain(|&(_, c)| c != 0.0);
    merged
}

fn clarabel_cone(block: &Block) -> SupportedConeT<f64> {
    let len = block.rows.len();
    match block.cone {
        Cone::Zero => SupportedConeT::ZeroConeT(len),
        Cone::Nonnegative => SupportedConeT::NonnegativeConeT(len),
        Cone::SecondOrder => SupportedConeT::SecondOrderConeT(len),
        Cone::Exponential => SupportedConeT::ExponentialConeT(),
        Cone::PsdTriangle(n) => SupportedConeT::PSDTriangleConeT(n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_order_cone_program_has_its_textbook_optimum() {
        // minimise x + y subject to |(x, y)| <= 1: optimum -sqrt(2) at x = y = -1/sqrt(2).
        let mut p = ConicProgram::new();
        let x = p.add_variables(2);
        p.minimise(&Affine::term(x, 1.0).plus(&Affine::term(x + 1, 1.0)));
        p.add_block(
            "ball",
            Cone::SecondOrder,
            vec![Affine::constant(1.0), Affine::term(x, 1.0), Affine::term(x + 1, 1.0)],
        );
        let s = p.solve().unwrap();
        assert_eq!(s.status, SolveStatus::Solved);
        assert!((s.objective + 2f64.sqrt()).abs() < 1e-7, "{}", s.objective);
    }

    #[test]
    fn the_exponential_cone_gives_a_logarithm() {
        // maximise t subject to t <= log(2): (t, 1, 2) in K_exp.
        let mut p = ConicProgram::new();
        let t = p.add_variables(1);
        p.minimise(&Affine::term(t, -1.0));
        p.add_block(
            "log",
            Cone::Exponential,
            vec![Affine::term(t, 1.0), Affine::constant(1.0), Affine::constant(2.0)],
        );
        let s = p.solve().unwrap();
        assert_eq!(s.status, SolveStatus::Solved);
        assert!((s.x[t] - 2f64.ln()).abs() < 1e-7, "{}", s.x[t]);
    }

    #[test]
    fn a_psd_block_bounds_the_largest_eigenvalue() {
        // minimise s subject to s I - C ⪰ 0: optimum lambda_max(C) = 3 for C = [[2, 1], [1, 2]].
        let c = [[2.0, 1.0], [1.0, 2.0]];
        let mut p = ConicProgram::new();
        let s_var = p.add_variables(1);
        p.minimise(&Affine::term(s_var, 1.0));
        p.add_psd("sI - C", 2, |i, j| {
            let e = Affine::constant(-c[i][j]);
            if i == j {
                e.plus(&Affine::term(s_var, 1.0))
            } else {
                e
            }
        });
        let s = p.solve().unwrap();
        assert!((s.x[s_var] - 3.0).abs() < 1e-7);
        assert_eq!(p.layout(), vec![("sI - C", Cone::PsdTriangle(2), 3)]);
    }

    #[test]
    fn contradictory_constraints_are_reported_infeasible() {
        // x >= 1 and x <= 0.
        let mut p = ConicProgram::new();
        let x = p.add_variables(1);
        p.minimise(&Affine::term(x, 1.0));
        p.add_block(
            "bounds",
            Cone::Nonnegative,
            vec![Affine::constant(-1.0).plus(&Affine::term(x, 1.0)), Affine::term(x, -1.0)],
        );
        assert!(p.solve().unwrap().status.is_infeasible());
    }

    #[test]
    fn repeated_terms_add_up() {
        let mut p = ConicProgram::new();
        let x = p.add_variables(1);
        p.minimise(&Affine::term(x, 1.0));
        // 1 - (x/2 + x/2) >= 0 and x + 5 >= 0: with the terms merged, x is bounded by 1 from above.
        let row = Affine::constant(1.0).plus(&Affine::term(x, -0.5)).plus(&Affine::term(x, -0.5));
        p.add_block("upper", Cone::Nonnegative, vec![row, Affine::constant(5.0).plus(&Affine::term(x, 1.0))]);
        let s = p.solve().unwrap();
        assert!((s.x[x] + 5.0).abs() < 1e-7);
    }
}
