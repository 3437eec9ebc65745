//! Small dense linear-algebra helpers shared by the engine: validation of shape matrices,
//! PSD square roots, quadratic forms. Everything is `f64` and dynamically sized.

use nalgebra::{DMatrix, DVector, Dyn, Matrix, Storage, SymmetricEigen};

use crate::error::{Error, ErrorCode, Result};

/// Dense matrix of the engine.
pub type Mat = DMatrix<f64>;
/// Dense column vector of the engine.
pub type Vector = DVector<f64>;

/// Relative tolerance for symmetry of an input shape matrix: `|M - M'| <= tol * max(1, |M|)`.
pub const SYMMETRY_TOL: f64 = 1e-9;
/// Relative tolerance for a negative eigenvalue of an input shape matrix, against the largest one.
pub const PSD_TOL: f64 = 1e-10;
/// Largest absolute entry of a shape matrix: beyond it quadratic forms overflow.
pub const MAX_SHAPE_ENTRY: f64 = 1e100;
/// Iteration cap of the symmetric eigen-solver (it never runs near this on sane input).
const EIGEN_MAX_ITER: usize = 10_000;

/// Largest absolute entry (0 for an empty matrix).
pub fn max_abs(m: &Mat) -> f64 {
    m.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()))
}

/// `v / |v|`, also where `|v|` would overflow or underflow (entries like 1e200 or 1e-200: the
/// entries are then scaled by the largest first; otherwise the plain quotient, bit for bit);
/// `None` for a zero or non-finite `v`.
pub fn unit(v: &Vector) -> Option<Vector> {
    if !v.iter().all(|x| x.is_finite()) {
        return None;
    }
    let norm = v.norm();
    if norm.is_finite() && norm > 1e-150 {
        return Some(v / norm);
    }
    let scale = v.amax();
    if scale == 0.0 {
        return None;
    }
    let scaled = v / scale;
    let norm = scaled.norm();
    Some(scaled / norm)
}

/// Fails with `non_finite` if any entry is NaN or infinite.
pub fn check_finite(values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::new(
            ErrorCode::NonFinite,
            format!("entry {i} is {}, numbers must be finite", values[i]),
        )),
    }
}

/// Fails with `dimension_mismatch` unless `m` is `rows x cols`.
pub fn check_dims(m: &Mat, rows: usize, cols: usize) -> Result<()> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("expected a {rows}x{cols} matrix, got {}x{}", m.nrows(), m.ncols()),
        ))
    }
}

/// `(M + M') / 2`.
pub fn symmetrize(m: &Mat) -> Mat {
    (m + m.transpose()) * 0.5
}

/// Symmetric eigen-decomposition that reports failure instead of looping or panicking.
pub fn sym_eigen(m: &Mat) -> Result<SymmetricEigen<f64, nalgebra::Dyn>> {
    SymmetricEigen::try_new(m.clone(), f64::EPSILON, EIGEN_MAX_ITER)
        .ok_or_else(|| Error::new(ErrorCode::Numerical, "symmetric eigen-decomposition did not converge"))
}

/// The indices of `keys` in increasing order (decreasing if `descending`), ties in index
/// order (a stable sort by `f64::total_cmp`). Every sort in the engine goes through this one
/// function, a plain merge sort: the standard library's stable sort added kilobytes of code to
/// the wasm module for each instantiation.
pub fn stable_order(keys: &[f64], descending: bool) -> Vec<usize> {
    // `a` goes before `b` when its key is strictly less (greater if descending): ties keep
    // their order, since the merge takes from the left run first.
    let before = |a: usize, b: usize| {
        let ordering = keys[a].total_cmp(&keys[b]);
        if descending {
            ordering.is_gt()
        } else {
            ordering.is_lt()
        }
    };
    let mut order: Vec<usize> = (0..keys.len()).collect();
    let mut merged = vec![0; order.len()];
    let mut width = 1;
    while width < order.len() {
        for (start, out) in (0..order.len()).step_by(2 * width).zip(merged.chunks_mut(2 * width)) {
            let middle = (start + width).min(order.len());
            let end = (start + 2 * width).min(order.len());
            let (mut i, mut j) = (start, middle);
            for slot in out.iter_mut() {
                let take_right = j < end && (i >= middle || before(order[j], order[i]));
                *slot = if take_right { order[j] } else { order[i] };
                if take_right {
                    j += 1;
                } else {
                    i += 1;
                }
            }
        }
        std::mem::swap(&mut order, &mut merged);
        width *= 2;
    }
    order
}

