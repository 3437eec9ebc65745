//! A sound bound on how far a reach set's support can grow between two samples.
//!
//! For `t = t_j + delta`, `0 <= delta <= Delta` (the sample step), the deviation reach set obeys
//! `R(t) = Phi(delta) R(t_j) ⊕ S(delta)` with `S(delta) = { int_0^delta Phi(delta - s) sum_i B_i u_i(s) ds }`,
//! and the world set adds the steady trajectory `x*(t) = x*(t_j) + delta dx*/dt`. Expanding
//! `Phi(s)' = sum_k s^k A'^k / k!` and using that support functions are sublinear:
//!
//! `rho(l | R_w(t)) <= rho(l | R_w(t_j)) + growth_j(l)`, with
//!
//! `growth_j(l) = Delta [<l, dx*/dt>]+ + sum_{k=1..K} Delta^k / k! [rho(A'^k l | R(t_j))]+ + rem_x`
//! `            + sum_i sum_{k=0..K-1} Delta^{k+1} / (k+1)! [rho(B_i' A'^k l | U_i)]+ + rem_u`,
//!
//! (`[x]+ = max(x, 0)`; `rho(. | R(t_j))` from the outer tube: the rigorous per-step bound for
//! `k = 1`, the external ellipsoids, each an outer set, for higher orders). The
//! tails are bounded in the scaled coordinates `y = D^{-1} x`, `D` diagonal and positive (any `D`
//! is sound; one that balances the state's units makes the bound tight):
//! with `Ã = D^{-1} A D`, `x = |Ã|_F Delta`, `tail_K(x) = e^x - sum_{k<=K} x^k / k!`,
//!
//! `rem_x = tail_K(x) |D l| max_{x in R(t_j)} |D^{-1} x|`,
//! `rem_u = Delta tail_{K-1}(x) |D l| sum_i |D^{-1} B_i|_F max_{u in U_i} |u|`.
//!
//! `K` is the least order whose tail factor is below `TAIL_TOLERANCE` (1e-12), at most [`MAX_ORDER`].
//! The first term, `Delta rho(A' l | R(t_j))`, is "speed times step"; the others are of higher
//! order in `Delta`.

use crate::dynamics::LinearizedModel;
use crate::linalg::{sqrt_quad_form, Mat, Vector};
use crate::reach::{ReachProblem, ReachTube};
use reachguard_kernels::lanes::{clamped, least_clamped_diagonal, SparseRows};

/// Largest Taylor order `K`.
pub const MAX_ORDER: usize = 12;
/// Stop raising `K` once `tail_K(x)` is below this.
const TAIL_TOLERANCE: f64 = 1e-12;
/// Scale entries below this fraction of the largest are raised to it (keeps `D^{-1}` finite).
const SCALE_FLOOR_REL: f64 = 1e-9;

/// The per-aircraft data of the bound.
#[derive(Debug, Clone)]
pub struct IntervalBound {
    delta: f64,
    order: usize,
    /// `A'`, its zeros skipped.
    a_t: SparseRows,
    scale: Vector,
    state_tail: f64,
    input_tail: f64,
    trim_rate: Vector,
    channels: Vec<Channel>,
    scaled_radius: Vec<f64>,
}

#[derive(Debug, Clone)]
struct Channel {
    /// `B_i'`, its zeros skipped.
    b_t: SparseRows,
    center: Vector,
    shape: Mat,
    /// `|D^{-1} B_i|_F max_{u in U_i} |u|`.
    tail_weight: f64,
}

