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

use super::lanes::{clamped, Packing};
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
    /// An upper bound of each part's negative part, `max(0, -lambda_min)`, `[j][i]`: reduced
    /// in floating point, a part can be slightly indefinite, and the anchored sums' bounds hold
    /// for forms that are not negative ([`negative_part`]).
    negative: Vec<f64>,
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
        let negative = parts.chunks_exact(packing.len().max(1)).map(|p| negative_part(p, &packing)).collect();
        SubspaceBound {
            packing,
            channels: parts_of_steps.len(),
            steps,
            parts,
            initial: initial.clone(),
            negative,
        }
    }

    /// Steps covered: [`Self::half_width`] takes at most this many.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `half_width_upper_bound(initial_shape, V y, steps)` for `steps <= self.steps()`.
    pub fn half_width(&self, y: &[f64], steps: usize) -> f64 {
        let sums = self.anchored(y, &[steps]);
        sums.sums[0] + sums.sums[1]
    }
}

/// The per-step sum of [`SubspaceBound::half_width`] along an anchor direction `y_a`, with the
/// prefix sums that bound it along any other `y` at a few step counts (the marks), in `O(r^2)`:
/// the verifier's directions move little from one sample to the next, and summing every step
/// again at every sample made its cost grow with `samples^2 * substeps`.
///
/// With the weights `w_j = sqrt(y_a' P_j y_a)` of the terms `P_j` (the reduced `h W_i` of each
/// step), `W = sum w_j` and `H = sum P_j / w_j`, Cauchy–Schwarz gives, for every `y`,
/// `sum_j sqrt(y' P_j y) <= sqrt(W y' H y)` (equal at `y = y_a`), and the terms' supporting
/// planes at `y_a` give `sum_j sqrt(y' P_j y) >= |y' H y_a|`. Terms that vanish along `y_a`
/// are bounded together, `sqrt(N y' R y)` with `R` their sum and `N` their count. Both upper
/// bounds also carry the terms' negative parts `nu_j` (`y' P_j y >= -nu_j |y|^2`; the sum
/// takes each term's root of at least 0): `+ (sum nu_j / w_j) |y|^2` and `+ (sum nu_j) |y|^2`
/// under the roots.
#[derive(Debug, Clone)]
pub struct AnchoredSums {
    anchor: Vec<f64>,
    marks: Vec<usize>,
    /// Per mark `[W, sqrt(y_a' V' Phi^s X0 Phi^s' V y_a), N, sum nu_j / w_j, sum nu_j (vanishing
    /// terms), H (packed), R (packed)]`.
    sums: Vec<f64>,
}

impl AnchoredSums {
    fn at(&self, steps: usize) -> Option<&[f64]> {
        let width = self.sums.len() / self.marks.len().max(1);
        let m = self.marks.iter().position(|&mark| mark == steps)?;
        Some(&self.sums[m * width..(m + 1) * width])
    }
}

impl SubspaceBound {
    /// The anchored sums along `y` at the step counts `marks` (strictly ascending, at most
    /// [`Self::steps`]): one pass over the steps up to the last mark.
    pub fn anchored(&self, y: &[f64], marks: &[usize]) -> AnchoredSums {
        let np = self.packing.len();
        let products = self.products(y, y);
        let root = |m: &[f64]| clamped(dot(m, &products)).sqrt();
        // As stored per mark (see `AnchoredSums::sums`).
        let mut running = vec![0.0; 5 + 2 * np];
        let mut negative = self.negative.iter();
        let mut sums = Vec::with_capacity(marks.len() * running.len());
        let mut steps = self.parts.chunks_exact((self.channels * np).max(1));
        let mut next = 0;
        for j in 0..=marks.last().copied().unwrap_or(0) {
            if marks.get(next) == Some(&j) {
                next += 1;
                running[1] = root(&self.initial[j * np..(j + 1) * np]);
                sums.extend_from_slice(&running);
            }
            let Some(step) = steps.next() else { continue };
            // Each step's roots summed from -0.0, the steps from 0.0: the order the sum has
            // always had, so that the certificates keep their bits.
            let mut step_sum = -0.0;
            for p in step.chunks_exact(np.max(1)) {
                let root = root(p);
                step_sum += root;
                let (into, weight, nu) = if root > 0.0 { (5, root, 3) } else { (5 + np, 1.0, 4) };
                if root == 0.0 && p.iter().any(|&v| v != 0.0) {
                    running[2] += 1.0;
                }
                running[nu] += negative.next().copied().unwrap_or(0.0) / weight;
                running[into..into + np].iter_mut().zip(p).for_each(|(s, p)| *s += p / weight);
            }
            running[0] += step_sum;
        }
        AnchoredSums { anchor: y.to_vec(), marks: marks.to_vec(), sums }
    }

