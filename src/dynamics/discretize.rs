//! Exact sampled-data discretisation of `x' = A x + B u` over a step `h`:
//! `Phi = e^{A h}`, `F = int_0^h e^{A s} ds` and the Gramians `W_i = int_0^h e^{A s} Q_i e^{A' s} ds`.
//!
//! Van Loan's block-exponential identities are evaluated by scaling and doubling rather than one
//! big exponential: on a step `h0 = h / 2^j` with `|A| h0 <= 1/4` all three series converge fast,
//! and `Phi(2t) = Phi(t)^2`, `F(2t) = F(t) + Phi(t) F(t)`, `W(2t) = W(t) + Phi(t) W(t) Phi(t)'`
//! are exact. Unlike `exp([[-A, Q], [0, A']] h)`, nothing here ever forms `e^{-A h}`, so stiff
//! stable modes cannot overflow.

use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{check_finite, symmetrize, Mat};

/// Norm bound of `A h0` for the base step of the doubling.
const BASE_STEP_NORM: f64 = 0.25;
/// Terms of the Taylor series on the base step; `0.5^k / k!` is far below rounding by then.
const SERIES_TERMS: usize = 24;
/// Doubling cap; the documented entry limit on `A` keeps real inputs far below it.
const MAX_DOUBLINGS: u32 = 200;

/// The matrices of one exact discretisation step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMatrices {
    /// Step length `h`.
    pub h: f64,
    /// `Phi = e^{A h}`.
    pub phi: Mat,
    /// `F = int_0^h e^{A s} ds`; `F B p` is the centre shift of a constant input `p`.
    pub phi_integral: Mat,
    /// `W_i = int_0^h e^{A s} Q_i e^{A' s} ds`, one per requested `Q_i`.
    pub gramians: Vec<Mat>,
}

/// Discretises `A` over `h >= 0`, with Gramians for each PSD weight `Q_i` (e.g. `B P B'`).
pub fn discretize(a: &Mat, weights: &[Mat], h: f64) -> Result<StepMatrices> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(Error::new(ErrorCode::DimensionMismatch, "A must be square"));
    }
    if !(h.is_finite() && h >= 0.0) {
        return Err(Error::new(ErrorCode::OutOfRange, format!("step must be finite and >= 0, got {h}")));
    }
    check_finite(a.as_slice())?;
    if let Some(q) = weights.iter().find(|q| q.nrows() != n || q.ncols() != n) {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("Gramian weight must be {n}x{n}, got {}x{}", q.nrows(), q.ncols()),
        ));
    }
    let doublings = doublings_for(a, h)?;
    let h0 = h / f64::powi(2.0, doublings as i32);
    let mut doubling = base_step(a, weights, h0);
    for _ in 0..doublings {
        doubling = double(&doubling);
    }
    let step = doubling.finish(h);
    check_finite(step.phi.as_slice())
        .and_then(|_| check_finite(step.phi_integral.as_slice()))
        .map_err(|_| Error::new(ErrorCode::Numerical, "the matrix exponential overflowed (A h too large)"))?;
    for w in &step.gramians {
        check_finite(w.as_slice())
            .map_err(|_| Error::new(ErrorCode::Numerical, "the Gramian overflowed (A h too large)"))?;
    }
    Ok(step)
}

/// `e^{A t}` alone.
pub fn expm(a: &Mat, t: f64) -> Result<Mat> {
    discretize(a, &[], t).map(|s| s.phi)
}

fn doublings_for(a: &Mat, h: f64) -> Result<u32> {
    let norm1 =
        (0..a.ncols()).map(|j| a.column(j).iter().map(|v| v.abs()).sum::<f64>()).fold(0.0_f64, f64::max);
    let scaled = norm1 * h;
    if scaled <= BASE_STEP_NORM {
        return Ok(0);
    }
    let needed = (scaled / BASE_STEP_NORM).log2().ceil();
    if !(needed.is_finite() && needed <= f64::from(MAX_DOUBLINGS)) {
        return Err(Error::new(
            ErrorCode::Numerical,
            format!("|A| h = {scaled:.3e} is too large to discretise"),
        ));
    }
    Ok(needed as u32)
}

/// `Phi - I`, `F` and `W_i` while doubling. Keeping `Phi - I` instead of `Phi` is what keeps the
/// slow modes accurate next to stiff ones: squaring `Phi` itself multiplies the rounding error of
/// `1 - x` (tiny `x`) by `2^j` (Higham's `expm1` form of scaling and squaring).
struct Doubling {
    h: f64,
    phi_minus_identity: Mat,
    phi_integral: Mat,
    gramians: Vec<Mat>,
}

impl Doubling {
    fn phi(&self) -> Mat {
        let n = self.phi_minus_identity.nrows();
        &self.phi_minus_identity + Mat::identity(n, n)
    }

    fn finish(self, h: f64) -> StepMatrices {
        StepMatrices { h, phi: self.phi(), phi_integral: self.phi_integral, gramians: self.gramians }
    }
}

