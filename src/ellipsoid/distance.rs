//! Euclidean distance between two ellipsoids with a two-sided certificate, or a witness that
//! they intersect. The primal (feasible point pairs) gives upper bounds, the dual (a separating
//! direction evaluated with exact support functions) gives lower bounds, so a `Separated` answer
//! is a proof, not an estimate.

use super::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{sym_eigen, Mat, Vector};

/// Iteration cap of the projected-gradient loop: a distance query must never hang.
const MAX_ITER: usize = 20_000;
/// Stop as `Separated` once `upper - lower <= GAP_REL * scale`.
const GAP_REL: f64 = 1e-9;
/// Stop as `Intersecting` once `upper <= TOUCH_REL * scale`.
const TOUCH_REL: f64 = 1e-10;
/// After the cap, accept `Intersecting` only if `upper <= CAP_TOUCH_REL * scale`.
const CAP_TOUCH_REL: f64 = 1e-6;
/// Allowance, in units of `f64::EPSILON * scale`, subtracted from every lower bound so that
/// rounding in `<l, c2 - c1> - |S1 l| - |S2 l|` cannot turn a touching pair into a "certificate".
const ROUNDING_ULPS: f64 = 64.0;

/// Outcome of [`Ellipsoid::distance`].
#[derive(Debug, Clone, PartialEq)]
pub enum Proximity {
    /// The sets are disjoint: `0 < lower <= dist <= upper`. The unit `direction` certifies
    /// `lower <= min over other of <l, x> - max over self of <l, x>` (`lower` includes a small
    /// rounding allowance). `point_self` lies in self and `point_other` in other, with
    /// `|point_self - point_other| = upper`.
    Separated {
        /// Certified lower bound on the distance (positive).
        lower: f64,
        /// Distance between the witness points, an upper bound on the distance.
        upper: f64,
        /// Unit separating direction, pointing from self towards other.
        direction: Vector,
        /// A point of self.
        point_self: Vector,
        /// A point of other, `upper` away from `point_self`.
        point_other: Vector,
    },
    /// The sets intersect (up to `gap`): `point_self` in self and `point_other` in other with
    /// `|point_self - point_other| = gap`, `gap` within the solver tolerance.
    Intersecting {
        /// A point of self.
        point_self: Vector,
        /// A point of other.
        point_other: Vector,
        /// Distance between the two points.
        gap: f64,
    },
}

/// Best primal pair and best dual direction seen so far (bounds are valid at every iterate, so
/// keeping the best of each is free tightening).
struct Bounds {
    upper: f64,
    p: Vector,
    q: Vector,
    lower: f64,
    direction: Vector,
}

/// The bounds at an iterate `(w1, w2)`, with buffers for the points and directions: the same
/// operations, in the same order, as `p = c1 + S1 w1`, `q = c2 + S2 w2`, `upper = |q - p|`,
/// `l = (q - p) / |q - p|`, `lower = <l, c2 - c1> - |S1 l| - |S2 l| - margin`.
struct Evaluator<'a> {
    c1: &'a Vector,
    c2: &'a Vector,
    c2_minus_c1: Vector,
    s1: &'a Mat,
    s2: &'a Mat,
    margin: f64,
    p: Vector,
    q: Vector,
    l: Vector,
    product: Vector,
}

impl<'a> Evaluator<'a> {
    fn new(c1: &'a Vector, c2: &'a Vector, s1: &'a Mat, s2: &'a Mat, margin: f64) -> Self {
        let zeros = Vector::zeros(c1.len());
        Evaluator {
            c1,
            c2,
            c2_minus_c1: c2 - c1,
            s1,
            s2,
            margin,
            p: zeros.clone(),
            q: zeros.clone(),
            l: zeros.clone(),
            product: zeros,
        }
    }