impl IntervalBound {
    /// The bound for `tube` of `problem` (deviation coordinates) on `model`'s steady trajectory.
    pub fn new(problem: &ReachProblem, model: &LinearizedModel, tube: &ReachTube) -> Self {
        let n = tube.n;
        let least_variances = least_variances(tube);
        let scale = state_scale(tube, &least_variances);
        let scaled_a = Mat::from_fn(n, n, |i, j| problem.a[(i, j)] * scale[j] / scale[i]);
        let delta = tube.grid.sample_step();
        let x = scaled_a.norm() * delta;
        let order = (1..=MAX_ORDER).find(|&k| tail(x, k) <= TAIL_TOLERANCE).unwrap_or(MAX_ORDER);
        let channels = problem
            .inputs
            .iter()
            .map(|c| {
                let scaled_b =
                    Mat::from_fn(c.matrix.nrows(), c.matrix.ncols(), |i, j| c.matrix[(i, j)] / scale[i]);
                let max_norm = c.set.center().norm() + c.set.shape().trace().max(0.0).sqrt();
                Channel {
                    b_t: SparseRows::new(&c.matrix.transpose()),
                    center: c.set.center().clone(),
                    shape: c.set.shape().clone(),
                    tail_weight: scaled_b.norm() * max_norm,
                }
            })
            .collect();
        let scaled_radius = scaled_radii(tube, &scale, &least_variances);
        IntervalBound {
            delta,
            order,
            a_t: SparseRows::new(&problem.a.transpose()),
            scale,
            state_tail: tail(x, order),
            input_tail: tail(x, order - 1),
            trim_rate: model.trim_rate.clone(),
            channels,
            scaled_radius,
        }
    }

    /// The Taylor order `K` in use.
    pub fn order(&self) -> usize {
        self.order
    }

    /// `A' l`: the direction of the first-order term of [`Self::growth`].
    pub fn first_order_direction(&self, l: &Vector) -> Vector {
        let mut power = Vector::zeros(l.len());
        self.a_t.mul_slice(power.as_mut_slice(), l.as_slice());
        power
    }

    /// `growth_j(l)`: how much `rho(l | R_w(t))` can exceed `rho(l | R_w(t_j))` for
    /// `t in [t_j, t_j + Delta]`. `l` is a state-space direction. With `rigorous_half_width`,
    /// the rigorous per-step bound of the half-width of `R(t_j)` along
    /// [`Self::first_order_direction`] (`A' l`), the first-order term uses it as well as the
    /// externals (tighter; the caller computes it, with [`crate::reach::SubspaceBound`] or
    /// [`ReachTube::support_upper_bound`]).
    pub fn growth(&self, tube: &ReachTube, l: &Vector, j: usize, rigorous_half_width: Option<f64>) -> f64 {
        self.growth_terms(tube, l, j).total(rigorous_half_width)
    }

    /// The terms of [`Self::growth`], for its value with and without the rigorous half-width
    /// from one evaluation ([`GrowthTerms::total`]).
    pub fn growth_terms(&self, tube: &ReachTube, l: &Vector, j: usize) -> GrowthTerms {
        let delta = self.delta;
        let mut terms = GrowthTerms {
            head: delta * clamped(l.dot(&self.trim_rate)),
            first_known: false,
            first_coefficient: 0.0,
            first_external: 0.0,
            first_centre: 0.0,
            rest: Vec::with_capacity(self.order * (self.channels.len() + 1) + 2),
        };
        // power = A'^k l; coefficient = Delta^k / k!. The buffers are reused over the orders: the
        // verifier calls this at every sample, for every candidate direction.
        let mut power = l.clone();
        let mut next = Vector::zeros(l.len());
        let mut inputs: Vec<Vector> = self.channels.iter().map(|c| Vector::zeros(c.center.len())).collect();
        let mut coefficient = 1.0;
        // The external that bounds the first order best, for the higher ones.
        let mut tightest = 0;
        for k in 0..self.order {
            // Inputs: Delta^{k+1} / (k+1)! [rho(B' A'^k l | U)]+.
            let input_coefficient = coefficient * delta / (k + 1) as f64;
            for (c, v) in self.channels.iter().zip(&mut inputs) {
                c.b_t.mul_slice(v.as_mut_slice(), power.as_slice());
                terms.add(input_coefficient * clamped(v.dot(&c.center) + sqrt_quad_form(&c.shape, v)));
            }
            self.a_t.mul_slice(next.as_mut_slice(), power.as_slice());
            std::mem::swap(&mut power, &mut next);
            coefficient = input_coefficient;
            // The first-order term ("speed times step") dominates: give it the best bound (the
            // least external support, with the rigorous per-step one too if asked for). The
            // higher orders carry `Delta^k / k!`: any one external (each is an outer set) bounds
            // them soundly, and the first order's tightest costs one quadratic form instead of `D`.
            if k == 0 {
                let (external, d) = tube.least_external_support(&power, j);
                tightest = d;
                terms.first_known = true;
                terms.first_coefficient = coefficient;
                terms.first_external = external;
                terms.first_centre = power.dot(&tube.centers[j]);
            } else {
                let support = power.dot(&tube.centers[j]) + tube.external_half_width(tightest, j, &power);
                terms.add(coefficient * clamped(support));
            }
        }
        let scaled_l = l.component_mul(&self.scale).norm();
        terms.add(self.state_tail * scaled_l * self.scaled_radius[j]);
        terms.add(
            delta * self.input_tail * scaled_l * self.channels.iter().map(|c| c.tail_weight).sum::<f64>(),
        );
        terms
    }
}

