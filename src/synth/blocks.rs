//! The building blocks of the synthesis programs (DESIGN.md §3), in a control set's normalised
//! coordinates (the original set is the unit ball, the new one `E(q, Q^2)`):
//!
//! - [`ShapeVariable`]: the new shape as a factor, `Q^2 = L L'` with `L` lower triangular, or
//!   `Q = r I` (scaled method); the stages report `Q`, the symmetric root of `L L'`;
//! - [`add_containment`]: `E(q, L L') ⊆ B`, the paper's LMI with `L` for `Q` (one PSD cone of
//!   size `2m + 1`);
//! - [`add_log_det`]: a lower bound on `log det Q = sum_i log L_ii` (`m` exponential cones; one
//!   for `r I`);
//! - [`add_support_bound`]: an upper bound on `int |Q g| = int |L' g|` by each of the three
//!   methods.
//!
//! Why a factor rather than DESIGN.md's symmetric `Q` with `[[Q, Z], [Z', diag Z]] ⪰ 0`: every
//! quantity the stages use depends on the shape `Q^2` alone (the containment, `|Q v| = |L' v|`,
//! `|Q R|_F = |L' R|_F`, `|Q|_2 = |L|_2`, `det Q = det L`), and each is as convex in `L` as in
//! `Q`, so the two programs have the same optimum; and with `L` triangular `log det` needs no
//! PSD cone of its own. That cone was a third of each program's cone rows and about a third
//! of Clarabel's work (a quadrotor `solve`: 8.7% fewer instructions in all, the same rounds,
//! outcomes and, within the solver's tolerance, objectives).

use super::conic::{Affine, Cone, ConicProgram};
use super::data::SupportData;
use crate::error::Result;
use crate::linalg::{psd_sqrt, Mat};
use crate::scenario::SynthesisMethod;

/// The shape variable: the lower-triangular factor `L` of `Q^2 = L L'` (`m x m`), or `Q = r I`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeVariable {
    /// All `m (m + 1) / 2` entries of the lower triangle of `L` are variables, from `first` on,
    /// column by column.
    Full {
        /// Dimension `m`.
        m: usize,
        /// Index of `L_00`.
        first: usize,
    },
    /// `Q = L = r I` with the one variable `r` (paper method (i) in normalised coordinates,
    /// where `M^{1/2} = I`).
    Scaled {
        /// Dimension `m`.
        m: usize,
        /// Index of `r`.
        r: usize,
    },
}

impl ShapeVariable {
    /// Adds the shape variable for `method` to `program`.
    pub fn add(program: &mut ConicProgram, method: SynthesisMethod, m: usize) -> Self {
        match method {
            SynthesisMethod::ScaledInitialSet => ShapeVariable::Scaled { m, r: program.add_variables(1) },
            _ => ShapeVariable::Full { m, first: program.add_variables(m * (m + 1) / 2) },
        }
    }

    /// Dimension `m`.
    pub fn dim(&self) -> usize {
        match *self {
            ShapeVariable::Full { m, .. } | ShapeVariable::Scaled { m, .. } => m,
        }
    }

    /// The entry `L_ij` of the shape's factor as an expression: `E(q, Q^2) = E(q, L L')` with
    /// `L` lower triangular (its entries from `first` on, column by column), or `r I`.
    pub fn entry(&self, i: usize, j: usize) -> Affine {
        match *self {
            ShapeVariable::Full { m, first } => {
                if i < j {
                    return Affine::default();
                }
                let column_start: usize = (0..j).map(|c| m - c).sum();
                Affine::term(first + column_start + (i - j), 1.0)
            }
            ShapeVariable::Scaled { r, .. } => {
                if i == j {
                    Affine::term(r, 1.0)
                } else {
                    Affine::default()
                }
            }
        }
    }

    /// `Q`, the symmetric root of `L L'`, at the solution `x`.
    pub fn value(&self, x: &[f64]) -> Result<Mat> {
        let m = self.dim();
        let factor = Mat::from_fn(m, m, |i, j| self.entry(i, j).eval(x));
        psd_sqrt(&(&factor * factor.transpose()))
    }
}

/// `E(q, L L') ⊆ B` (the unit ball) by the paper's LMI with `lambda >= 0`, `L` in the place
/// of `Q` (the S-procedure gives it for any factor of the shape):
/// `[[1 - lambda, 0, q'], [0, lambda I, L'], [q, L, I]] ⪰ 0`. `q` is the variables
/// `q_first..q_first + m`. Adds the variable `lambda` and returns its index.
pub fn add_containment(program: &mut ConicProgram, q_first: usize, shape: &ShapeVariable) -> usize {
    let m = shape.dim();
    let lambda = program.add_variables(1);
    program.add_block("containment: lambda >= 0", Cone::Nonnegative, vec![Affine::term(lambda, 1.0)]);
    program.add_psd("containment LMI (2m+1)", 2 * m + 1, |i, j| {
        // Block indices: 0 | 1..=m (lambda I) | m+1..=2m (I); i <= j.
        match (block_of(i, m), block_of(j, m)) {
            (0, 0) => Affine::constant(1.0).plus(&Affine::term(lambda, -1.0)),
            (0, 2) => Affine::term(q_first + (j - m - 1), 1.0),
            (1, 1) if i == j => Affine::term(lambda, 1.0),
            (1, 2) => shape.entry(j - m - 1, i - 1),
            (2, 2) if i == j => Affine::constant(1.0),
            _ => Affine::default(),
        }
    });
    lambda
}

