//! Ellipsoids `E(c, M) = { c + M^{1/2} w : |w| <= 1 }` with a symmetric positive *semi*definite
//! shape `M` (DESIGN.md §1), and the set calculus the reach engine needs: support functions,
//! affine images, membership, coordinate projections, outer and inner Minkowski sums tight along
//! a direction ([`Ellipsoid::minkowski_sum_external`], [`Ellipsoid::minkowski_sum_internal`]),
//! and distance / intersection certificates ([`Ellipsoid::distance`]).
//!
//! Degenerate shapes (singular, even zero) are first-class: a point initial state or a rank-3
//! input set in a 10-state model are normal inputs, so nothing here inverts `M`.

mod containment;
mod distance;
pub mod minkowski;
#[cfg(test)]
mod testutil;

pub use distance::Proximity;

use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{
    check_finite, norm, psd_sqrt, sqrt_quad_form, sym_eigen, symmetrize, validated_shape, Mat, Vector,
};

/// Eigenvalues at or below this fraction of the largest one count as zero in [`Ellipsoid::contains`]:
/// far above eigen-solver rounding (`~1e-16`), far below any physically meaningful aspect ratio.
const ZERO_EIGEN_REL: f64 = 1e-12;
/// Relative rounding allowance of `x - c` against the magnitudes of `x` and `c`, so that a point
/// on a flat set far from the origin is not rejected because of cancellation alone.
const ROUNDING_REL: f64 = 1e-12;
/// Most boundary points [`Ellipsoid::boundary_2d`] will produce (a plotting helper must not be a
/// way to exhaust memory).
pub const MAX_BOUNDARY_POINTS: usize = 1_000_000;

/// An ellipsoid `E(c, M) = { c + M^{1/2} w : |w| <= 1 }` with `M` symmetric positive semidefinite.
///
/// The fields are private so that every value has been validated (or produced by an operation
/// that preserves validity): the shape is square, symmetric, PSD and matches the centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipsoid {
    center: Vector,
    shape: Mat,
}