/// The terms of `growth_j(l)` ([`IntervalBound::growth_terms`]), kept so that its value with the
/// rigorous first-order half-width and without it come from one evaluation: they differ in one
/// term, and [`Self::total`] adds every term in the order [`IntervalBound::growth`] always has
/// (the same bits).
#[derive(Debug, Clone)]
pub struct GrowthTerms {
    /// The sum of the terms before the first-order support term (the trim rate's, and the
    /// inputs' of order 0 if it has any).
    head: f64,
    /// Whether the first-order support term has been evaluated (terms go to `rest` after it).
    first_known: bool,
    /// `Delta`, the coefficient of the first-order support term.
    first_coefficient: f64,
    /// The least external support of `A' l`.
    first_external: f64,
    /// `<A' l, c_j>`.
    first_centre: f64,
    /// The terms after it, in order (higher orders, then the two tails).
    rest: Vec<f64>,
}

impl GrowthTerms {
    /// Adds a term: to the head until the first-order support is known, after it to the rest.
    fn add(&mut self, term: f64) {
        if !self.first_known {
            self.head += term;
        } else {
            self.rest.push(term);
        }
    }

    /// `growth_j(l)`, with the first-order support also bounded by `<A' l, c_j>` plus
    /// `rigorous_half_width` if given.
    pub fn total(&self, rigorous_half_width: Option<f64>) -> f64 {
        let support = match rigorous_half_width {
            Some(half_width) => self.first_external.min(self.first_centre + half_width),
            None => self.first_external,
        };
        let mut total = self.head + self.first_coefficient * clamped(support);
        for term in &self.rest {
            total += term;
        }
        total
    }
}

/// `e^x - sum_{k<=order} x^k / k!` (non-negative for `x >= 0`), summed from the tail so that it
/// does not cancel.
fn tail(x: f64, order: usize) -> f64 {
    let mut term = 1.0;
    for k in 1..=order {
        term *= x / k as f64;
    }
    // term = x^order / order!; sum the series beyond it until it no longer changes.
    let mut sum = 0.0;
    let mut k = order;
    loop {
        k += 1;
        term *= x / k as f64;
        let next = sum + term;
        if next == sum || k > order + 1000 {
            return next;
        }
        sum = next;
    }
}

/// Per sample and state, the least of the externals' variances `max(X_d,ii, 0)` over the
/// directions, flat `[sample][state]` (`+inf` for a tube without directions). Read from each
/// sample's lane blocks, a diagonal entry's lanes at a time (a quadrotor tube's external shapes
/// are 1.2 MB, their diagonals 10 of each shape's 23 stored entries).
fn least_variances(tube: &ReachTube) -> Vec<f64> {
    let n = tube.n;
    let diagonal = tube.diagonal_slots();
    let mut least = vec![f64::INFINITY; tube.sample_count() * n];
    for (k, out) in least.chunks_exact_mut(n.max(1)).enumerate() {
        least_clamped_diagonal(tube.external_sample_blocks(k), &diagonal, out);
    }
    least
}