    /// Updates `best` with the bounds at `(w1, w2)`.
    fn evaluate(&mut self, w1: &Vector, w2: &Vector, best: &mut Bounds) {
        self.s1.mul_to(w1, &mut self.p);
        self.p.iter_mut().zip(self.c1.iter()).for_each(|(p, c)| *p += c);
        self.s2.mul_to(w2, &mut self.q);
        self.q.iter_mut().zip(self.c2.iter()).for_each(|(q, c)| *q += c);
        self.l.iter_mut().zip(self.q.iter().zip(self.p.iter())).for_each(|(l, (q, p))| *l = q - p);
        let gap = self.l.norm();
        if gap < best.upper {
            best.upper = gap;
            best.p.copy_from(&self.p);
            best.q.copy_from(&self.q);
        }
        if !normalise_or_zero(&mut self.l) {
            return;
        }
        self.s1.mul_to(&self.l, &mut self.product);
        let first = self.product.norm();
        self.s2.mul_to(&self.l, &mut self.product);
        let lower = self.l.dot(&self.c2_minus_c1) - first - self.product.norm() - self.margin;
        if lower > best.lower {
            best.lower = lower;
            best.direction.copy_from(&self.l);
        }
    }
}

/// `v <- v / |v|`, or the zero vector if `v` is zero or too small to normalise; whether `v`
/// is non-zero afterwards.
fn normalise_or_zero(v: &mut Vector) -> bool {
    let length = v.norm();
    *v /= length;
    if length > 0.0 && v.iter().all(|x| x.is_finite()) {
        v.iter().any(|&x| x != 0.0)
    } else {
        v.fill(0.0);
        false
    }
}

