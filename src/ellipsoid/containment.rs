//! Whether one ellipsoid lies inside another, decided directly (not by the S-lemma LMI the
//! synthesis uses, so it can check the synthesis independently).
//!
//! `E(d, N) ⊆ E(c, M)` iff `max_{|w| <= 1} |M^{-1/2} (d - c + N^{1/2} w)| <= 1` on the range of
//! `M`, and `d - c`, `N` have nothing outside that range. The maximum of a convex quadratic over
//! the ball is a trust-region problem, solved here by its secular equation.

use super::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{psd_sqrt, sym_eigen, Mat, Vector};

/// Eigenvalues of the outer shape at or below this fraction of the largest are its null space.
const NULL_REL: f64 = 1e-12;
/// Bisection steps on the secular equation (each halves the bracket; 200 reach `f64` resolution
/// from any bracket).
const BISECTION_STEPS: usize = 200;

impl Ellipsoid {
    /// Whether `inner ⊆ self`, allowing a relative slack `rel_tol` (`|.| <= 1 + rel_tol` in the
    /// normalised coordinates of `self`). Fails on a dimension mismatch or an eigen-solver failure.
    pub fn contains_ellipsoid(&self, inner: &Ellipsoid, rel_tol: f64) -> Result<bool> {
        if inner.dim() != self.dim() {
            return Err(Error::new(ErrorCode::DimensionMismatch, "the ellipsoids have different dimensions"));
        }
        let eig = sym_eigen(self.shape())?;
        let largest = eig.eigenvalues.iter().fold(0.0_f64, |a, &e| a.max(e));
        let offset = inner.center() - self.center();
        let inner_root = psd_sqrt(inner.shape())?;
        let scale = offset.norm() + inner_root.norm() + largest.sqrt();
        // Rows of T: u_i' / sqrt(lambda_i) on the range; null directions must see nothing.
        let mut rows = Vec::new();
        for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
            let u = eig.eigenvectors.column(i);
            if lambda > NULL_REL * largest && lambda > 0.0 {
                rows.push(u.transpose() / lambda.sqrt());
            } else {
                let leak = u.dot(&offset).abs() + (u.transpose() * &inner_root).norm();
                if leak > rel_tol * scale.max(f64::MIN_POSITIVE) {
                    return Ok(false);
                }
            }
        }
        if rows.is_empty() {
            return Ok(true);
        }
        let t = Mat::from_rows(&rows);
        let a = &t * offset;
        let s = &t * inner_root; // the inner set is {a + S w} in the outer set's unit-ball coordinates
        Ok(max_norm_over_ball(&a, &s)? <= 1.0 + rel_tol)
    }
}