/// Checks that `m` is a valid shape matrix (square, finite, symmetric and positive semidefinite
/// within tolerance) and returns its symmetrised copy. Singular matrices are valid.
pub fn validated_shape(m: &Mat) -> Result<Mat> {
    if m.nrows() != m.ncols() {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("a shape matrix must be square, got {}x{}", m.nrows(), m.ncols()),
        ));
    }
    check_finite(m.as_slice())?;
    let largest = max_abs(m);
    if largest > MAX_SHAPE_ENTRY {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("entry {largest:e} exceeds the documented bound {MAX_SHAPE_ENTRY:e} of a shape matrix"),
        ));
    }
    let scale = largest.max(1.0);
    let asym = max_abs(&(m - m.transpose()));
    if asym > SYMMETRY_TOL * scale {
        return Err(Error::new(
            ErrorCode::NotSymmetric,
            format!("not symmetric: largest |M - M'| entry is {asym:.3e}"),
        ));
    }
    let sym = symmetrize(m);
    if sym.nrows() == 0 {
        return Ok(sym);
    }
    let eig = sym_eigen(&sym)?;
    let max_eig = eig.eigenvalues.max().max(0.0);
    let min_eig = eig.eigenvalues.min();
    if min_eig < -PSD_TOL * max_eig.max(f64::MIN_POSITIVE) && min_eig < 0.0 {
        return Err(Error::new(
            ErrorCode::NotPositiveSemidefinite,
            format!("not positive semidefinite: smallest eigenvalue is {min_eig:.3e}"),
        ));
    }
    Ok(sym)
}

/// The symmetric PSD square root `M^{1/2}`; eigenvalues below zero (rounding) are clamped to 0.
pub fn psd_sqrt(m: &Mat) -> Result<Mat> {
    if m.nrows() == 0 {
        return Ok(m.clone());
    }
    let eig = sym_eigen(&symmetrize(m))?;
    let roots = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
    let v = &eig.eigenvectors;
    Ok(v * Mat::from_diagonal(&roots) * v.transpose())
}

/// `l' M l`, clamped at 0 so rounding never yields the square root of a negative number.
pub fn quad_form<S: Storage<f64, Dyn, Dyn>>(m: &Matrix<f64, Dyn, Dyn, S>, l: &Vector) -> f64 {
    let acc: f64 = m.column_iter().zip(l.iter()).map(|(col, lj)| col.dot(l) * lj).sum();
    acc.max(0.0)
}

/// `sqrt(l' M l)`: the support of the centred ellipsoid `E(0, M)` in direction `l`.
pub fn sqrt_quad_form<S: Storage<f64, Dyn, Dyn>>(m: &Matrix<f64, Dyn, Dyn, S>, l: &Vector) -> f64 {
    quad_form(m, l).sqrt()
}

/// Euclidean norm that is 0 for an empty vector.
pub fn norm(v: &Vector) -> f64 {
    v.norm()
}

/// Sweeps of [`pseudo_inverse`]'s Jacobi iteration before it gives up (it converges
/// quadratically; 10x10 matrices need about 6).
const JACOBI_SWEEPS: usize = 60;