fn block_of(index: usize, m: usize) -> usize {
    if index == 0 {
        0
    } else if index <= m {
        1
    } else {
        2
    }
}

/// Adds constraints making the returned expression a lower bound on `log det Q` that is tight
/// at the optimum of any program maximising it:
///
/// - factor `L`: `t_i <= log L_ii` (exponential cones `(t_i, 1, L_ii)`, which also keep the
///   diagonal positive); the expression is `sum t_i`, as `det Q = det L`;
/// - `Q = r I`: `t <= log r`, expression `m t`.
pub fn add_log_det(program: &mut ConicProgram, shape: &ShapeVariable) -> Affine {
    let m = shape.dim();
    match *shape {
        ShapeVariable::Scaled { r, .. } => {
            let t = program.add_variables(1);
            program.add_block(
                "log r",
                Cone::Exponential,
                vec![Affine::term(t, 1.0), Affine::constant(1.0), Affine::term(r, 1.0)],
            );
            Affine::term(t, m as f64)
        }
        ShapeVariable::Full { .. } => {
            let t_first = program.add_variables(m);
            let mut sum = Affine::default();
            for i in 0..m {
                program.add_block(
                    "log det: t_i <= log L_ii",
                    Cone::Exponential,
                    vec![Affine::term(t_first + i, 1.0), Affine::constant(1.0), shape.entry(i, i)],
                );
                sum = sum.plus(&Affine::term(t_first + i, 1.0));
            }
            sum
        }
    }
}

/// Adds constraints making the returned expression an upper bound on `int_0^tau |Q g(s)| ds`
/// (sound for every feasible `Q`), by `method`:
///
/// - scaled initial set: `r * int |g|`;
/// - matrix norm: `s * int |g|` with `[[s I, L'], [L, s I]] ⪰ 0` (so `s >= |L|_2 = |Q|_2`),
///   one PSD cone of size `2m` for all rows: the first row that needs `s` adds it and leaves its
///   index in `spectral` for the others (a cone per row made a 4-row quadrotor stage 3.5x
///   slower);
/// - exact support: `sum_k t_k + step_remainder` with `t_k >= sqrt(h) |L' R_k|_F`
///   (`= sqrt(h) |Q R_k|_F`, `R_k` a cleaned thin factor of `G_k`), one second-order cone of size
///   `m rank(R_k) + 1` per step (or merged run of steps).
pub fn add_support_bound(
    program: &mut ConicProgram,
    method: SynthesisMethod,
    shape: &ShapeVariable,
    data: &SupportData,
    spectral: &mut Option<usize>,
) -> Affine {
    let m = shape.dim();
    match (method, *shape) {
        (_, ShapeVariable::Scaled { r, .. }) => Affine::term(r, data.abs_integral),
        (SynthesisMethod::ScaledInitialSet | SynthesisMethod::MatrixNorm, ShapeVariable::Full { .. }) => {
            if let Some(s) = *spectral {
                return Affine::term(s, data.abs_integral);
            }
            let s = program.add_variables(1);
            *spectral = Some(s);
            program.add_psd("matrix norm: [[s I, L'], [L, s I]] (2m)", 2 * m, |i, j| match (i < m, j < m) {
                _ if i == j => Affine::term(s, 1.0),
                (true, false) => shape.entry(j - m, i),
                _ => Affine::default(),
            });
            Affine::term(s, data.abs_integral)
        }
        (SynthesisMethod::ExactSupport, ShapeVariable::Full { .. }) => {
            let t_first = program.add_variables(data.step_roots.len());
            let root_h = data.h.sqrt();
            for (k, root) in data.step_roots.iter().enumerate() {
                let mut rows = Vec::with_capacity(m * root.ncols() + 1);
                rows.push(Affine::term(t_first + k, 1.0));
                // (L' R_k)_ab = sum_c L_ca (R_k)_cb, scaled by sqrt(h); the zero columns of a thin
                // factor add nothing.
                for b in (0..root.ncols()).filter(|&b| root.column(b).iter().any(|&x| x != 0.0)) {
                    for a in 0..m {
                        let mut e = Affine::default();
                        for c in 0..m {
                            let coefficient = root[(c, b)] * root_h;
                            if coefficient != 0.0 {
                                e = e.plus(&shape.entry(c, a).scaled(coefficient));
                            }
                        }
                        rows.push(e);
                    }
                }
                program.add_block("exact support: t_k >= sqrt(h) |L' R_k|_F", Cone::SecondOrder, rows);
            }
            // The remainder of the cleaned roots is sound because the containment keeps |Q|_2 <= 1.
            (0..data.step_roots.len()).fold(Affine::constant(data.step_remainder), |sum, k| {
                sum.plus(&Affine::term(t_first + k, 1.0))
            })
        }
    }
}