impl Ellipsoid {
    /// Distance to `other`, as a certified bracket with witnesses, or an intersection witness.
    ///
    /// Minimises `|c1 + S1 w1 - c2 - S2 w2|^2` over `|w1|, |w2| <= 1` (`S = M^{1/2}`) by FISTA
    /// with gradient restart, step `1 / L`, `L = 2 (|S1|^2 + |S2|^2)`. Each iterate gives an
    /// upper bound `|q - p|` and, along `l = (q - p) / |q - p|`, the lower bound
    /// `<l, c2 - c1> - sqrt(l' M1 l) - sqrt(l' M2 l)`. With `scale = 1 + |c1 - c2| +
    /// sqrt(tr M1) + sqrt(tr M2)` it stops `Separated` when `lower > 0` and
    /// `upper - lower <= 1e-9 scale`, `Intersecting` when `upper <= 1e-10 scale`. After 20,000
    /// iterations it returns `Separated` only with a positive lower bound, `Intersecting` only if
    /// `upper <= 1e-6 scale`, and otherwise a `numerical` error.
    ///
    /// Errors: `dimension_mismatch` if the dimensions differ, `numerical` as above.
    pub fn distance(&self, other: &Ellipsoid) -> Result<Proximity> {
        if self.dim() != other.dim() {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!("distance between sets of dimension {} and {}", self.dim(), other.dim()),
            ));
        }
        let (s1, top1) = sqrt_and_top(&self.shape)?;
        let (s2, top2) = sqrt_and_top(&other.shape)?;
        let c1 = &self.center;
        let c2 = &other.center;
        let d = c1 - c2;
        let scale = 1.0 + d.norm() + self.shape.trace().max(0.0).sqrt() + other.shape.trace().max(0.0).sqrt();
        let margin = ROUNDING_ULPS * f64::EPSILON * scale;

        // Start at the support points along the line of centres: exact for balls, and an
        // immediate dual bound in general.
        let l0 = unit_or_zero(&(c2 - c1));
        let mut w1 = unit_or_zero(&(&s1 * &l0));
        let mut w2 = -unit_or_zero(&(&s2 * &l0));

        let mut best = Bounds {
            upper: f64::INFINITY,
            p: c1.clone(),
            q: c2.clone(),
            lower: f64::NEG_INFINITY,
            direction: l0,
        };
        let lipschitz = 2.0 * (top1 + top2);
        let mut evaluator = Evaluator::new(c1, c2, &s1, &s2, margin);
        let mut evaluate = |w1: &Vector, w2: &Vector, best: &mut Bounds| evaluator.evaluate(w1, w2, best);
        let verdict = |best: &Bounds| -> Option<Proximity> {
            if best.lower > 0.0 && best.upper - best.lower <= GAP_REL * scale {
                Some(separated(best))
            } else if best.upper <= TOUCH_REL * scale {
                Some(intersecting(best))
            } else {
                None
            }
        };

        evaluate(&w1, &w2, &mut best);
        if let Some(answer) = verdict(&best) {
            return Ok(answer);
        }
        if lipschitz > 0.0 && lipschitz.is_finite() {
            let step = 1.0 / lipschitz;
            let (mut y1, mut y2) = (w1.clone(), w2.clone());
            // Buffers for every iteration (this loop can run thousands of times; in wasm the
            // allocations of the expression form were most of it). Each entry is computed by the
            // same operations, in the same order, as `r = d + S1 y1 - S2 y2`,
            // `next1 = y1 - (S1 r) 2 step`, `next2 = y2 + (S2 r) 2 step`, `y = next + (next - w) beta`.
            let (mut a, mut b, mut r) = (d.clone(), d.clone(), d.clone());
            let (mut next1, mut next2) = (w1.clone(), w2.clone());
            let mut t = 1.0_f64;
            for _ in 0..MAX_ITER {
                s1.mul_to(&y1, &mut a);
                s2.mul_to(&y2, &mut b);
                r.iter_mut()
                    .zip(d.iter().zip(a.iter().zip(b.iter())))
                    .for_each(|(r, (d, (a, b)))| *r = d + a - b);
                s1.mul_to(&r, &mut a);
                s2.mul_to(&r, &mut b);
                next1
                    .iter_mut()
                    .zip(y1.iter().zip(a.iter()))
                    .for_each(|(n, (y, a))| *n = y - a * (2.0 * step));
                next2
                    .iter_mut()
                    .zip(y2.iter().zip(b.iter()))
                    .for_each(|(n, (y, b))| *n = y + b * (2.0 * step));
                project_onto_unit_ball(&mut next1);
                project_onto_unit_ball(&mut next2);
                evaluate(&next1, &next2, &mut best);
                if let Some(answer) = verdict(&best) {
                    return Ok(answer);
                }
                // Gradient restart (O'Donoghue & Candès): drop the momentum when it points
                // uphill, which recovers linear convergence on the well-conditioned cases.
                let uphill = difference_dot(&y1, &next1, &w1, (&mut a, &mut r))
                    + difference_dot(&y2, &next2, &w2, (&mut a, &mut r));
                if uphill > 0.0 {
                    t = 1.0;
                }
                let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
                let beta = (t - 1.0) / t_next;
                y1.iter_mut()
                    .zip(next1.iter().zip(w1.iter()))
                    .for_each(|(y, (n, w))| *y = n + (n - w) * beta);
                y2.iter_mut()
                    .zip(next2.iter().zip(w2.iter()))
                    .for_each(|(y, (n, w))| *y = n + (n - w) * beta);
                std::mem::swap(&mut w1, &mut next1);
                std::mem::swap(&mut w2, &mut next2);
                t = t_next;
            }
        }
        // Two points (L = 0) are settled by the single evaluation above; otherwise the cap was
        // hit and the answer is an honest best effort.
        if best.lower > 0.0 {
            Ok(separated(&best))
        } else if best.upper <= CAP_TOUCH_REL * scale {
            Ok(intersecting(&best))
        } else {
            Err(Error::new(
                ErrorCode::Numerical,
                format!(
                    "distance did not converge in {MAX_ITER} iterations (bounds {:.3e} .. {:.3e})",
                    best.lower.max(0.0),
                    best.upper
                ),
            ))
        }
    }
}

fn separated(best: &Bounds) -> Proximity {
    Proximity::Separated {
        lower: best.lower,
        // Rounding can put the witnesses' distance a hair under the certified bound; the
        // bracket must stay ordered.
        upper: best.upper.max(best.lower),
        direction: best.direction.clone(),
        point_self: best.p.clone(),
        point_other: best.q.clone(),
    }
}

fn intersecting(best: &Bounds) -> Proximity {
    Proximity::Intersecting { point_self: best.p.clone(), point_other: best.q.clone(), gap: best.upper }
}