/// Moore–Penrose pseudo-inverse of a square matrix, singular values below `cutoff_rel` times the
/// largest dropped. By one-sided Jacobi rotations, which use only arithmetic and `sqrt` (both
/// correctly rounded by IEEE 754): the result is the same bit for bit on every target, unlike
/// an SVD built on `hypot` from the platform's libm.
pub fn pseudo_inverse(m: &Mat, cutoff_rel: f64) -> Result<Mat> {
    let n = m.ncols();
    let mut u = m.clone();
    let mut v = Mat::identity(n, n);
    let mut converged = false;
    for _ in 0..JACOBI_SWEEPS {
        let mut rotated = false;
        for i in 0..n {
            for j in i + 1..n {
                let (alpha, beta) = (u.column(i).norm_squared(), u.column(j).norm_squared());
                let gamma = u.column(i).dot(&u.column(j));
                if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate_columns(&mut u, i, j, c, s);
                rotate_columns(&mut v, i, j, c, s);
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(Error::new(ErrorCode::Numerical, "the Jacobi SVD did not converge"));
    }
    let sigma: Vec<f64> = (0..n).map(|i| u.column(i).norm()).collect();
    let largest = sigma.iter().fold(0.0_f64, |a, &x| a.max(x));
    let mut pinv = Mat::zeros(n, m.nrows());
    for (i, &s) in sigma.iter().enumerate() {
        if s > cutoff_rel * largest && s > 0.0 {
            // v_i u_i' / s with u_i = column_i / s.
            pinv += v.column(i) * u.column(i).transpose() / (s * s);
        }
    }
    Ok(pinv)
}

fn rotate_columns(m: &mut Mat, i: usize, j: usize, c: f64, s: f64) {
    for r in 0..m.nrows() {
        let (a, b) = (m[(r, i)], m[(r, j)]);
        m[(r, i)] = c * a - s * b;
        m[(r, j)] = s * a + c * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_vectors_of_huge_and_tiny_entries_and_of_none() {
        for scale in [1e200, 1e-200, 1.0] {
            let u = unit(&Vector::from_column_slice(&[3.0 * scale, 4.0 * scale])).unwrap();
            assert!((u[0] - 0.6).abs() < 1e-15 && (u[1] - 0.8).abs() < 1e-15, "{u}");
        }
        let plain = Vector::from_column_slice(&[0.3, -1.7, 2.2]);
        assert_eq!(unit(&plain).unwrap(), &plain / plain.norm());
        assert!(unit(&Vector::zeros(3)).is_none());
        assert!(unit(&Vector::from_column_slice(&[1.0, f64::NAN])).is_none());
    }

    #[test]
    fn stable_order_sorts_by_key_and_keeps_ties_in_index_order() {
        let keys = [2.0, -1.0, 2.0, 0.5, -1.0];
        assert_eq!(stable_order(&keys, false), vec![1, 4, 3, 0, 2]);
        assert_eq!(stable_order(&keys, true), vec![0, 2, 3, 1, 4]);
        assert!(stable_order(&[], true).is_empty());
    }

    #[test]
    fn stable_order_agrees_with_the_standard_stable_sort() {
        let mut rng = crate::reach::directions::SplitMix64(7);
        for len in [1, 2, 3, 7, 8, 9, 31, 64, 100, 257] {
            // Few distinct keys, so that there are many ties; NaN and both zeros among them.
            let palette = [f64::NAN, -0.0, 0.0, 1.5, -2.0, f64::INFINITY, 3.0];
            let keys: Vec<f64> = (0..len).map(|_| palette[(rng.next_u64() % 7) as usize]).collect();
            for descending in [false, true] {
                let mut expected: Vec<usize> = (0..len).collect();
                expected.sort_by(|&a, &b| {
                    let o = keys[a].total_cmp(&keys[b]);
                    if descending {
                        o.reverse()
                    } else {
                        o
                    }
                });
                assert_eq!(stable_order(&keys, descending), expected, "{len} {descending}");
            }
        }
    }

    #[test]
    fn the_jacobi_pseudo_inverse_matches_nalgebra() {
        let mut rng = crate::reach::directions::SplitMix64(11);
        for n in [1, 3, 6, 10] {
            let m = Mat::from_fn(n, n, |_, _| rng.normal());
            let mine = pseudo_inverse(&m, 1e-13).unwrap();
            let theirs = m.clone().pseudo_inverse(1e-13).unwrap();
            assert!((&mine - &theirs).norm() <= 1e-10 * theirs.norm(), "n = {n}");
        }
        // Rank one: the pseudo-inverse, not an inverse.
        let u = Vector::from_vec(vec![1.0, 2.0, -1.0]);
        let m = &u * u.transpose();
        let p = pseudo_inverse(&m, 1e-12).unwrap();
        assert!((&m * &p * &m - &m).norm() <= 1e-12 * m.norm());
        assert!((&p * &m * &p - &p).norm() <= 1e-12 * p.norm());
    }

    #[test]
    fn singular_shape_is_valid_and_indefinite_is_not() {
        let point = Mat::zeros(3, 3);
        assert!(validated_shape(&point).is_ok());
        let flat = Mat::from_diagonal(&Vector::from_vec(vec![1.0, 0.0, 4.0]));
        assert!(validated_shape(&flat).is_ok());
        let indefinite = Mat::from_diagonal(&Vector::from_vec(vec![1.0, -0.5, 4.0]));
        let err = validated_shape(&indefinite).unwrap_err();
        assert_eq!(err.code, ErrorCode::NotPositiveSemidefinite);
    }

    #[test]
    fn asymmetric_and_nan_are_rejected() {
        let mut m = Mat::identity(2, 2);
        m[(0, 1)] = 0.1;
        assert_eq!(validated_shape(&m).unwrap_err().code, ErrorCode::NotSymmetric);
        m[(0, 1)] = f64::NAN;
        assert_eq!(validated_shape(&m).unwrap_err().code, ErrorCode::NonFinite);
    }

    #[test]
    fn psd_sqrt_squares_back() {
        let m = Mat::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0]);
        let r = psd_sqrt(&m).unwrap();
        assert!((&r * &r - &m).norm() < 1e-12);
    }
}