/// `max_{|w| <= 1} |a + S w|` for any `S` (`r x n`): with `S = U diag(sigma) V'`, the maximiser
/// is `w = V (mu I - Sigma^2)^{-1} Sigma U' a` with `mu >= sigma_max^2` chosen so that `|w| = 1`.
fn max_norm_over_ball(a: &Vector, s: &Mat) -> Result<f64> {
    let svd = s.clone().svd(true, false);
    let u = svd.u.as_ref().ok_or_else(|| Error::new(ErrorCode::Numerical, "SVD failed"))?;
    let sigma = &svd.singular_values;
    let b = u.transpose() * a; // components of a along the left singular vectors
    let rest = (a.norm_squared() - b.norm_squared()).max(0.0); // part of a outside range(U)
    let sigma_max = sigma.iter().fold(0.0_f64, |m, &x| m.max(x));
    if sigma_max == 0.0 {
        return Ok(a.norm());
    }
    let value = |w: &[f64]| -> f64 {
        rest + b.iter().zip(sigma.iter()).zip(w).map(|((bi, si), wi)| (bi + si * wi).powi(2)).sum::<f64>()
    };
    let w_at = |mu: f64| -> Vec<f64> {
        b.iter()
            .zip(sigma.iter())
            .map(|(bi, si)| if si * bi == 0.0 { 0.0 } else { si * bi / (mu - si * si) })
            .collect()
    };
    let norm_sq = |w: &[f64]| w.iter().map(|x| x * x).sum::<f64>();
    let floor = sigma_max * sigma_max;
    // Hard case: the secular function stays below 1 as mu -> sigma_max^2 (a has no component
    // along the top singular vectors); fill |w| = 1 along them.
    let mut just_above = floor * (1.0 + 1e-15) + f64::MIN_POSITIVE;
    while !(norm_sq(&w_at(just_above)).is_finite()) {
        just_above = floor + 2.0 * (just_above - floor);
    }
    if norm_sq(&w_at(just_above)) <= 1.0 {
        let mut w = w_at(just_above);
        let missing = (1.0 - norm_sq(&w)).max(0.0).sqrt();
        let top = sigma.iter().position(|&x| x == sigma_max).unwrap_or(0);
        w[top] = if b[top] >= 0.0 { w[top] + missing } else { w[top] - missing };
        return Ok(value(&w).sqrt());
    }
    // |w(mu)| decreases from > 1 to 0 as mu grows: bisect on [just_above, hi].
    let mut hi = floor + sigma_max * b.norm() + 1.0;
    while norm_sq(&w_at(hi)) > 1.0 {
        hi = floor + 2.0 * (hi - floor);
    }
    let mut lo = just_above;
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if norm_sq(&w_at(mid)) > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w = w_at(hi);
    Ok(value(&w).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reach::directions::SplitMix64;

    fn diag(v: &[f64]) -> Mat {
        Mat::from_diagonal(&Vector::from_column_slice(v))
    }

    #[test]
    fn balls_inside_balls() {
        let outer = Ellipsoid::ball(Vector::zeros(3), 1.0).unwrap();
        let inside = Ellipsoid::ball(Vector::from_column_slice(&[0.5, 0.0, 0.0]), 0.5).unwrap();
        let poking = Ellipsoid::ball(Vector::from_column_slice(&[0.5, 0.0, 0.0]), 0.51).unwrap();
        assert!(outer.contains_ellipsoid(&inside, 1e-9).unwrap());
        assert!(!outer.contains_ellipsoid(&poking, 1e-9).unwrap());
    }

    #[test]
    fn agrees_with_dense_boundary_sampling() {
        let mut rng = SplitMix64(7);
        let outer = Ellipsoid::new(Vector::zeros(2), diag(&[4.0, 1.0])).unwrap();
        for _ in 0..200 {
            let c = Vector::from_fn(2, |_, _| rng.uniform() * 2.0 - 1.0);
            let r = Mat::from_fn(2, 2, |_, _| rng.uniform() - 0.5);
            let inner = Ellipsoid::new(c.clone(), &r * r.transpose()).unwrap();
            let root = psd_sqrt(inner.shape()).unwrap();
            let worst = (0..20_000)
                .map(|i| {
                    let a = i as f64 / 20_000.0 * std::f64::consts::TAU;
                    let x = &c + &root * Vector::from_column_slice(&[a.cos(), a.sin()]);
                    (x[0] * x[0] / 4.0 + x[1] * x[1]).sqrt()
                })
                .fold(0.0, f64::max);
            let decided = outer.contains_ellipsoid(&inner, 0.0).unwrap();
            if (worst - 1.0).abs() > 1e-6 {
                assert_eq!(decided, worst <= 1.0, "sampled max {worst}");
            }
        }
    }

    #[test]
    fn a_flat_outer_set_holds_only_flat_sets_in_its_plane() {
        let outer = Ellipsoid::new(Vector::zeros(3), diag(&[1.0, 1.0, 0.0])).unwrap();
        let flat = Ellipsoid::new(Vector::zeros(3), diag(&[0.25, 0.25, 0.0])).unwrap();
        let thick = Ellipsoid::new(Vector::zeros(3), diag(&[0.25, 0.25, 1e-6])).unwrap();
        let lifted =
            Ellipsoid::new(Vector::from_column_slice(&[0.0, 0.0, 1e-3]), diag(&[0.25, 0.25, 0.0])).unwrap();
        assert!(outer.contains_ellipsoid(&flat, 1e-9).unwrap());
        assert!(!outer.contains_ellipsoid(&thick, 1e-9).unwrap());
        assert!(!outer.contains_ellipsoid(&lifted, 1e-9).unwrap());
    }

    #[test]
    fn the_hard_case_is_handled() {
        // a orthogonal to the long axis of S: maximise (0.3 + 0.1 w1)^2 + 0.64 (1 - w1^2) by hand,
        // w1 = 0.03 / 0.63.
        let a = Vector::from_column_slice(&[0.3, 0.0]);
        let s = diag(&[0.1, 0.8]);
        let v = max_norm_over_ball(&a, &s).unwrap();
        assert!((v - (0.73f64 + 0.0009 / 0.63).sqrt()).abs() < 1e-12, "{v}");
        // and the easy case along the axis: |a| + sigma.
        let v = max_norm_over_ball(&Vector::from_column_slice(&[0.0, 0.3]), &s).unwrap();
        assert!((v - 1.1).abs() < 1e-12, "{v}");
    }

    #[test]
    fn points_and_dimension_errors() {
        let outer = Ellipsoid::ball(Vector::zeros(2), 1.0).unwrap();
        assert!(outer.contains_ellipsoid(&Ellipsoid::point(Vector::zeros(2)).unwrap(), 0.0).unwrap());
        let far = Ellipsoid::point(Vector::from_column_slice(&[1.5, 0.0])).unwrap();
        assert!(!outer.contains_ellipsoid(&far, 0.0).unwrap());
        let err = outer.contains_ellipsoid(&Ellipsoid::point(Vector::zeros(3)).unwrap(), 0.0).unwrap_err();
        assert_eq!(err.code, ErrorCode::DimensionMismatch);
    }
}
