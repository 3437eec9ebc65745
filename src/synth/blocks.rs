//! The building blocks of the synthesis programs (DESIGN.md §3), in a control set's normalised
//! coordinates (the original set is the unit ball, the new one `E(q, Q^2)`):
//!
//! - [`ShapeVariable`]: the new shape `Q`, a full symmetric matrix or `r I` (scaled method);
//! - [`add_containment`]: `E(q, Q^2) ⊆ B`, the paper's LMI (one PSD cone of size `2m + 1`);
//! - [`add_log_det`]: a lower bound on `log det Q` (one PSD cone of size `2m`, `m` exponential
//!   cones; one exponential cone for `r I`);
//! - [`add_support_bound`]: an upper bound on `int |Q g|` by each of the three methods.

use super::conic::{Affine, Cone, ConicProgram};
use super::data::SupportData;
use crate::scenario::SynthesisMethod;

/// The shape variable `Q` (`m x m`, symmetric).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeVariable {
    /// All `m (m + 1) / 2` entries of the upper triangle are variables, from `first` on, column
    /// by column.
    Full {
        /// Dimension `m`.
        m: usize,
        /// Index of `Q_00`.
        first: usize,
    },
    /// `Q = r I` with the one variable `r` (paper method (i) in normalised coordinates, where
    /// `M^{1/2} = I`).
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

    /// The entry `Q_ij` as an expression.
    pub fn entry(&self, i: usize, j: usize) -> Affine {
        match *self {
            ShapeVariable::Full { first, .. } => {
                let (i, j) = if i <= j { (i, j) } else { (j, i) };
                Affine::term(first + j * (j + 1) / 2 + i, 1.0)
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

    /// `Q` at the solution `x`, column-major `m x m`.
    pub fn value(&self, x: &[f64]) -> Vec<f64> {
        let m = self.dim();
        let mut q = vec![0.0; m * m];
        for j in 0..m {
            for i in 0..m {
                q[j * m + i] = self.entry(i, j).eval(x);
            }
        }
        q
    }
}

/// `E(q, Q^2) ⊆ B` (the unit ball) by the paper's LMI with `lambda >= 0`:
/// `[[1 - lambda, 0, q'], [0, lambda I, Q], [q, Q, I]] ⪰ 0`. `q` is the variables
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
            (1, 2) => shape.entry(i - 1, j - m - 1),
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
/// - full `Q`: `[[Q, Z], [Z', diag(Z)]] ⪰ 0` with `Z` lower triangular, and `t_i <= log Z_ii`
///   (exponential cones `(t_i, 1, Z_ii)`); the expression is `sum t_i`;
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
            // Z_ij (i >= j) in column-major order of the lower triangle.
            let z_first = program.add_variables(m * (m + 1) / 2);
            let z = |i: usize, j: usize| -> Affine {
                if i < j {
                    return Affine::default();
                }
                let column_start: usize = (0..j).map(|c| m - c).sum();
                Affine::term(z_first + column_start + (i - j), 1.0)
            };
            program.add_psd("log det: [[Q, Z], [Z', diag Z]] (2m)", 2 * m, |i, j| match (i < m, j < m) {
                (true, true) => shape.entry(i, j),
                (true, false) => z(i, j - m),
                _ if i == j => z(i - m, i - m),
                _ => Affine::default(),
            });
            let t_first = program.add_variables(m);
            let mut sum = Affine::default();
            for i in 0..m {
                program.add_block(
                    "log det: t_i <= log Z_ii",
                    Cone::Exponential,
                    vec![Affine::term(t_first + i, 1.0), Affine::constant(1.0), z(i, i)],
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
/// - matrix norm: `s * int |g|` with `s I - Q ⪰ 0` (so `s >= |Q|_2` for `Q ⪰ 0`), one PSD cone
///   of size `m`;
/// - exact support: `sum_k t_k + step_remainder` with `t_k >= sqrt(h) |Q R_k|_F` (`R_k` a
///   cleaned thin factor of `G_k`), one second-order cone of size `m rank(R_k) + 1` per step
///   (or merged run of steps).
pub fn add_support_bound(
    program: &mut ConicProgram,
    method: SynthesisMethod,
    shape: &ShapeVariable,
    data: &SupportData,
) -> Affine {
    let m = shape.dim();
    match (method, *shape) {
        (_, ShapeVariable::Scaled { r, .. }) => Affine::term(r, data.abs_integral),
        (SynthesisMethod::ScaledInitialSet | SynthesisMethod::MatrixNorm, ShapeVariable::Full { .. }) => {
            let s = program.add_variables(1);
            program.add_psd("matrix norm: s I - Q (m)", m, |i, j| {
                let minus_q = shape.entry(i, j).scaled(-1.0);
                if i == j {
                    minus_q.plus(&Affine::term(s, 1.0))
                } else {
                    minus_q
                }
            });
            Affine::term(s, data.abs_integral)
        }
        (SynthesisMethod::ExactSupport, ShapeVariable::Full { .. }) => {
            let t_first = program.add_variables(data.step_roots.len());
            let root_h = data.h.sqrt();
            for (k, root) in data.step_roots.iter().enumerate() {
                let mut rows = Vec::with_capacity(m * root.ncols() + 1);
                rows.push(Affine::term(t_first + k, 1.0));
                // (Q R_k)_ab = sum_c Q_ac (R_k)_cb, scaled by sqrt(h); the zero columns of a thin
                // factor add nothing.
                for b in (0..root.ncols()).filter(|&b| root.column(b).iter().any(|&x| x != 0.0)) {
                    for a in 0..m {
                        let mut e = Affine::default();
                        for c in 0..m {
                            let coefficient = root[(c, b)] * root_h;
                            if coefficient != 0.0 {
                                e = e.plus(&shape.entry(a, c).scaled(coefficient));
                            }
                        }
                        rows.push(e);
                    }
                }
                program.add_block("exact support: t_k >= sqrt(h) |Q R_k|_F", Cone::SecondOrder, rows);
            }
            // The remainder of the cleaned roots is sound because the containment keeps |Q|_2 <= 1.
            (0..data.step_roots.len()).fold(Affine::constant(data.step_remainder), |sum, k| {
                sum.plus(&Affine::term(t_first + k, 1.0))
            })
        }
    }
}