/// `D`: per state, the largest `|c_i| + half-width_i` over the samples (half-width from the
/// external with the least extent along `e_i`), floored so that `D^{-1}` stays finite.
fn state_scale(tube: &ReachTube, least_variances: &[f64]) -> Vector {
    let n = tube.n;
    let mut scale = Vector::zeros(n);
    for k in 0..tube.sample_count() {
        for i in 0..n {
            // sqrt is increasing: the root of the least variance is the least root.
            let half_width = least_variances[k * n + i].sqrt();
            let half_width = if half_width.is_finite() { half_width } else { 0.0 };
            scale[i] = f64::max(scale[i], tube.centers[k][i].abs() + half_width);
        }
    }
    let largest = scale.max();
    let floor = if largest > 0.0 { largest * SCALE_FLOOR_REL } else { 1.0 };
    scale.map(|s| s.max(floor))
}

/// Per sample `k`, `max_{x in R(t_k)} |D^{-1} x| <= |D^{-1} c_k| + sqrt(sum_i v_ki / s_i^2)` with
/// `v_ki = min_d max(X_d,ii, 0)` the least variances: the reach set lies in every external, so
/// its `i`-th coordinate strays from `c_k,i` by at most the least of their half-widths along it
/// (no more than any one external's whole spread, `min_d sqrt(tr(D^{-1} X_d D^{-1}))`, and no
/// second pass over the shapes). `+inf` variances (a tube without directions) count as 0.
fn scaled_radii(tube: &ReachTube, scale: &Vector, least_variances: &[f64]) -> Vec<f64> {
    let n = tube.n;
    (0..tube.sample_count())
        .map(|k| {
            let mut spread = -0.0;
            for i in 0..n {
                spread += least_variances[k * n + i] / (scale[i] * scale[i]);
            }
            let spread = if spread.is_finite() { spread.sqrt() } else { 0.0 };
            tube.centers[k].component_div(scale).norm() + spread
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_matches_the_exponential() {
        for &x in &[0.0_f64, 0.01, 0.3, 1.0, 3.0] {
            for order in 0..6 {
                let partial: f64 =
                    (0..=order).map(|k| x.powi(k as i32) / (1..=k).product::<usize>() as f64).sum();
                let expected = x.exp() - partial;
                let t = tail(x, order);
                assert!(t >= 0.0);
                assert!((t - expected).abs() <= 1e-12 * x.exp(), "x {x} order {order}: {t} vs {expected}");
            }
        }
    }

    /// The scaled radius from the least variances: never above the bound of any one external
    /// (the previous form, `min_d sqrt(tr(D^{-1} X_d D^{-1}))`), never below the centre's part.
    #[test]
    fn the_scaled_radius_is_within_the_single_external_bound() {
        use crate::scenario::{parse_scenario, prepare};
        let s = parse_scenario(include_str!("../../scenarios/quadrotor-pair.json")).unwrap();
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let tube = &crate::solve::compute_outer_tubes(&prepared, &prepared.aircraft).unwrap()[0];
        let bound = IntervalBound::new(&a.problem, &a.model, tube);
        let mut tighter = 0;
        for k in 0..tube.sample_count() {
            let centre = tube.centers[k].component_div(&bound.scale).norm();
            let single = (0..tube.direction_count)
                .map(|d| {
                    let x = tube.external_ellipsoid(d, k);
                    let spread: f64 =
                        (0..tube.n).map(|i| x.shape()[(i, i)].max(0.0) / bound.scale[i].powi(2)).sum();
                    spread.sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            let radius = bound.scaled_radius[k];
            assert!(radius >= centre && radius <= centre + single * (1.0 + 1e-12), "sample {k}");
            tighter += usize::from(radius < centre + single * (1.0 - 1e-9));
        }
        assert!(tighter > 0, "the least variances should beat one external at some sample");
    }
}