/// Taylor series of `Phi - I`, `F` and `W_i` on a step with `|A h0| <= 1/4`.
/// `e^{As} Q e^{A's} = sum_k s^k/k! L^k(Q)` with `L(X) = A X + X A'`, integrated term by term.
fn base_step(a: &Mat, weights: &[Mat], h0: f64) -> Doubling {
    let n = a.nrows();
    let mut phi_minus_identity = Mat::zeros(n, n);
    let mut phi_integral = Mat::identity(n, n) * h0;
    let mut power = Mat::identity(n, n); // (A h0)^k / k!
    for k in 1..SERIES_TERMS {
        power = &power * a * (h0 / k as f64);
        if is_zero(&power) {
            // A nilpotent `A` (a chain of integrators: a quadrotor's): every later term is zero.
            break;
        }
        phi_minus_identity += &power;
        phi_integral += &power * (h0 / (k + 1) as f64);
    }
    let gramians = weights
        .iter()
        .map(|q| {
            let mut term = symmetrize(q); // L^k(Q) h0^k / k!
            let mut w = &term * h0;
            for k in 1..SERIES_TERMS {
                let at = a * &term;
                term = (&at + at.transpose()) * (h0 / k as f64);
                if is_zero(&term) {
                    break;
                }
                w += &term * (h0 / (k + 1) as f64);
            }
            symmetrize(&w)
        })
        .collect();
    Doubling { h: h0, phi_minus_identity, phi_integral, gramians }
}

/// Every entry is `0` (either sign): adding the matrix, or any later term of its series,
/// changes nothing but the sign of zeros.
fn is_zero(m: &Mat) -> bool {
    m.as_slice().iter().all(|&x| x == 0.0)
}

/// `D(2t) = 2 D + D^2`, `F(2t) = F + Phi F`, `W(2t) = W + Phi W Phi'` with `Phi = I + D`.
fn double(s: &Doubling) -> Doubling {
    let d = &s.phi_minus_identity;
    let phi = s.phi();
    let gramians = s.gramians.iter().map(|w| symmetrize(&(w + &phi * w * phi.transpose()))).collect();
    Doubling {
        h: 2.0 * s.h,
        phi_minus_identity: d * 2.0 + d * d,
        phi_integral: &s.phi_integral + &phi * &s.phi_integral,
        gramians,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat, b: &Mat, tol: f64) -> bool {
        (a - b).abs().max() <= tol * (1.0 + b.abs().max())
    }

    #[test]
    fn scalar_decay_matches_closed_form() {
        let a = Mat::from_element(1, 1, -3.0);
        let q = Mat::from_element(1, 1, 2.0);
        let s = discretize(&a, &[q], 0.7).unwrap();
        let e = (-3.0_f64 * 0.7).exp();
        assert!((s.phi[(0, 0)] - e).abs() < 1e-15);
        assert!((s.phi_integral[(0, 0)] - (1.0 - e) / 3.0).abs() < 1e-15);
        let w = 2.0 * (1.0 - (-6.0_f64 * 0.7).exp()) / 6.0;
        assert!((s.gramians[0][(0, 0)] - w).abs() < 1e-15);
    }

    #[test]
    fn double_integrator_is_exact() {
        let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let q = Mat::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]); // B = e2, P = 1
        let h = 0.3;
        let s = discretize(&a, &[q], h).unwrap();
        assert!(close(&s.phi, &Mat::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]), 1e-15));
        assert!(close(&s.phi_integral, &Mat::from_row_slice(2, 2, &[h, h * h / 2.0, 0.0, h]), 1e-15));
        let w = Mat::from_row_slice(2, 2, &[h.powi(3) / 3.0, h * h / 2.0, h * h / 2.0, h]);
        assert!(close(&s.gramians[0], &w, 1e-14));
    }

    #[test]
    fn stiff_stable_mode_does_not_overflow() {
        let a = Mat::from_diagonal(&crate::linalg::Vector::from_vec(vec![-1e6, -1.0]));
        let q = Mat::identity(2, 2);
        let s = discretize(&a, &[q], 0.025).unwrap();
        assert_eq!(s.phi[(0, 0)], 0.0);
        assert!((s.phi[(1, 1)] - (-0.025_f64).exp()).abs() < 1e-14);
        assert!((s.gramians[0][(0, 0)] - 0.5e-6).abs() < 1e-20);
        assert!((s.phi_integral[(0, 0)] - 1e-6).abs() < 1e-20);
    }

    #[test]
    fn rotation_is_orthogonal() {
        let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let t = 10.0;
        let phi = expm(&a, t).unwrap();
        let expected = Mat::from_row_slice(2, 2, &[t.cos(), t.sin(), -t.sin(), t.cos()]);
        assert!(close(&phi, &expected, 1e-13));
    }

    #[test]
    fn bad_steps_are_errors() {
        let a = Mat::identity(2, 2);
        assert_eq!(discretize(&a, &[], -1.0).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(discretize(&a, &[], f64::NAN).unwrap_err().code, ErrorCode::OutOfRange);
        // e^{1000} overflows: reported, not returned as inf.
        assert_eq!(discretize(&a, &[], 1000.0).unwrap_err().code, ErrorCode::Numerical);
    }
}
