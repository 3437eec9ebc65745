//! The support of a reach set at the closest time `tau` along `l*`, written as a function of the
//! new control set, in the control set's own coordinates `u = p + P^{1/2} w` (the original set is
//! the unit ball; DESIGN.md §3). For the new set `w` in `E(q, Q^2)`:
//!
//! `rho(l* | R(tau)) = constant + <linear, q> + int_0^tau |Q g(s)| ds`,
//! `g(s) = P^{1/2} B' Phi(tau - s)' l*`,
//!
//! and the three Part I methods bound the last term by `r int |g|` (scaled set, `Q = r I`),
//! `|Q|_2 int |g|` (matrix norm), or `sum_k sqrt(h) |Q G_k^{1/2}|_F` with `G_k = int_{step k} g g'`
//! (exact support: Cauchy–Schwarz per step, sound and tight to `O(h^2)`).

use crate::dynamics::discretize::discretize;
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{psd_sqrt, sqrt_quad_form, stable_order, sym_eigen, Mat, Vector};
use crate::reach::{ExactSupport, ReachProblem};

/// Relative tolerance of the quadrature of `int |g|`.
const QUADRATURE_TOLERANCE: f64 = 1e-12;
/// Eigenvalues of a step Gramian below this fraction of its largest are dropped from its root.
pub const ROOT_EIGEN_REL: f64 = 1e-12;
/// Entries of a step root below this fraction of its largest are dropped.
pub const ROOT_ENTRY_REL: f64 = 1e-9;
/// Rank-one roots merge exactly ([`SupportData::merged`]) while each is within this fraction of
/// its norm of the run's direction (the deviation is added to the bound, so it stays sound).
pub const COLLINEAR_REL: f64 = 1e-9;

/// The support data of one aircraft's reach set along `l` at `tau = steps * h`.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportData {
    /// `<l, Phi(tau) x0 + F(tau) B p> + sqrt(l' Phi(tau) X0 Phi(tau)' l)` plus the disturbance's
    /// support (a rigorous upper bound): all that does not depend on the new control set.
    pub constant: f64,
    /// `P^{1/2} B' F(tau)' l`: the support moves by `<linear, q>` when the centre moves to `q`.
    pub linear: Vector,
    /// A rigorous upper bound on `int_0^tau |g(s)| ds` (quadrature value plus its error
    /// estimate, or the per-step Cauchy–Schwarz bound if smaller).
    pub abs_integral: f64,
    /// For each step `k` of length `h`, a thin factor `R_k` of `G_k` (`R_k R_k' = G_k`, `m x m`
    /// with the columns beyond the rank zero, so `|Q R_k|_F = |Q G_k^{1/2}|_F`), cleaned of
    /// rounding noise: eigenvalues below [`ROOT_EIGEN_REL`] of the largest and entries below
    /// [`ROOT_ENTRY_REL`] of the largest are dropped (noise of `1e-30` beside `1` ruins the
    /// solver's equilibration). What is dropped is kept, soundly, in `step_remainder`.
    pub step_roots: Vec<Mat>,
    /// `sum_k sqrt(h) (sqrt(dropped eigenvalues of G_k) + |dropped entries|_F)`: for every `Q`
    /// with `|Q|_2 <= 1` (every `Q` of a set inside the original one),
    /// `sqrt(h) |Q G_k^{1/2}|_F <= sqrt(h) |Q R_k|_F + (step k's share of this)`.
    pub step_remainder: f64,
    /// The step `h`.
    pub h: f64,
}

impl SupportData {
    /// `sum_k sqrt(h) |Q R_k|_F + step_remainder`: the exact-support method's (sound) bound of
    /// `int |Q g|` for a given `Q` with `|Q|_2 <= 1` (normalised coordinates).
    pub fn step_bound(&self, q_root: &Mat) -> f64 {
        self.step_roots.iter().map(|r| (q_root * r).norm() * self.h.sqrt()).sum::<f64>() + self.step_remainder
    }