/// Symmetric square root and the largest eigenvalue (`|M^{1/2}|_2^2`) from one decomposition.
fn sqrt_and_top(m: &Mat) -> Result<(Mat, f64)> {
    if m.nrows() == 0 {
        return Ok((m.clone(), 0.0));
    }
    let eig = sym_eigen(m)?;
    let top = eig.eigenvalues.max().max(0.0);
    let roots = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
    let v = &eig.eigenvectors;
    Ok((v * Mat::from_diagonal(&roots) * v.transpose(), top))
}

/// `v / |v|`, or the zero vector if `v` is zero or too small to normalise.
fn unit_or_zero(v: &Vector) -> Vector {
    let mut unit = v.clone();
    normalise_or_zero(&mut unit);
    unit
}

/// Euclidean projection onto the closed unit ball, in place.
fn project_onto_unit_ball(w: &mut Vector) {
    let length = w.norm();
    if length > 1.0 {
        *w /= length;
    }
}

/// `(y - next) . (next - w)`, as the dot product of the two differences, formed in `buffers`.
fn difference_dot(y: &Vector, next: &Vector, w: &Vector, (u, v): (&mut Vector, &mut Vector)) -> f64 {
    u.copy_from(y);
    *u -= next;
    v.copy_from(next);
    *v -= w;
    u.dot(v)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod tests {
    use super::super::testutil::{diag, v, Rng};
    use super::*;
    use crate::linalg::psd_sqrt;

    /// Checks the certificate's internal consistency and returns `(lower, upper)`.
    fn check_separated(a: &Ellipsoid, b: &Ellipsoid, p: &Proximity) -> (f64, f64) {
        let Proximity::Separated { lower, upper, direction, point_self, point_other } = p else {
            panic!("expected Separated, got {p:?}");
        };
        assert!(*lower > 0.0 && lower <= upper);
        assert!((direction.norm() - 1.0).abs() < 1e-12);
        // The direction really separates by `lower`: min over b minus max over a.
        let certified = -b.support(&-direction) - a.support(direction);
        assert!(*lower <= certified + 1e-15);
        assert!(a.contains(point_self, 1e-9) && b.contains(point_other, 1e-9));
        assert!(((point_self - point_other).norm() - upper).abs() < 1e-12 * (1.0 + upper));
        (*lower, *upper)
    }

    fn check_intersecting(a: &Ellipsoid, b: &Ellipsoid, p: &Proximity) {
        let Proximity::Intersecting { point_self, point_other, gap } = p else {
            panic!("expected Intersecting, got {p:?}");
        };
        assert!(a.contains(point_self, 1e-9) && b.contains(point_other, 1e-9));
        assert!(((point_self - point_other).norm() - gap).abs() < 1e-15 + 1e-12 * gap);
        assert!(*gap <= 1e-9);
    }

    #[test]
    fn two_balls_exact_distance() {
        let a = Ellipsoid::ball(v(&[0.0, 0.0, 0.0]), 1.0).unwrap();
        let b = Ellipsoid::ball(v(&[3.0, 4.0, 0.0]), 2.0).unwrap();
        let p = a.distance(&b).unwrap();
        let (lo, up) = check_separated(&a, &b, &p);
        assert!(lo <= 2.0 + 1e-12 && up >= 2.0 - 1e-12 && up - lo < 1e-8);
        // Symmetric call.
        let (lo, up) = check_separated(&b, &a, &b.distance(&a).unwrap());
        assert!((lo - 2.0).abs() < 1e-8 && (up - 2.0).abs() < 1e-8);
    }

    #[test]
    fn touching_and_overlapping_balls_intersect() {
        let a = Ellipsoid::ball(v(&[0.0, 0.0]), 1.0).unwrap();
        for (c, r) in [([3.0, 0.0], 2.0), ([1.0, 1.0], 1.0), ([0.1, 0.0], 0.2), ([0.0, 0.0], 5.0)] {
            let b = Ellipsoid::ball(v(&c), r).unwrap();
            check_intersecting(&a, &b, &a.distance(&b).unwrap());
        }
    }

    #[test]
    fn point_versus_ellipse() {
        let e = Ellipsoid::new(v(&[0.0, 0.0]), diag(&[4.0, 1.0])).unwrap();
        let p = Ellipsoid::point(v(&[3.0, 0.0])).unwrap();
        let (lo, up) = check_separated(&p, &e, &p.distance(&e).unwrap());
        assert!((lo - 1.0).abs() < 1e-8 && (up - 1.0).abs() < 1e-8);
        let inside = Ellipsoid::point(v(&[1.0, 0.5])).unwrap();
        check_intersecting(&inside, &e, &inside.distance(&e).unwrap());
        // Two points.
        let q = Ellipsoid::point(v(&[0.0, 4.0])).unwrap();
        let (lo, up) = check_separated(&p, &q, &p.distance(&q).unwrap());
        assert!((lo - 5.0).abs() < 1e-12 && (up - 5.0).abs() < 1e-12);
        check_intersecting(&p, &p, &p.distance(&p).unwrap());
    }

    #[test]
    fn flat_segments_cross_or_run_parallel() {
        let horizontal = Ellipsoid::new(v(&[0.0, 0.0]), diag(&[1.0, 0.0])).unwrap();
        let vertical = Ellipsoid::new(v(&[0.5, 0.3]), diag(&[0.0, 1.0])).unwrap();
        check_intersecting(&horizontal, &vertical, &horizontal.distance(&vertical).unwrap());
        // A tilted segment crossing too.
        let d = v(&[1.0, 2.0]);
        let tilted = Ellipsoid::new(v(&[-0.2, 0.1]), &d * d.transpose() * 0.25).unwrap();
        check_intersecting(&horizontal, &tilted, &horizontal.distance(&tilted).unwrap());
        // Parallel, overlapping in projection, 2 apart.
        let above = Ellipsoid::new(v(&[0.5, 2.0]), diag(&[4.0, 0.0])).unwrap();
        let (lo, up) = check_separated(&horizontal, &above, &horizontal.distance(&above).unwrap());
        assert!((lo - 2.0).abs() < 1e-8 && (up - 2.0).abs() < 1e-8);
        // Collinear, end to end with a gap of 1.
        let next = Ellipsoid::new(v(&[3.0, 0.0]), diag(&[1.0, 0.0])).unwrap();
        let (lo, up) = check_separated(&horizontal, &next, &horizontal.distance(&next).unwrap());
        assert!((lo - 1.0).abs() < 1e-8 && (up - 1.0).abs() < 1e-8);
    }

    #[test]
    fn bounds_bracket_the_sampled_truth() {
        let mut rng = Rng::new(20);
        let mut separated = 0;
        for trial in 0..40 {
            let n = 2 + trial % 3;
            let rank_a = if trial % 5 == 0 { 1 } else { n };
            let a = Ellipsoid::new(rng.vector(n), rng.psd(n, rank_a) * 0.3).unwrap();
            let b = Ellipsoid::new(rng.vector(n) * 2.0, rng.psd(n, n) * 0.3).unwrap();
            let result = a.distance(&b).unwrap();
            let (sa, sb) = (psd_sqrt(a.shape()).unwrap(), psd_sqrt(b.shape()).unwrap());
            match &result {
                Proximity::Separated { .. } => {
                    separated += 1;
                    let (lo, up) = check_separated(&a, &b, &result);
                    assert!(up - lo <= 1e-8 * (1.0 + up));
                    // No sampled pair is closer than the certified lower bound.
                    for _ in 0..300 {
                        let x = a.center() + &sa * rng.in_ball(n);
                        let y = b.center() + &sb * rng.in_ball(n);
                        assert!((x - y).norm() >= lo - 1e-12);
                    }
                }
                Proximity::Intersecting { .. } => check_intersecting(&a, &b, &result),
            }
        }
        assert!(separated > 5, "test should exercise separated pairs, got {separated}");
    }

    #[test]
    fn dimension_mismatch_is_an_error() {
        let a = Ellipsoid::ball(v(&[0.0, 0.0]), 1.0).unwrap();
        let b = Ellipsoid::ball(v(&[0.0, 0.0, 0.0]), 1.0).unwrap();
        assert_eq!(a.distance(&b).unwrap_err().code, ErrorCode::DimensionMismatch);
    }
}