    /// Bounds `(lower, upper)` of [`Self::half_width`]`(y, steps)` from `sums` at one of its
    /// marks. The upper one is sound (its rounding covered outwards); the lower one is for
    /// deciding that the exact value cannot help, not for certificates.
    pub fn bracket(&self, sums: &AnchoredSums, y: &[f64], steps: usize) -> Option<(f64, f64)> {
        let np = self.packing.len();
        let at = sums.at(steps)?;
        if !at.iter().all(|x| x.is_finite()) {
            // Parts that overflowed (powers of an unstable `Phi`): no bound but the trivial one.
            return Some((0.0, f64::INFINITY));
        }
        let (w, vanishing, h, r) = (at[0], at[2], &at[5..5 + np], &at[5 + np..]);
        let products = self.products(y, y);
        let quad = |m: &[f64]| clamped(dot(m, &products));
        let initial = quad(&self.initial[steps * np..(steps + 1) * np]).sqrt();
        let length = dot(y, y);
        let upper = (w * clamped(dot(h, &products) + at[3] * length)).sqrt()
            + (vanishing * clamped(dot(r, &products) + at[4] * length)).sqrt();
        let lower = dot(h, &self.products(y, &sums.anchor)).abs();
        // Each of the `steps * channels` terms and each sum of them rounds by a few ulps of the
        // total (the negative parts keep every term's share non-negative).
        let slack = 4.0 * (steps * self.channels + 4) as f64 * f64::EPSILON;
        Some((lower * (1.0 - slack) + initial, upper * (1.0 + slack) + initial))
    }

    /// The packed products of `y` and `z` whose dot product with a packed `M` is `y' M z`
    /// (with `z = y` the products of [`super::lanes::with_nonzero_products`], and zeros where those skip an
    /// entry: the same sums).
    fn products(&self, y: &[f64], z: &[f64]) -> Vec<f64> {
        let product = |(i, j): (usize, usize)| if i == j { y[i] * z[i] } else { y[i] * z[j] + y[j] * z[i] };
        self.packing.entries.iter().map(|&e| product(e)).collect()
    }
}

/// An upper bound of `max(0, -lambda_min(P))` for `P` packed, symmetric (`r <= 3`): with a
/// margin for rounding of `16 r^2` ulps of its largest entry, 0 where an `L D L'` factorisation
/// has positive pivots, else from its eigenvalues.
fn negative_part(p: &[f64], packing: &Packing) -> f64 {
    let r = packing.n;
    let scale = p.iter().fold(0.0_f64, |a, &x| a.max(x.abs()));
    let margin = 16.0 * (r * r) as f64 * f64::EPSILON * scale;
    let least = if positive_pivots(p, packing) {
        0.0
    } else {
        let m = Mat::from_fn(r, r, |i, j| p[packing.full_to_packed[j * r + i]]);
        crate::linalg::sym_eigen(&m).map_or(-scale * r as f64, |e| e.eigenvalues.min())
    };
    (-least).max(0.0) + margin
}

/// Whether `P` (packed) has an `L D L'` factorisation with every pivot positive.
fn positive_pivots(p: &[f64], packing: &Packing) -> bool {
    let r = packing.n;
    let at = |i: usize, j: usize| p[packing.full_to_packed[j * r + i]];
    let (mut l, mut d) = (vec![0.0; r * r], vec![0.0; r]);
    for j in 0..r {
        let mut pivot = at(j, j);
        for k in 0..j {
            pivot -= l[j * r + k] * l[j * r + k] * d[k];
        }
        // NaN fails too.
        if pivot.is_nan() || pivot <= 0.0 {
            return false;
        }
        d[j] = pivot;
        for i in j + 1..r {
            let mut v = at(i, j);
            for k in 0..j {
                v -= l[i * r + k] * l[j * r + k] * d[k];
            }
            l[i * r + j] = v / pivot;
        }
    }
    true
}

