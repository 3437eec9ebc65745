//! The rigorous support bound of [`Propagator::half_width_upper_bound`] for directions in a
//! fixed low-dimensional subspace, `l = V y` (`V` is `n x r`), with every step's quadratic
//! forms reduced to `r x r` once:
//!
//! `sqrt(y' V' Phi^s X0 Phi^s' V y) + sum_{j<s} sum_i sqrt(y' V' Phi^j h W_i Phi^j' V y)`.
//!
//! The verifier asks for it along position directions, and along their images under `A'` (the
//! interval bound's first order), at every sample that the externals alone do not prove: with
//! `r = 3` of `n = 10` a step then costs six products instead of a pattern's quadratic form
//! and a product with `Phi'`.

use super::lanes::{sparse_dot, with_nonzero_products, Packing};
use super::Propagator;
use crate::linalg::Mat;

/// [`Propagator::half_width_upper_bound`] for `l = V y`, from forms reduced once per step.
#[derive(Debug, Clone)]
pub struct SubspaceBound {
    packing: Packing,
    channels: usize,
    steps: usize,
    /// `V' Phi^j h W_i Phi^j' V`, packed, `[j][i][np]` for `j < steps`.
    parts: Vec<f64>,
    /// `V' Phi^j X0 Phi^j' V`, packed, `[j][np]` for `j <= steps`.
    initial: Vec<f64>,
}

impl SubspaceBound {
    /// The reduced forms of `propagator`'s first `steps` steps and of `initial_shape` (`X0`)
    /// for the basis `basis` (`V`, its columns spanning the subspace). Cost
    /// `O(steps r (nnz + n r))`, `nnz` the non-zeros of `X0` and the `h W_i`.
    pub fn new(propagator: &Propagator, initial_shape: &Mat, basis: &Mat, steps: usize) -> Self {
        let (n, r) = (basis.nrows(), basis.ncols());
        let packing = Packing::new(r);
        let x0 = Nonzeros::of(initial_shape);
        let parts_of_steps: Vec<Nonzeros> = propagator.outer_parts.iter().map(Nonzeros::of).collect();
        let np = packing.len();
        let mut parts = Vec::with_capacity(steps * parts_of_steps.len() * np);
        let mut initial = Vec::with_capacity((steps + 1) * np);
        let mut scratch =
            Reduction { u: basis.as_slice().to_vec(), next: vec![0.0; n * r], wu: vec![0.0; n * r] };
        for j in 0..=steps {
            scratch.reduce_into(&mut initial, &x0, &packing, n);
            if j == steps {
                break;
            }
            for w in &parts_of_steps {
                scratch.reduce_into(&mut parts, w, &packing, n);
            }
            scratch.advance(propagator, n);
        }
        SubspaceBound { packing, channels: parts_of_steps.len(), steps, parts, initial }
    }

    /// Steps covered: [`Self::half_width`] takes at most this many.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `half_width_upper_bound(initial_shape, V y, steps)` for `steps <= self.steps()`.
    pub fn half_width(&self, y: &[f64], steps: usize) -> f64 {
        let np = self.packing.len();
        let root = |x: &[f64], products: &[(usize, f64)]| sparse_dot(x, products).max(0.0).sqrt();
        with_nonzero_products(&self.packing, y, |products| {
            let per_step = (self.channels * np).max(1);
            let mut sum = 0.0;
            for step in self.parts.chunks_exact(per_step).take(steps) {
                // A plain loop (from -0.0, as `Iterator::sum` starts): the package's
                // size-optimised build called the iterator form's closure per part.
                let mut step_sum = -0.0;
                for w in step.chunks_exact(np.max(1)) {
                    step_sum += root(w, products);
                }
                sum += step_sum;
            }
            sum + root(&self.initial[steps * np..(steps + 1) * np], products)
        })
    }
}

/// The non-zero entries `(i, j, value)`, `i >= j`, of a symmetric matrix.
struct Nonzeros(Vec<(usize, usize, f64)>);

impl Nonzeros {
    fn of(m: &Mat) -> Self {
        let n = m.nrows();
        Nonzeros(
            (0..n)
                .flat_map(|j| (j..n).map(move |i| (i, j)))
                .map(|(i, j)| (i, j, m[(i, j)]))
                .filter(|e| e.2 != 0.0)
                .collect(),
        )
    }
}

/// `U_j = Phi'^j V` (column-major `n x r`) and scratch.
struct Reduction {
    u: Vec<f64>,
    next: Vec<f64>,
    wu: Vec<f64>,
}

impl Reduction {
    /// Appends `U' W U`, packed, to `out`.
    fn reduce_into(&mut self, out: &mut Vec<f64>, w: &Nonzeros, packing: &Packing, n: usize) {
        self.wu.fill(0.0);
        for (column, wu) in self.u.chunks_exact(n).zip(self.wu.chunks_exact_mut(n)) {
            for &(i, j, value) in &w.0 {
                wu[i] += value * column[j];
                if i != j {
                    wu[j] += value * column[i];
                }
            }
        }
        for &(p, q) in &packing.entries {
            let (up, wuq) = (&self.u[p * n..(p + 1) * n], &self.wu[q * n..(q + 1) * n]);
            out.push(up.iter().zip(wuq).map(|(a, b)| a * b).sum());
        }
    }

    /// `U <- Phi' U`.
    fn advance(&mut self, propagator: &Propagator, n: usize) {
        for (u, next) in self.u.chunks_exact(n).zip(self.next.chunks_exact_mut(n)) {
            propagator.phi_t_rows.mul_slice(next, u);
        }
        std::mem::swap(&mut self.u, &mut self.next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Vector;
    use crate::scenario::{parse_scenario, prepare};

    /// The reduced bound against the full one, for position directions and their images under
    /// `A'`, on both paper scenarios (the fixed-wing's has two steps per sample).
    #[test]
    fn the_reduced_bound_is_the_full_bound_for_directions_of_the_subspace() {
        for text in [
            include_str!("../../scenarios/quadrotor-pair.json"),
            include_str!("../../scenarios/fixedwing-pair.json"),
        ] {
            let mut s = parse_scenario(text).unwrap();
            s.samples = 40;
            let prepared = prepare(&s).unwrap();
            let a = &prepared.aircraft[0];
            let steps = prepared.grid.total_steps();
            let propagator = Propagator::new(&a.problem, prepared.grid.step()).unwrap();
            let n = a.problem.state_dim();
            let axes = &a.model.position_axes;
            let position = Mat::from_fn(n, axes.len(), |i, c| if i == axes[c] { 1.0 } else { 0.0 });
            let rates = a.problem.a.transpose() * &position;
            let x0 = a.problem.initial.shape();
            for basis in [position, rates] {
                let bound = SubspaceBound::new(&propagator, x0, &basis, steps);
                assert_eq!(bound.steps(), steps);
                for (t, s) in [(0, 0), (1, 1), (2, steps / 3), (3, steps)] {
                    let y: Vec<f64> =
                        (0..basis.ncols()).map(|i| ((i + t) as f64 * 1.3).sin() + 0.2).collect();
                    let l = &basis * Vector::from_column_slice(&y);
                    let full = propagator.half_width_upper_bound(x0, &l, s);
                    let reduced = bound.half_width(&y, s);
                    assert!(
                        (reduced - full).abs() <= 1e-12 * full.abs().max(1e-300),
                        "{s} steps: {reduced} vs {full}"
                    );
                }
            }
        }
    }
}