    /// The same bound with fewer second-order cones: runs of consecutive steps are merged into
    /// one factor, `sqrt(h) sum_{i in run} |Q R_i|_F <= sqrt(b h) |Q (sum_i R_i R_i')^{1/2}|_F`
    /// (Cauchy–Schwarz over the `b` steps of the run, so the bound stays sound), stored as
    /// `sqrt(b)` times a thin factor of `sum_i R_i R_i'` so that the bound keeps its form. A run grows while the
    /// merged bound at `Q = I` exceeds the sum of its steps' by at most `tolerance` (relative)
    /// and it has at most `max_steps` steps.
    ///
    /// First, though, a run of rank-one steps whose roots are parallel (up to sign and
    /// [`COLLINEAR_REL`]) becomes one factor without Cauchy–Schwarz's loss, however long:
    /// `sum_i |Q r_i| <= |Q u| sum_i c_i + sum_i |r_i - c_i u|` for `c_i = |<r_i, u>|` and
    /// `|Q|_2 <= 1`, the deviations going to `step_remainder`. Wherever `g(s)` keeps its
    /// direction (a quadrotor's horizontal directions: both tilt channels have the same time
    /// profile) a row is then one cone.
    pub fn merged(&self, tolerance: f64, max_steps: usize) -> Result<SupportData> {
        let mut roots = Vec::new();
        let mut remainder = self.step_remainder;
        let mut i = 0;
        while i < self.step_roots.len() {
            if let Some(run) = self.collinear_run(i) {
                roots.push(run.root);
                remainder += self.h.sqrt() * run.deviation;
                i = run.end;
                continue;
            }
            let mut gram = &self.step_roots[i] * self.step_roots[i].transpose();
            let mut separate = self.step_roots[i].norm();
            let mut end = i + 1;
            while end < self.step_roots.len() && end - i < max_steps.max(1) {
                let next = &gram + &self.step_roots[end] * self.step_roots[end].transpose();
                let next_separate = separate + self.step_roots[end].norm();
                let merged = (((end + 1 - i) as f64) * next.trace().max(0.0)).sqrt();
                if merged > (1.0 + tolerance) * next_separate {
                    break;
                }
                (gram, separate, end) = (next, next_separate, end + 1);
            }
            let (root, dropped) = clean_factor(&gram)?;
            let b = (end - i) as f64;
            roots.push(root * b.sqrt());
            remainder += (b * self.h).sqrt() * dropped;
            i = end;
        }
        Ok(SupportData { step_roots: roots, step_remainder: remainder, ..self.clone() })
    }

    /// The longest run of at least two rank-one roots from `start` parallel to the first (see
    /// [`SupportData::merged`]).
    fn collinear_run(&self, start: usize) -> Option<CollinearRun> {
        let first = rank_one_column(&self.step_roots[start])?;
        let length = dot(first, first).sqrt();
        let u: Vec<f64> = first.iter().map(|x| x / length).collect();
        let (mut sum, mut deviation) = (length, 0.0);
        let mut end = start + 1;
        // A NaN deviation fails the test and ends the run.
        let along = |r: &[f64]| {
            let c = dot(r, &u);
            let off = r.iter().zip(&u).map(|(x, y)| (x - c * y).powi(2)).sum::<f64>().sqrt();
            (off <= COLLINEAR_REL * dot(r, r).sqrt()).then_some((c.abs(), off))
        };
        while let Some((c, off)) = self.step_roots.get(end).and_then(rank_one_column).and_then(along) {
            (sum, deviation, end) = (sum + c, deviation + off, end + 1);
        }
        (end - start >= 2).then(|| {
            let mut root = Mat::zeros(u.len(), self.step_roots[start].ncols());
            root.column_mut(0).iter_mut().zip(&u).for_each(|(x, y)| *x = y * sum);
            CollinearRun { root, deviation, end }
        })
    }

    /// An upper bound on `rho(l | R(tau))` for the new control set `E(q, Q^2)` (normalised
    /// coordinates), by the exact-support method.
    pub fn support_upper_bound(&self, q: &Vector, q_root: &Mat) -> f64 {
        self.constant + self.linear.dot(q) + self.step_bound(q_root)
    }
}

