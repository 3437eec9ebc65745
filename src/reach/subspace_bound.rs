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

use super::lanes::{clamped, sparse_dot, with_nonzero_products, Packing};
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
        Self::with_powers(propagator, &SubspacePowers::new(propagator, initial_shape, basis, steps))
    }

    /// The bound from `powers` computed for `propagator`'s step matrix (see
    /// [`SubspacePowers::serves`]): only the input parts' forms are reduced here, the same bits
    /// as [`Self::new`].
    pub fn with_powers(propagator: &Propagator, powers: &SubspacePowers) -> Self {
        let SubspacePowers { steps, ref powers_of_phi_t, ref initial, ref basis, .. } = *powers;
        let (n, r) = (basis.nrows(), basis.ncols());
        let packing = Packing::new(r);
        let parts_of_steps: Vec<Nonzeros> = propagator.outer_parts.iter().map(Nonzeros::of).collect();
        let mut parts = Vec::with_capacity(steps * parts_of_steps.len() * packing.len());
        let mut wu = vec![0.0; n * r];
        for u in powers_of_phi_t.chunks_exact((n * r).max(1)).take(steps) {
            for w in &parts_of_steps {
                reduce_into(&mut parts, &mut wu, u, w, &packing, n);
            }
        }
        SubspaceBound { packing, channels: parts_of_steps.len(), steps, parts, initial: initial.clone() }
    }

    /// Steps covered: [`Self::half_width`] takes at most this many.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `half_width_upper_bound(initial_shape, V y, steps)` for `steps <= self.steps()`.
    pub fn half_width(&self, y: &[f64], steps: usize) -> f64 {
        let np = self.packing.len();
        let root = |x: &[f64], products: &[(usize, f64)]| clamped(sparse_dot(x, products)).sqrt();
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

/// The part of a [`SubspaceBound`] that depends on the step matrix, the initial set and the
/// basis alone: `U_j = Phi'^j V` and the reduced initial forms `U_j' X0 U_j`. An aircraft's
/// tubes over the planner's rounds differ only in their input sets, so the verifier computes
/// these once per solve and each round's bound reduces only its input parts
/// ([`SubspaceBound::with_powers`]).
#[derive(Debug, Clone)]
pub struct SubspacePowers {
    steps: usize,
    /// `U_j`, column-major `n x r`, `[j][n r]` for `j <= steps`.
    powers_of_phi_t: Vec<f64>,
    /// `U_j' X0 U_j`, packed, `[j][np]` for `j <= steps`.
    initial: Vec<f64>,
    /// What they were computed from, for [`Self::serves`].
    phi_t: Mat,
    initial_shape: Mat,
    basis: Mat,
}

impl SubspacePowers {
    /// The powers of `propagator`'s `Phi'` applied to `basis` (`V`) for `steps` steps, and the
    /// reduced forms of `initial_shape` (`X0`) with them.
    pub fn new(propagator: &Propagator, initial_shape: &Mat, basis: &Mat, steps: usize) -> Self {
        let (n, r) = (basis.nrows(), basis.ncols());
        let packing = Packing::new(r);
        let x0 = Nonzeros::of(initial_shape);
        let mut powers_of_phi_t = Vec::with_capacity((steps + 1) * n * r);
        let mut initial = Vec::with_capacity((steps + 1) * packing.len());
        let (mut u, mut next, mut wu) = (basis.as_slice().to_vec(), vec![0.0; n * r], vec![0.0; n * r]);
        for j in 0..=steps {
            reduce_into(&mut initial, &mut wu, &u, &x0, &packing, n);
            powers_of_phi_t.extend_from_slice(&u);
            if j == steps {
                break;
            }
            // U <- Phi' U.
            for (u, next) in u.chunks_exact(n).zip(next.chunks_exact_mut(n)) {
                propagator.phi_t_rows.mul_slice(next, u);
            }
            std::mem::swap(&mut u, &mut next);
        }
        SubspacePowers {
            steps,
            powers_of_phi_t,
            initial,
            phi_t: propagator.phi_t.clone(),
            initial_shape: initial_shape.clone(),
            basis: basis.clone(),
        }
    }

    /// Whether these are the powers [`Self::new`] would compute for these arguments: the same
    /// bits of `Phi'`, `X0` and `V`, and the same number of steps.
    pub fn serves(&self, propagator: &Propagator, initial_shape: &Mat, basis: &Mat, steps: usize) -> bool {
        self.steps == steps
            && same_bits(&self.phi_t, &propagator.phi_t)
            && same_bits(&self.initial_shape, initial_shape)
            && same_bits(&self.basis, basis)
    }
}

/// Whether `a` and `b` have the same shape and the same bits in every entry.
fn same_bits(a: &Mat, b: &Mat) -> bool {
    a.shape() == b.shape() && a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Appends `U' W U`, packed, to `out` (`u` column-major `n x r`; `wu` scratch of its size).
fn reduce_into(out: &mut Vec<f64>, wu: &mut [f64], u: &[f64], w: &Nonzeros, packing: &Packing, n: usize) {
    wu.fill(0.0);
    for (column, wu) in u.chunks_exact(n).zip(wu.chunks_exact_mut(n)) {
        for &(i, j, value) in &w.0 {
            wu[i] += value * column[j];
            if i != j {
                wu[j] += value * column[i];
            }
        }
    }
    for &(p, q) in &packing.entries {
        let (up, wuq) = (&u[p * n..(p + 1) * n], &wu[q * n..(q + 1) * n]);
        out.push(up.iter().zip(wuq).map(|(a, b)| a * b).sum());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Vector;
    use crate::scenario::{parse_scenario, prepare};

    /// Powers computed for one aircraft serve another with the same step matrix and initial set
    /// but other input sets, giving the bound [`SubspaceBound::new`] computes, bit for bit; they
    /// do not serve another initial set or another step count.
    #[test]
    fn shared_powers_give_the_same_bound_and_serve_only_their_own_phi_and_x0() {
        let mut s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        s.samples = 30;
        s.aircraft[1].control_set.shape =
            crate::scenario::MatrixSpec::Diagonal { diagonal: vec![0.02, 3e-8, 2e-8] };
        let prepared = prepare(&s).unwrap();
        let (a, b) = (&prepared.aircraft[0], &prepared.aircraft[1]);
        let steps = prepared.grid.total_steps();
        let step = prepared.grid.step();
        let (pa, pb) =
            (Propagator::new(&a.problem, step).unwrap(), Propagator::new(&b.problem, step).unwrap());
        assert_ne!(pa.outer_parts, pb.outer_parts, "the test needs other input sets");
        let n = a.problem.state_dim();
        let axes = &a.model.position_axes;
        let basis = Mat::from_fn(n, axes.len(), |i, c| if i == axes[c] { 1.0 } else { 0.0 });
        let x0 = a.problem.initial.shape();
        let powers = SubspacePowers::new(&pa, x0, &basis, steps);
        assert!(powers.serves(&pb, b.problem.initial.shape(), &basis, steps));
        let shared = SubspaceBound::with_powers(&pb, &powers);
        let fresh = SubspaceBound::new(&pb, b.problem.initial.shape(), &basis, steps);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&shared.parts), bits(&fresh.parts));
        assert_eq!(bits(&shared.initial), bits(&fresh.initial));
        assert_eq!(shared.steps(), fresh.steps());
        let wider = x0 * 2.0;
        assert!(!powers.serves(&pb, &wider, &basis, steps));
        assert!(!powers.serves(&pb, x0, &basis, steps - 1));
        assert!(!powers.serves(&pb, x0, &(&basis * 2.0), steps));
    }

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