/// `sum_e a_e b_e`, summed from -0.0 as [`super::lanes::sparse_dot`] sums.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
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
        for (propagator, x0, basis, steps) in paper_subspaces(0) {
            let bound = SubspaceBound::new(&propagator, &x0, &basis, steps);
            assert_eq!(bound.steps(), steps);
            for (t, s) in [(0, 0), (1, 1), (2, steps / 3), (3, steps)] {
                let y: Vec<f64> = (0..basis.ncols()).map(|i| ((i + t) as f64 * 1.3).sin() + 0.2).collect();
                let l = &basis * Vector::from_column_slice(&y);
                let full = propagator.half_width_upper_bound(&x0, &l, s);
                let reduced = bound.half_width(&y, s);
                assert!(
                    (reduced - full).abs() <= 1e-12 * full.abs().max(1e-300),
                    "{s} steps: {reduced} vs {full}"
                );
            }
        }
    }

    /// Aircraft `index`'s propagator, initial shape, position basis and its image under `A'`,
    /// with the step count, in both paper scenarios at 40 samples (the fixed-wing's has two
    /// steps per sample).
    fn paper_subspaces(index: usize) -> Vec<(Propagator, Mat, Mat, usize)> {
        let mut out = Vec::new();
        for text in [
            include_str!("../../scenarios/quadrotor-pair.json"),
            include_str!("../../scenarios/fixedwing-pair.json"),
        ] {
            let mut s = parse_scenario(text).unwrap();
            s.samples = 40;
            let prepared = prepare(&s).unwrap();
            let a = &prepared.aircraft[index];
            let steps = prepared.grid.total_steps();
            let n = a.problem.state_dim();
            let axes = &a.model.position_axes;
            let position = Mat::from_fn(n, axes.len(), |i, c| if i == axes[c] { 1.0 } else { 0.0 });
            let rates = a.problem.a.transpose() * &position;
            for basis in [position, rates] {
                let propagator = Propagator::new(&a.problem, prepared.grid.step()).unwrap();
                out.push((propagator, a.problem.initial.shape().clone(), basis, steps));
            }
        }
        out
    }

    /// `half_width` written out: each step's roots (of products formed as `with_nonzero_products`
    /// forms them) summed from -0.0, the steps from 0.0, then the initial set's root.
    fn summed_step_by_step(bound: &SubspaceBound, y: &[f64], steps: usize) -> f64 {
        let np = bound.packing.len();
        let quad = |m: &[f64]| {
            let mut q = 0.0;
            for (&(i, j), m) in bound.packing.entries.iter().zip(m) {
                q += m * if i == j { y[i] * y[i] } else { 2.0 * y[i] * y[j] };
            }
            clamped(q).sqrt()
        };
        let mut sum = 0.0;
        for step in bound.parts.chunks_exact(bound.channels * np).take(steps) {
            let mut step_sum = -0.0;
            for p in step.chunks_exact(np) {
                step_sum += quad(p);
            }
            sum += step_sum;
        }
        sum + quad(&bound.initial[steps * np..(steps + 1) * np])
    }

    /// The anchored sums give `half_width` along their anchor bit for bit at every mark, and
    /// bracket it along other directions, near and far; the upper bound along the anchor is
    /// the exact one but for its rounding slack.
    #[test]
    fn anchored_sums_are_exact_along_the_anchor_and_bracket_the_bound_elsewhere() {
        for (propagator, x0, basis, steps) in paper_subspaces(1) {
            let bound = SubspaceBound::new(&propagator, &x0, &basis, steps);
            let r = basis.ncols();
            let anchor: Vec<f64> = (0..r).map(|i| (i as f64 * 0.7).cos()).collect();
            let marks = [0, 1, steps / 2, steps - 1, steps];
            let sums = bound.anchored(&anchor, &marks);
            assert_eq!(bound.bracket(&sums, &anchor, 2), None, "2 is not a mark");
            for &m in &marks {
                let exact = bound.half_width(&anchor, m);
                assert_eq!(exact.to_bits(), summed_step_by_step(&bound, &anchor, m).to_bits());
                let (lower, upper) = bound.bracket(&sums, &anchor, m).unwrap();
                assert!(lower <= exact && exact <= upper, "{m}: {lower} {exact} {upper}");
                assert!(upper - lower <= 1e-9 * exact.max(1e-300), "{m}: {lower} {exact} {upper}");
                for (t, scale) in [(1, 1e-3), (2, 0.1), (3, 1.0), (4, 10.0)] {
                    let y: Vec<f64> =
                        (0..r).map(|i| anchor[i] + scale * ((i * 7 + t) as f64 * 1.9).sin()).collect();
                    let exact = bound.half_width(&y, m);
                    let (lower, upper) = bound.bracket(&sums, &y, m).unwrap();
                    assert!(lower <= exact && exact <= upper, "{m} {scale}: {lower} {exact} {upper}");
                }
            }
        }
    }

    /// A bound of two-by-two parts, one per step, their negative parts computed as
    /// [`SubspaceBound::with_powers`] computes them.
    fn two_by_two(parts: &[[f64; 3]]) -> SubspaceBound {
        let packing = Packing::new(2);
        let parts: Vec<f64> = parts.iter().flatten().copied().collect();
        let negative = parts.chunks_exact(3).map(|p| negative_part(p, &packing)).collect();
        let steps = parts.len() / 3;
        SubspaceBound { packing, channels: 1, steps, parts, initial: vec![0.0; 3 * (steps + 1)], negative }
    }

    /// Terms that vanish along the anchor (the second and third steps', along `y_a = e_1`) are
    /// bounded together, not dropped: along `e_2` the upper bound is the Cauchy–Schwarz bound
    /// of their roots, `sqrt(2 (4 + 9)) >= 2 + 3`, but for the parts' rounding margins.
    #[test]
    fn terms_that_vanish_along_the_anchor_still_count_elsewhere() {
        let bound = two_by_two(&[[1.0, 0.0, 0.0], [0.0, 0.0, 4.0], [0.0, 0.0, 9.0]]);
        let sums = bound.anchored(&[1.0, 0.0], &[3]);
        assert_eq!(bound.half_width(&[1.0, 0.0], 3), 1.0);
        let (lower, upper) = bound.bracket(&sums, &[0.0, 1.0], 3).unwrap();
        assert_eq!(bound.half_width(&[0.0, 1.0], 3), 5.0);
        // The first term's rounding margin (`16 r^2` ulps, inside a root) adds about 1e-7.
        assert!(lower <= 5.0 && 5.0 <= upper && (upper - 26f64.sqrt()).abs() < 1e-6, "{lower} {upper}");
    }

    /// A part that rounding left slightly indefinite (`diag(a, -1e-16)`), with a weight `a`
    /// along the anchor as small as 1e-36: its negative part divided by that weight would
    /// otherwise cancel the other term's `y' I y` and put the upper bound at 0, below the sum
    /// it bounds (1, the second term's root; the first's is clamped at 0).
    #[test]
    fn slightly_indefinite_parts_keep_the_upper_bound_above_the_sum() {
        for a in [1e-20, 1e-30, 1e-36] {
            let bound = two_by_two(&[[a, 0.0, -1e-16], [1.0, 0.0, 1.0]]);
            let sums = bound.anchored(&[1.0, 0.0], &[2]);
            let exact = bound.half_width(&[0.0, 1.0], 2);
            assert_eq!(exact, 1.0);
            let (lower, upper) = bound.bracket(&sums, &[0.0, 1.0], 2).unwrap();
            assert!(lower <= exact && exact <= upper, "a = {a}: {lower} {exact} {upper}");
        }
        // The negative part of a definite part is its rounding margin alone; of an indefinite
        // one at least its least eigenvalue's magnitude.
        let packing = Packing::new(2);
        assert!(negative_part(&[1.0, 0.5, 1.0], &packing) < 1e-13);
        assert!(negative_part(&[1.0, 0.0, -1e-16], &packing) >= 1e-16);
        assert!(negative_part(&[1.0, 2.0, 1.0], &packing) >= 1.0);
    }

    /// An overflowed part, vanishing along the anchor, gives no finite upper bound (its root
    /// along the anchor is clamped to 0, so it would otherwise drop out of the sums).
    #[test]
    fn overflowed_parts_give_an_infinite_upper_bound() {
        let bound = two_by_two(&[[1.0, 0.0, 0.0], [f64::INFINITY, 0.0, -f64::INFINITY]]);
        let sums = bound.anchored(&[1.0, 1.0], &[2]);
        assert_eq!(bound.bracket(&sums, &[0.0, 1.0], 2), Some((0.0, f64::INFINITY)));
    }
}