impl Ellipsoid {
    /// Validates and builds `E(center, shape)`: `shape` must be square, finite, symmetric and PSD
    /// within tolerance ([`validated_shape`]), the centre finite and of the same dimension. The
    /// stored shape is the symmetrised input.
    pub fn new(center: Vector, shape: Mat) -> Result<Self> {
        check_finite(center.as_slice()).map_err(|e| e.at("center"))?;
        let shape = validated_shape(&shape).map_err(|e| e.at("shape"))?;
        if shape.nrows() != center.len() {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!(
                    "centre has dimension {} but the shape matrix is {}x{}",
                    center.len(),
                    shape.nrows(),
                    shape.ncols()
                ),
            ));
        }
        Ok(Ellipsoid { center, shape })
    }

    /// The single point `{center}` (zero shape). Fails only if the centre is not finite.
    pub fn point(center: Vector) -> Result<Self> {
        check_finite(center.as_slice()).map_err(|e| e.at("center"))?;
        let n = center.len();
        Ok(Ellipsoid { center, shape: Mat::zeros(n, n) })
    }

    /// The closed Euclidean ball of `radius` around `center` (`radius = 0` gives a point).
    pub fn ball(center: Vector, radius: f64) -> Result<Self> {
        check_finite(center.as_slice()).map_err(|e| e.at("center"))?;
        if !radius.is_finite() {
            return Err(Error::new(ErrorCode::NonFinite, format!("radius is {radius}, it must be finite")));
        }
        if radius < 0.0 {
            return Err(Error::new(ErrorCode::OutOfRange, format!("radius is {radius}, it must be >= 0")));
        }
        let n = center.len();
        Ok(Ellipsoid { center, shape: Mat::identity(n, n) * (radius * radius) })
    }

    /// Builds an ellipsoid from parts the engine already knows to be valid (products like
    /// `A M A'`, `N N'`, positive combinations of PSD matrices). It only symmetrises `shape`
    /// (rounding makes such products slightly asymmetric); it does **not** check finiteness or
    /// the eigenvalues. The caller must pass a square shape matching the centre's dimension
    /// (checked in debug builds), because every other method relies on it.
    pub fn from_parts_unchecked(center: Vector, shape: Mat) -> Self {
        debug_assert!(shape.nrows() == center.len() && shape.ncols() == center.len());
        Ellipsoid { center, shape: symmetrize(&shape) }
    }

    /// Dimension of the ambient space.
    pub fn dim(&self) -> usize {
        self.center.len()
    }

    /// The centre `c`.
    pub fn center(&self) -> &Vector {
        &self.center
    }

    /// The (symmetric PSD) shape matrix `M`.
    pub fn shape(&self) -> &Mat {
        &self.shape
    }

    /// Support function `rho(l | E) = <l, c> + sqrt(l' M l)`.
    ///
    /// A direction of the wrong dimension yields NaN rather than a panic; NaN fails every
    /// comparison, so a caller testing a safety margin with it cannot certify anything. Use
    /// [`Ellipsoid::try_support`] to get an error instead.
    pub fn support(&self, l: &Vector) -> f64 {
        if l.len() != self.dim() {
            return f64::NAN;
        }
        l.dot(&self.center) + sqrt_quad_form(&self.shape, l)
    }

    /// [`Ellipsoid::support`] with the direction checked: `dimension_mismatch` or `non_finite`.
    pub fn try_support(&self, l: &Vector) -> Result<f64> {
        self.check_vector(l, "direction")?;
        Ok(self.support(l))
    }

    /// The image `{ A x + b : x in E }` = `E(A c + b, A M A')`; `A` may be rectangular (`k x n`).
    pub fn affine_image(&self, a: &Mat, b: &Vector) -> Result<Self> {
        if a.ncols() != self.dim() || b.len() != a.nrows() {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!(
                    "affine map of a {}-dimensional set needs A with {} columns and b of length rows(A); got A {}x{}, b of length {}",
                    self.dim(),
                    self.dim(),
                    a.nrows(),
                    a.ncols(),
                    b.len()
                ),
            ));
        }
        check_finite(a.as_slice()).map_err(|e| e.at("A"))?;
        check_finite(b.as_slice()).map_err(|e| e.at("b"))?;
        let center = a * &self.center + b;
        let shape = a * &self.shape * a.transpose();
        Ok(Ellipsoid::from_parts_unchecked(center, shape))
    }

    /// Point membership, valid for singular shapes: `x - c` must lie in the range of `M` (its
    /// component along eigenvalues `<= 1e-12 * lambda_max` must be at most
    /// `rel_tol * sqrt(lambda_max)` plus rounding) and `(x - c)' M^+ (x - c) <= 1 + rel_tol`.
    /// A point of the wrong dimension or with non-finite entries is never contained.
    pub fn contains(&self, x: &Vector, rel_tol: f64) -> bool {
        if x.len() != self.dim() || x.iter().any(|v| !v.is_finite()) {
            return false;
        }
        // A NaN tolerance must not silently accept everything.
        let tol = if rel_tol.is_finite() { rel_tol.max(0.0) } else { 0.0 };
        let d = x - &self.center;
        if self.dim() == 0 {
            return true;
        }
        let Ok(eig) = sym_eigen(&self.shape) else {
            return false;
        };
        let lambda_max = eig.eigenvalues.max().max(0.0);
        let zero_below = ZERO_EIGEN_REL * lambda_max;
        let rounding = ROUNDING_REL * (norm(&self.center) + norm(x));
        let mut q = 0.0;
        let mut off_range_sq = 0.0;
        for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
            let coord = eig.eigenvectors.column(i).dot(&d);
            if lambda > zero_below && lambda > 0.0 {
                q += coord * coord / lambda;
            } else {
                off_range_sq += coord * coord;
            }
        }
        let off_range_tol = tol * lambda_max.sqrt() + rounding;
        off_range_sq.sqrt() <= off_range_tol && q <= 1.0 + tol
    }

    /// Projection onto the coordinate subspace spanned by `axes` (in that order): the centre's
    /// entries and the principal submatrix of the shape. Axes must be non-empty, in range and
    /// distinct (`out_of_range` otherwise).
    pub fn project(&self, axes: &[usize]) -> Result<Self> {
        if axes.is_empty() {
            return Err(Error::new(ErrorCode::OutOfRange, "projection needs at least one axis"));
        }
        for (k, &a) in axes.iter().enumerate() {
            if a >= self.dim() {
                return Err(Error::new(
                    ErrorCode::OutOfRange,
                    format!("axis {a} is out of range for a {}-dimensional set", self.dim()),
                ));
            }
            if axes[..k].contains(&a) {
                return Err(Error::new(ErrorCode::OutOfRange, format!("axis {a} is repeated")));
            }
        }
        let k = axes.len();
        let center = Vector::from_fn(k, |i, _| self.center[axes[i]]);
        // A principal submatrix of a PSD matrix is PSD, so no re-validation is needed.
        let shape = Mat::from_fn(k, k, |i, j| self.shape[(axes[i], axes[j])]);
        Ok(Ellipsoid::from_parts_unchecked(center, shape))
    }

    /// `points` boundary points `c + M^{1/2} (cos t, sin t)`, `t = 2 pi k / points`, of a planar
    /// ellipsoid, as a closed curve without a repeated first point. A degenerate shape gives the
    /// segment traced back and forth, or the point repeated. Needs `dim() == 2`
    /// (`dimension_mismatch`) and `3 <= points <= MAX_BOUNDARY_POINTS` (`out_of_range` /
    /// `limit_exceeded`).
    pub fn boundary_2d(&self, points: usize) -> Result<Vec<[f64; 2]>> {
        if self.dim() != 2 {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!("boundary_2d needs a 2-dimensional set, this one has dimension {}", self.dim()),
            ));
        }
        if points < 3 {
            return Err(Error::new(
                ErrorCode::OutOfRange,
                format!("need at least 3 boundary points, got {points}"),
            ));
        }
        if points > MAX_BOUNDARY_POINTS {
            return Err(Error::new(
                ErrorCode::LimitExceeded,
                format!("at most {MAX_BOUNDARY_POINTS} boundary points, got {points}"),
            ));
        }
        let s = psd_sqrt(&self.shape)?;
        let (cx, cy) = (self.center[0], self.center[1]);
        let (s00, s01, s10, s11) = (s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]);
        Ok((0..points)
            .map(|k| {
                let t = std::f64::consts::TAU * (k as f64) / (points as f64);
                let (sin, cos) = t.sin_cos();
                [cx + s00 * cos + s01 * sin, cy + s10 * cos + s11 * sin]
            })
            .collect())
    }

    /// `dimension_mismatch` unless `v` has this set's dimension, `non_finite` on NaN/inf.
    fn check_vector(&self, v: &Vector, what: &str) -> Result<()> {
        if v.len() != self.dim() {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!("{what} has dimension {}, the set has dimension {}", v.len(), self.dim()),
            ));
        }
        check_finite(v.as_slice()).map_err(|e| e.at(what))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod tests {
    use super::testutil::{diag, v, Rng};
    use super::*;

    /// A point of `e` from a point `w` of the unit ball.
    fn sample(e: &Ellipsoid, w: &Vector) -> Vector {
        e.center() + psd_sqrt(e.shape()).unwrap() * w
    }

    #[test]
    fn construction_validates() {
        assert!(Ellipsoid::new(v(&[0.0, 1.0]), diag(&[1.0, 0.0])).is_ok());
        let e = Ellipsoid::new(v(&[0.0]), diag(&[1.0, 1.0])).unwrap_err();
        assert_eq!(e.code, ErrorCode::DimensionMismatch);
        let e = Ellipsoid::new(v(&[f64::NAN, 0.0]), diag(&[1.0, 1.0])).unwrap_err();
        assert_eq!(e.code, ErrorCode::NonFinite);
        let e = Ellipsoid::new(v(&[0.0, 0.0]), diag(&[1.0, -1.0])).unwrap_err();
        assert_eq!(e.code, ErrorCode::NotPositiveSemidefinite);
        assert_eq!(Ellipsoid::ball(v(&[0.0]), -1.0).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(Ellipsoid::ball(v(&[0.0]), f64::INFINITY).unwrap_err().code, ErrorCode::NonFinite);
        assert_eq!(Ellipsoid::point(v(&[f64::NAN])).unwrap_err().code, ErrorCode::NonFinite);
        // The stored shape is the symmetrised input.
        let m = Mat::from_row_slice(2, 2, &[2.0, 1.0 + 1e-12, 1.0, 2.0]);
        let e = Ellipsoid::new(v(&[0.0, 0.0]), m).unwrap();
        assert_eq!(e.shape()[(0, 1)], e.shape()[(1, 0)]);
        assert_eq!(e.dim(), 2);
    }

    #[test]
    fn support_of_balls_and_points() {
        let mut rng = Rng::new(1);
        let c = v(&[1.0, -2.0, 3.0]);
        let ball = Ellipsoid::ball(c.clone(), 2.5).unwrap();
        let point = Ellipsoid::point(c.clone()).unwrap();
        for _ in 0..50 {
            let l = rng.vector(3);
            assert!((ball.support(&l) - (l.dot(&c) + 2.5 * l.norm())).abs() < 1e-12 * (1.0 + l.norm()));
            assert!((point.support(&l) - l.dot(&c)).abs() < 1e-12 * (1.0 + l.norm()));
        }
        assert!(ball.support(&v(&[1.0])).is_nan());
        assert_eq!(ball.try_support(&v(&[1.0])).unwrap_err().code, ErrorCode::DimensionMismatch);
    }

    #[test]
    fn affine_image_matches_support_identity() {
        let mut rng = Rng::new(2);
        for rank in 0..=3 {
            let e = Ellipsoid::new(rng.vector(3), rng.psd(3, rank)).unwrap();
            for k in [1, 2, 4] {
                let a = Mat::from_fn(k, 3, |_, _| rng.normal());
                let b = rng.vector(k);
                let img = e.affine_image(&a, &b).unwrap();
                assert_eq!(img.dim(), k);
                for _ in 0..20 {
                    let l = rng.vector(k);
                    let expected = e.support(&(a.transpose() * &l)) + l.dot(&b);
                    assert!((img.support(&l) - expected).abs() < 1e-10 * (1.0 + expected.abs()));
                }
            }
        }
        let e = Ellipsoid::ball(v(&[0.0, 0.0]), 1.0).unwrap();
        let err = e.affine_image(&Mat::identity(3, 3), &v(&[0.0, 0.0, 0.0])).unwrap_err();
        assert_eq!(err.code, ErrorCode::DimensionMismatch);
        let err = e.affine_image(&Mat::identity(2, 2), &v(&[0.0])).unwrap_err();
        assert_eq!(err.code, ErrorCode::DimensionMismatch);
    }

    #[test]
    fn membership_full_rank() {
        let e = Ellipsoid::new(v(&[1.0, 1.0]), diag(&[4.0, 1.0])).unwrap();
        assert!(e.contains(&v(&[1.0, 1.0]), 0.0));
        assert!(e.contains(&v(&[3.0, 1.0]), 1e-12));
        assert!(e.contains(&v(&[1.0, 2.0]), 1e-12));
        assert!(!e.contains(&v(&[3.01, 1.0]), 1e-9));
        assert!(!e.contains(&v(&[2.5, 1.8]), 1e-9));
        assert!(e.contains(&v(&[2.0, 1.5]), 1e-9));
        assert!(!e.contains(&v(&[1.0]), 1e-9));
        assert!(!e.contains(&v(&[f64::NAN, 1.0]), 1e-9));
        assert!(!e.contains(&v(&[1.0, 2.1]), f64::NAN));
    }

    #[test]
    fn membership_of_a_segment_in_3d() {
        // Segment from (0,-1,-1) to (2,1,3) in 3-D: a rank-1 shape.
        let dir = v(&[1.0, 1.0, 2.0]);
        let c = v(&[1.0, 0.0, 1.0]);
        let seg = Ellipsoid::new(c.clone(), &dir * dir.transpose()).unwrap();
        for t in [-1.0, -0.5, 0.0, 0.3, 1.0] {
            assert!(seg.contains(&(&c + &dir * t), 1e-9), "t = {t}");
        }
        assert!(!seg.contains(&(&c + &dir * 1.001), 1e-9));
        let off = v(&[1.0, -1.0, 0.0]); // orthogonal to dir
        assert!(!seg.contains(&(&c + &off * 1e-3), 1e-9));
        assert!(!seg.contains(&(&c + &dir * 0.5 + &off * 1e-6), 1e-9));
        // A point set contains only its centre.
        let p = Ellipsoid::point(c.clone()).unwrap();
        assert!(p.contains(&c, 0.0));
        assert!(!p.contains(&(&c + &off * 1e-6), 1e-9));
        // Far from the origin, rounding of x - c must not reject points on the segment.
        let far = v(&[1e6, -2e6, 3e6]);
        let seg_far = Ellipsoid::new(far.clone(), &dir * dir.transpose()).unwrap();
        assert!(seg_far.contains(&(&far + &dir * 0.7), 1e-9));
    }

    #[test]
    fn random_points_inside_and_scaled_outside() {
        let mut rng = Rng::new(3);
        for _ in 0..20 {
            let e = Ellipsoid::new(rng.vector(4), rng.psd(4, 4)).unwrap();
            for _ in 0..20 {
                let u = rng.unit(4);
                assert!(e.contains(&sample(&e, &(&u * 0.999)), 1e-9));
                assert!(e.contains(&sample(&e, &u), 1e-8));
                assert!(!e.contains(&sample(&e, &(&u * 1.01)), 1e-9));
            }
        }
    }

    #[test]
    fn projection_keeps_the_principal_block() {
        let mut rng = Rng::new(4);
        let e = Ellipsoid::new(rng.vector(5), rng.psd(5, 3)).unwrap();
        let p = e.project(&[3, 0, 4]).unwrap();
        assert_eq!(p.dim(), 3);
        assert_eq!(p.center()[0], e.center()[3]);
        assert_eq!(p.shape()[(1, 2)], e.shape()[(0, 4)]);
        // Projection's support equals the support along the embedded direction.
        for _ in 0..20 {
            let l = rng.vector(3);
            let mut big = Vector::zeros(5);
            big[3] = l[0];
            big[0] = l[1];
            big[4] = l[2];
            assert!((p.support(&l) - e.support(&big)).abs() < 1e-12 * (1.0 + p.support(&l).abs()));
        }
        assert_eq!(e.project(&[1, 5]).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(e.project(&[1, 1]).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(e.project(&[]).unwrap_err().code, ErrorCode::OutOfRange);
    }

    #[test]
    fn boundary_points_lie_on_the_boundary() {
        let m = Mat::from_row_slice(2, 2, &[3.0, 1.0, 1.0, 2.0]);
        let e = Ellipsoid::new(v(&[1.0, -1.0]), m).unwrap();
        let pts = e.boundary_2d(64).unwrap();
        assert_eq!(pts.len(), 64);
        assert_ne!(pts[0], pts[63]);
        for p in &pts {
            let x = v(p);
            assert!(e.contains(&x, 1e-9));
            let out = e.center() + (&x - e.center()) * 1.01;
            assert!(!e.contains(&out, 1e-9));
        }
        // A segment is traced back and forth, a point repeated.
        let seg = Ellipsoid::new(v(&[0.0, 0.0]), diag(&[1.0, 0.0])).unwrap();
        let pts = seg.boundary_2d(8).unwrap();
        assert!(pts.iter().all(|p| p[1] == 0.0 && p[0].abs() <= 1.0 + 1e-15));
        assert!((pts[0][0] - 1.0).abs() < 1e-15 && (pts[4][0] + 1.0).abs() < 1e-15);
        let pt = Ellipsoid::point(v(&[2.0, 3.0])).unwrap();
        assert!(pt.boundary_2d(5).unwrap().iter().all(|p| *p == [2.0, 3.0]));
        assert_eq!(e.boundary_2d(2).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(e.boundary_2d(MAX_BOUNDARY_POINTS + 1).unwrap_err().code, ErrorCode::LimitExceeded);
        let e3 = Ellipsoid::ball(v(&[0.0, 0.0, 0.0]), 1.0).unwrap();
        assert_eq!(e3.boundary_2d(10).unwrap_err().code, ErrorCode::DimensionMismatch);
    }
}