/// A run of parallel rank-one roots merged into one (see [`SupportData::merged`]).
struct CollinearRun {
    /// `u sum_i c_i` in the first column.
    root: Mat,
    /// `sum_i |r_i - c_i u|` (the run's first root has none).
    deviation: f64,
    /// One past the run's last step.
    end: usize,
}

/// The first column of a non-zero root whose other columns are zero (a rank-one thin factor).
fn rank_one_column(root: &Mat) -> Option<&[f64]> {
    let (first, rest) = root.as_slice().split_at(root.nrows());
    (rest.iter().all(|&x| x == 0.0) && first.iter().any(|&x| x != 0.0)).then_some(first)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Support data of `problem`'s reach set along `l` at `tau = steps * h`. The control is channel
/// 0; disturbance channels do not depend on the new control set and go into `constant`.
pub fn support_data(problem: &ReachProblem, l: &Vector, h: f64, steps: usize) -> Result<SupportData> {
    support_data_with(problem, l, h, steps, &mut QuadratureCache::default(), true)
}

/// [`support_data`] with the quadrature's evaluators kept in `cache` between calls (the same
/// numbers).
pub fn support_data_cached(
    problem: &ReachProblem,
    l: &Vector,
    h: f64,
    steps: usize,
    cache: &mut QuadratureCache,
) -> Result<SupportData> {
    support_data_with(problem, l, h, steps, cache, true)
}

/// The exact-support evaluators of the quadratures of `int |g|`, kept between calls of
/// [`support_data_cached`]: one per input channel and step. Their node matrices (sixteen
/// matrix exponentials per bisection depth) depend on neither `l` nor `tau`; built afresh for
/// every constraint they took about 5% of a quadrotor `solve`. An evaluator is used only for
/// the very `A`, `B_i`, `P_i` and step it was built for.
#[derive(Debug, Clone, Default)]
pub struct QuadratureCache {
    evaluators: Vec<CachedEvaluator>,
}

#[derive(Debug, Clone)]
struct CachedEvaluator {
    a: Mat,
    b: Mat,
    p: Mat,
    h: f64,
    exact: ExactSupport,
}

impl QuadratureCache {
    /// The evaluator of `int |P^{1/2} B' Phi(s)' l| ds` for `a`, `b`, `p` on panels of width `h`.
    fn evaluator(&mut self, a: &Mat, b: &Mat, p: &Mat, h: f64) -> Result<&mut ExactSupport> {
        let known = self.evaluators.iter().position(|e| e.h == h && e.a == *a && e.b == *b && e.p == *p);
        let index = match known {
            Some(index) => index,
            None => {
                let exact = ExactSupport::new(&bare_problem(a, b, p)?, h, QUADRATURE_TOLERANCE)?;
                self.evaluators.push(CachedEvaluator { a: a.clone(), b: b.clone(), p: p.clone(), h, exact });
                self.evaluators.len() - 1
            }
        };
        Ok(&mut self.evaluators[index].exact)
    }
}

/// [`support_data`] without the quadrature of `int |g|`, for callers that use only the per-step
/// bound ([`SupportData::step_bound`]): `abs_integral` is then the per-step Cauchy–Schwarz
/// bound, still a rigorous upper bound but looser. (The quadrature costs more than the rest.)
pub fn step_support_data(problem: &ReachProblem, l: &Vector, h: f64, steps: usize) -> Result<SupportData> {
    support_data_with(problem, l, h, steps, &mut QuadratureCache::default(), false)
}

/// Support data with the quadratures' evaluators kept in `cache` between calls;
/// `abs_integral` is the quadrature of `int |g|` if `quadrature_of_control`, else the per-step
/// bound ([`step_support_data`]). The exact-support method's stages read only the step roots:
/// a quadrotor `solve` spent 6.8% of its instructions on quadratures of `abs_integral` it never
/// read. The disturbance channels' quadratures are computed either way (they are in `constant`).
pub fn support_data_with(
    problem: &ReachProblem,
    l: &Vector,
    h: f64,
    steps: usize,
    cache: &mut QuadratureCache,
    quadrature_of_control: bool,
) -> Result<SupportData> {
    let n = problem.state_dim();
    if l.len() != n {
        return Err(Error::new(ErrorCode::DimensionMismatch, "l must have the state dimension"));
    }
    let Some(control) = problem.inputs.first() else {
        return Err(Error::new(ErrorCode::InvalidField, "the problem has no control input"));
    };
    let tau = h * steps as f64;
    let whole = discretize(&problem.a, &[], tau)?;
    let root_p = psd_sqrt(control.set.shape())?;
    let phi_t_l = whole.phi.transpose() * l;
    let constant = l.dot(
        &(&whole.phi * problem.initial.center()
            + &whole.phi_integral * (&control.matrix * control.set.center())),
    ) + sqrt_quad_form(problem.initial.shape(), &phi_t_l)
        + disturbance_support(problem, &whole.phi_integral, l, h, tau, cache)?;
    let c = &root_p * control.matrix.transpose(); // g(s) = C Phi(tau - s)' l
    let linear = &c * (whole.phi_integral.transpose() * l);
    let (step_roots, remainders) = step_gram_roots(&problem.a, &c, l, h, steps)?;
    let step_remainder = h.sqrt() * remainders;
    let cauchy_schwarz: f64 = step_roots.iter().map(|r| r.norm() * h.sqrt()).sum::<f64>() + step_remainder;
    let abs_integral = if quadrature_of_control {
        let evaluator = cache.evaluator(&problem.a, &control.matrix, control.set.shape(), h)?;
        quadrature_of_abs_g(evaluator, l, tau)?.min(cauchy_schwarz)
    } else {
        cauchy_schwarz
    };
    Ok(SupportData { constant, linear, abs_integral, step_roots, step_remainder, h })
}

/// The support of what the disturbance channels (all but the control) add to the reach set:
/// `<l, F(tau) G r> + int |R^{1/2} G' Phi' l|` (quadrature value plus its error estimate; the
/// quadrature's evaluators from `cache`).
fn disturbance_support(
    problem: &ReachProblem,
    phi_integral: &Mat,
    l: &Vector,
    h: f64,
    tau: f64,
    cache: &mut QuadratureCache,
) -> Result<f64> {
    let mut total = 0.0;
    for channel in problem.inputs.iter().skip(1) {
        let centre = l.dot(&(phi_integral * (&channel.matrix * channel.set.center())));
        let evaluator = cache.evaluator(&problem.a, &channel.matrix, channel.set.shape(), h)?;
        total += centre + quadrature_of_abs_g(evaluator, l, tau)?;
    }
    Ok(total)
}

/// The cleaned roots `R_k` of `G_k` for `k = 0..steps` and the sum of what cleaning dropped,
/// `G_k = C [int_{sigma_k}^{sigma_k + h} Phi(s)' l l' Phi(s) ds] C'` with `sigma_k = tau - (k + 1) h`:
/// the Gramian of `A'` with weight `l l'` over one step, carried to each step by `Phi(h)`.
fn step_gram_roots(a: &Mat, c: &Mat, l: &Vector, h: f64, steps: usize) -> Result<(Vec<Mat>, f64)> {
    let one_step = discretize(&a.transpose(), &[l * l.transpose()], h)?;
    let phi = discretize(a, &[], h)?.phi;
    let v = one_step.gramians.into_iter().next().unwrap_or_else(|| Mat::zeros(a.nrows(), a.nrows()));
    // G for the step whose far end is j steps before tau is D_j V D_j' with D_j = C Phi(j h)',
    // carried step by step (`m x n` times `n x n`, not two `n x n` products of `Phi(j h)' V Phi(j h)`).
    let mut d = c.clone();
    let phi_t = phi.transpose();
    let mut by_age = Vec::with_capacity(steps);
    let mut dropped = 0.0;
    for _ in 0..steps {
        let (root, remainder) = clean_factor(&crate::linalg::symmetrize(&(&d * &v * d.transpose())))?;
        by_age.push(root);
        dropped += remainder;
        d = &d * &phi_t;
    }
    by_age.reverse();
    Ok((by_age, dropped))
}

/// A thin factor `F` of `G` (`F F' = G` up to what is dropped; column `i` is
/// `sqrt(lambda_i) u_i`, largest first, the columns beyond the kept rank zero) without rounding
/// noise, and a bound on what was dropped: for `|Q|_2 <= 1`,
/// `|Q G^{1/2}|_F <= |Q F|_F + sqrt(sum of dropped eigenvalues) + |dropped entries|_F`.
/// A thin factor makes the second-order cone of a rank-`r` step `m r + 1` long instead of
/// `m^2 + 1`.
fn clean_factor(g: &Mat) -> Result<(Mat, f64)> {
    let eig = sym_eigen(g)?;
    let largest = eig.eigenvalues.iter().fold(0.0_f64, |a, &x| a.max(x));
    let order = stable_order(eig.eigenvalues.as_slice(), true);
    let mut factor = Mat::zeros(g.nrows(), g.ncols());
    let mut dropped_eigen = 0.0;
    let mut column = 0;
    for i in order {
        let lambda = eig.eigenvalues[i];
        if lambda > ROOT_EIGEN_REL * largest {
            factor.set_column(column, &(eig.eigenvectors.column(i) * lambda.sqrt()));
            column += 1;
        } else {
            dropped_eigen += lambda.max(0.0);
        }
    }
    let biggest = factor.iter().fold(0.0_f64, |a, &x| a.max(x.abs()));
    let mut dropped_entries = 0.0;
    for x in factor.iter_mut() {
        if x.abs() < ROOT_ENTRY_REL * biggest {
            dropped_entries += *x * *x;
            *x = 0.0;
        }
    }
    Ok((factor, dropped_eigen.sqrt() + dropped_entries.sqrt()))
}

/// `int_0^tau |P^{1/2} B' Phi(s)' l| ds` by the exact-support quadrature (value plus error).
fn quadrature_of_abs_g(evaluator: &mut ExactSupport, l: &Vector, tau: f64) -> Result<f64> {
    let estimate = evaluator.support(l, tau)?;
    Ok(estimate.value + estimate.error)
}

/// The reach problem of `x' = A x + B u`, `u` in `E(0, P)`, from the origin: its support is the
/// integral alone.
fn bare_problem(a: &Mat, b: &Mat, p: &Mat) -> Result<ReachProblem> {
    let (n, m) = (a.nrows(), b.ncols());
    Ok(ReachProblem {
        a: a.clone(),
        initial: Ellipsoid::point(Vector::zeros(n))?,
        inputs: vec![crate::reach::InputChannel {
            matrix: b.clone(),
            set: Ellipsoid::new(Vector::zeros(m), p.clone())?,
        }],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::quadrotor::{hover_model, QuadrotorParams};
    use crate::reach::ExactSupport;

    fn quadrotor_problem() -> ReachProblem {
        let model = hover_model(&QuadrotorParams::default()).unwrap();
        let x0 = Ellipsoid::new(
            Vector::from_vec(vec![0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            Mat::identity(10, 10) * 1e-4,
        )
        .unwrap();
        let u = Ellipsoid::new(
            Vector::from_vec(vec![0.01, 1e-5, 0.0]),
            Mat::from_diagonal(&Vector::from_vec(vec![0.01, 9e-10, 9e-10])),
        )
        .unwrap();
        ReachProblem::new(&model.system(), x0, u, None).unwrap()
    }

    /// The support data at 4 s (160 steps of 25 ms) and the exact support, checked to agree
    /// with the original set (`q = 0`, `Q = I`).
    fn data_matching_exact_support(
        p: &ReachProblem,
        l: &Vector,
    ) -> (SupportData, crate::reach::SupportEstimate) {
        let (h, steps) = (0.025, 160);
        let data = support_data(p, l, h, steps).unwrap();
        let exact = ExactSupport::new(p, h, 1e-13).unwrap().support(l, h * steps as f64).unwrap();
        let with_abs = data.constant + data.abs_integral;
        assert!(
            (with_abs - exact.value).abs() <= 1e-9 * exact.value.abs().max(1.0),
            "{with_abs} vs {}",
            exact.value
        );
        (data, exact)
    }

    #[test]
    fn the_original_set_reproduces_the_exact_support() {
        let p = quadrotor_problem();
        let mut l = Vector::zeros(10);
        l[1] = 1.0; // y
                    // q = 0, Q = I is the original set: the quadrature term matches the exact support, and
                    // the per-step bound is above it by O(h^2) only.
        let (data, exact) = data_matching_exact_support(&p, &l);
        let bound = data.support_upper_bound(&Vector::zeros(3), &Mat::identity(3, 3));
        assert!(bound >= exact.value - 1e-12);
        assert!(bound - exact.value <= 1e-3 * (exact.value - data.constant));
    }

    #[test]
    fn the_step_data_skip_only_the_quadrature() {
        let p = quadrotor_problem();
        let l = Vector::from_fn(10, |i, _| if i < 3 { 0.6 - 0.3 * i as f64 } else { 0.0 }).normalize();
        let (full, steps_only) =
            (support_data(&p, &l, 0.025, 160).unwrap(), step_support_data(&p, &l, 0.025, 160).unwrap());
        assert_eq!(full.constant, steps_only.constant);
        assert_eq!(full.linear, steps_only.linear);
        assert_eq!(full.step_roots, steps_only.step_roots);
        let q_root = Mat::from_diagonal(&Vector::from_vec(vec![0.9, 0.5, 0.7]));
        assert_eq!(full.step_bound(&q_root), steps_only.step_bound(&q_root));
        // Without the quadrature the integral is the per-step bound: above it, still sound.
        assert!(steps_only.abs_integral >= full.abs_integral);
        assert!(steps_only.abs_integral <= 1.01 * full.abs_integral);
    }

    #[test]
    fn a_disturbance_enters_the_constant() {
        let mut p = quadrotor_problem();
        let g = p.inputs[0].matrix.columns(0, 2).into_owned();
        let v = Ellipsoid::new(Vector::from_vec(vec![0.002, -0.001]), Mat::identity(2, 2) * 1e-4).unwrap();
        p.inputs.push(crate::reach::InputChannel { matrix: g, set: v });
        let mut l = Vector::zeros(10);
        l[2] = 1.0; // z: the thrust column sees it
        let (data, _) = data_matching_exact_support(&p, &l);
        let without = support_data(&quadrotor_problem(), &l, 0.025, 160).unwrap();
        assert!(data.constant > without.constant + 1e-3, "the disturbance must widen the support");
    }

    #[test]
    fn moving_the_centre_moves_the_support_linearly() {
        let p = quadrotor_problem();
        let mut l = Vector::zeros(10);
        l[1] = 1.0;
        let (h, steps) = (0.025, 160);
        let data = support_data(&p, &l, h, steps).unwrap();
        // Shift the control centre by P^{1/2} q in raw units and compare exact supports.
        let q = Vector::from_vec(vec![0.3, -0.5, 0.2]);
        let root_p = psd_sqrt(p.inputs[0].set.shape()).unwrap();
        let mut shifted = p.clone();
        shifted.inputs[0].set =
            Ellipsoid::new(p.inputs[0].set.center() + &root_p * &q, p.inputs[0].set.shape().clone()).unwrap();
        let tau = h * steps as f64;
        let before = ExactSupport::new(&p, h, 1e-13).unwrap().support(&l, tau).unwrap().value;
        let after = ExactSupport::new(&shifted, h, 1e-13).unwrap().support(&l, tau).unwrap().value;
        assert!(((after - before) - data.linear.dot(&q)).abs() <= 1e-9 * (1.0 + before.abs()));
    }

    #[test]
    fn a_kept_quadrature_gives_the_same_numbers_and_only_for_its_own_problem() {
        let p = quadrotor_problem();
        let mut other = quadrotor_problem();
        other.a[(0, 3)] *= 2.0;
        let mut cache = QuadratureCache::default();
        for (problem, l0, steps) in [(&p, 0.6, 160), (&p, -0.3, 90), (&other, 0.6, 160), (&p, 0.8, 40)] {
            let mut l = Vector::zeros(10);
            l[0] = l0;
            l[1] = 0.8;
            let kept = support_data_cached(problem, &l, 0.025, steps, &mut cache).unwrap();
            assert_eq!(kept, support_data(problem, &l, 0.025, steps).unwrap());
        }
        // One evaluator per problem, reused for the other directions and times.
        assert_eq!(cache.evaluators.len(), 2);
    }

    /// The per-step bounds of `data` and `merged` at 50 random `Q` with `|Q|_2 <= 1`.
    fn bounds_at_random_shapes(data: &SupportData, merged: &SupportData) -> Vec<(f64, f64)> {
        let mut rng = crate::reach::directions::SplitMix64(3);
        (0..50)
            .map(|_| {
                let a = Mat::from_fn(3, 3, |_, _| rng.normal());
                let q = &a * a.transpose();
                let q = &q / q.norm();
                (data.step_bound(&q), merged.step_bound(&q))
            })
            .collect()
    }

    #[test]
    fn merged_steps_keep_the_bound_sound_and_close() {
        let p = quadrotor_problem();
        // With a vertical part, thrust and tilt shape g(s) with different time profiles: the
        // roots turn, and runs merge by Cauchy–Schwarz.
        let mut l = Vector::zeros(10);
        l[0] = 0.6;
        l[2] = 0.8;
        let data = support_data(&p, &l, 0.025, 160).unwrap();
        let merged = data.merged(1e-3, 16).unwrap();
        assert!(data.step_roots.iter().any(|r| rank_one_column(r).is_none()));
        assert!(merged.step_roots.len() < data.step_roots.len() / 2, "{}", merged.step_roots.len());
        assert!(merged.step_roots.len() > 10, "{}", merged.step_roots.len());
        let identity = Mat::identity(3, 3);
        assert!(merged.step_bound(&identity) <= (1.0 + 1e-3) * data.step_bound(&identity));
        for (fine, coarse) in bounds_at_random_shapes(&data, &merged) {
            assert!(coarse >= fine * (1.0 - 1e-12), "{coarse} < {fine}");
            assert!(coarse <= fine * 1.05, "{coarse} vs {fine}");
        }
    }

    #[test]
    fn parallel_rank_one_steps_merge_into_one_cone_without_loss() {
        let p = quadrotor_problem();
        // Horizontal: only the two tilt channels, with one time profile, so g(s) keeps its
        // direction and every step's root is a multiple of one vector.
        let mut l = Vector::zeros(10);
        l[0] = 0.6;
        l[1] = 0.8;
        let data = support_data(&p, &l, 0.025, 160).unwrap();
        let merged = data.merged(1e-3, 16).unwrap();
        assert_eq!(merged.step_roots.len(), 1);
        assert!(merged.step_remainder - data.step_remainder <= 1e-9 * data.step_bound(&Mat::identity(3, 3)));
        for (fine, coarse) in bounds_at_random_shapes(&data, &merged) {
            assert!(coarse >= fine * (1.0 - 1e-12), "{coarse} < {fine}");
            assert!(coarse <= fine * (1.0 + 1e-9), "{coarse} vs {fine}");
        }
        // A turn of 1e-6 (far above COLLINEAR_REL) at every other step stops the exact runs.
        let mut turned = data.clone();
        for r in turned.step_roots.iter_mut().skip(1).step_by(2) {
            r[(0, 0)] += 1e-6 * r.norm();
        }
        assert!(turned.merged(1e-3, 16).unwrap().step_roots.len() > 10);
    }

    #[test]
    fn step_bound_halves_its_gap_quadratically() {
        let p = quadrotor_problem();
        let mut l = Vector::zeros(10);
        l[0] = 0.6;
        l[1] = 0.8;
        let coarse = support_data(&p, &l, 0.05, 80).unwrap();
        let fine = support_data(&p, &l, 0.025, 160).unwrap();
        let exact = coarse.abs_integral;
        let q = Mat::identity(3, 3);
        let gap_coarse = coarse.step_bound(&q) - exact;
        let gap_fine = fine.step_bound(&q) - exact;
        assert!(gap_fine >= 0.0 && gap_coarse / gap_fine >= 3.0, "{gap_coarse} {gap_fine}");
    }
}
