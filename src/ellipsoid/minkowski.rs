//! Outer and inner ellipsoidal approximations of a Minkowski sum, tight along a direction
//! (DESIGN.md §2). The outer one must contain the sum and the inner one must lie inside it for
//! every input, degenerate shapes included; tightness is only a quality goal.

use super::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{check_finite, max_abs, psd_sqrt, quad_form, Mat, Vector};

/// Floor of an external-sum weight relative to `sqrt(trace M)`. Any positive weights give an
/// outer set, so flooring only loosens the sum away from `l` (outwards), and along `l` it adds
/// at most `floor / 2` times the part's size: far below every tolerance.
pub const WEIGHT_FLOOR: f64 = 1e-6;

/// Floor of a part's weight, `WEIGHT_FLOOR * sqrt(max(trace M, max |M_ij|))`; `None` when `M` is
/// exactly zero (the part then contributes only its centre). Constant parts compute it once.
pub fn weight_floor(m: &Mat) -> Option<f64> {
    let scale = max_abs(m);
    if scale == 0.0 {
        return None;
    }
    Some(WEIGHT_FLOOR * m.trace().max(scale).sqrt())
}

/// Weight `a = sqrt(l' M l)` of one part of an external sum, floored (see [`weight_floor`]).
pub fn external_weight(m: &Mat, l: &Vector) -> Option<f64> {
    weight_floor(m).map(|floor| quad_form(m, l).sqrt().max(floor))
}

/// `X = (sum_i a_i) sum_i M_i / a_i`: the external sum of centred ellipsoids tight along `l`
/// (`rho(l | X) = sum_i rho(l | M_i)` whenever no weight was floored). Written into `out`.
pub fn external_sum_into(out: &mut Mat, parts: &[&Mat], l: &Vector) {
    let with_floors = parts.iter().map(|m| (*m, weight_floor(m)));
    external_sum_with_floors_into(out, with_floors, l, &mut Vec::with_capacity(parts.len()));
    symmetrize_in_place(out);
}

/// [`external_sum_into`] with each part's [`weight_floor`] given, without allocating (`weights`
/// is scratch) and exactly symmetric when every part is. The parts are walked twice: their
/// weights, then the sum.
pub fn external_sum_with_floors_into<'a>(
    out: &mut Mat,
    parts: impl Iterator<Item = (&'a Mat, Option<f64>)> + Clone,
    l: &Vector,
    weights: &mut Vec<Option<f64>>,
) {
    weights.clear();
    weights.extend(parts.clone().map(|(m, floor)| floor.map(|f| quad_form(m, l).sqrt().max(f))));
    let total: f64 = weights.iter().flatten().sum();
    out.fill(0.0);
    for ((m, _), a) in parts.zip(weights.iter()) {
        if let Some(a) = a {
            let w = total / a;
            out.zip_apply(m, |o, v| *o += w * v);
        }
    }
}

/// `S H`, where `H = I - 2 w w' / w'w` with `w = from/|from| - to/|to|` is the reflection taking
/// the direction of `from` to that of `to` (pass `from = S' l`). `H` is orthogonal, so `S H`
/// spans the same ellipsoid as `S`; used to align square-root factors in internal sums.
/// Returns `S` unchanged if either vector is zero or they already point the same way.
pub fn aligned_factor(s: &Mat, from: &Vector, to: &Vector) -> Mat {
    let mut out = Mat::zeros(s.nrows(), s.ncols());
    add_aligned_factor(&mut out, s, from, to);
    out
}

/// `out += S H` with `H` as in [`aligned_factor`], as a rank-one update (no `n x n` temporary).
pub fn add_aligned_factor(out: &mut Mat, s: &Mat, from: &Vector, to: &Vector) {
    let n = s.nrows();
    add_aligned_factor_with(out, s, from, to, &mut Vector::zeros(n), &mut Vector::zeros(n));
}

/// [`add_aligned_factor`] with scratch vectors `w`, `sw` of the dimension (allocation-free).
pub fn add_aligned_factor_with(
    out: &mut Mat,
    s: &Mat,
    from: &Vector,
    to: &Vector,
    w: &mut Vector,
    sw: &mut Vector,
) {
    *out += s;
    let (nf, nt) = (from.norm(), to.norm());
    if !(nf > 0.0 && nt > 0.0 && nf.is_finite() && nt.is_finite()) {
        return;
    }
    w.copy_from(from);
    *w /= nf;
    w.axpy(-1.0 / nt, to, 1.0);
    let ww = w.norm_squared();
    if ww <= f64::EPSILON * f64::EPSILON {
        return;
    }
    sw.gemv(1.0, s, w, 0.0);
    out.ger(-2.0 / ww, sw, w, 1.0);
}

/// `(M + M') / 2` without allocating.
pub fn symmetrize_in_place(m: &mut Mat) {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..j {
            let avg = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = avg;
            m[(j, i)] = avg;
        }
    }
}

impl Ellipsoid {
    /// Outer ellipsoid of `parts[0] ⊕ parts[1] ⊕ ...`, tight along `l`:
    /// `X = (sum_i a_i) sum_i M_i / a_i`, `a_i = sqrt(l' M_i l)` (for unit `l`), centre the sum
    /// of the centres. Any positive weights give an outer set; a part with an exactly zero shape
    /// contributes only its centre, and a weight is floored at `1e-6 sqrt(trace M_i)` so flat
    /// parts never divide by zero (the floor enlarges the result, so it stays outer). When all
    /// `a_i > 0` the result's support along `l` equals the sum of the parts' supports.
    ///
    /// Errors: no parts or `l = 0` (`out_of_range`), non-finite `l` (`non_finite`), dimensions
    /// that differ (`dimension_mismatch`).
    pub fn minkowski_sum_external(parts: &[&Ellipsoid], l: &Vector) -> Result<Self> {
        let (n, l) = sum_inputs(parts, l)?;
        let mut center = Vector::zeros(n);
        for part in parts {
            center += &part.center;
        }
        let shapes: Vec<&Mat> = parts.iter().map(|p| &p.shape).collect();
        let mut shape = Mat::zeros(n, n);
        external_sum_into(&mut shape, &shapes, &l);
        Ok(Ellipsoid::from_parts_unchecked(center, shape))
    }

    /// Inner ellipsoid of `parts[0] ⊕ parts[1] ⊕ ...`, tight along `l`, in square-root form (the
    /// Ellipsoidal Toolbox's `ell_valign`): with `S_i = M_i^{1/2}` and orthogonal `T_i` turning
    /// each `S_i l` onto one common direction, the result is `E(sum c_i, N N')`,
    /// `N = sum_i S_i T_i`. It is inside the sum for any orthogonal `T_i` (`N w = sum S_i (T_i w)`
    /// with `|T_i w| <= 1`), PSD by construction, and its support along `l` is
    /// `sum_i <l, c_i> + sqrt(l' M_i l)`.
    ///
    /// Errors as [`Ellipsoid::minkowski_sum_external`].
    pub fn minkowski_sum_internal(parts: &[&Ellipsoid], l: &Vector) -> Result<Self> {
        let (n, l) = sum_inputs(parts, l)?;
        let mut center = Vector::zeros(n);
        let mut factor = Mat::zeros(n, n);
        let mut reference: Option<Vector> = None;
        for part in parts {
            center += &part.center;
            let s = psd_sqrt(&part.shape)?;
            let image = &s * &l;
            match &reference {
                Some(r) => add_aligned_factor(&mut factor, &s, &image, r),
                None => {
                    factor += s;
                    // The first part with a non-zero image of l sets the common direction;
                    // zero images have none and any orthogonal turn keeps the sum inner.
                    if image.norm() > 0.0 && image.iter().all(|v| v.is_finite()) {
                        reference = Some(image);
                    }
                }
            }
        }
        let shape = &factor * factor.transpose();
        Ok(Ellipsoid::from_parts_unchecked(center, shape))
    }
}

/// Common validation of the Minkowski sums; returns the dimension and `l` normalised to unit
/// length (the weight floor is relative to the parts' sizes, so `l` must not carry a scale).
fn sum_inputs(parts: &[&Ellipsoid], l: &Vector) -> Result<(usize, Vector)> {
    let Some(first) = parts.first() else {
        return Err(Error::new(ErrorCode::OutOfRange, "a Minkowski sum needs at least one part"));
    };
    let n = first.dim();
    if let Some((i, p)) = parts.iter().enumerate().find(|(_, p)| p.dim() != n) {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("part {i} has dimension {}, part 0 has dimension {n}", p.dim()),
        ));
    }
    first.check_vector(l, "direction")?;
    check_finite(l.as_slice())?;
    let length = l.norm();
    let unit = l / length;
    if length.is_nan() || length <= 0.0 || unit.iter().any(|v| !v.is_finite()) {
        return Err(Error::new(ErrorCode::OutOfRange, "the direction of a Minkowski sum must be nonzero"));
    }
    Ok((n, unit))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod tests {
    use super::super::testutil::{diag, v, Rng};
    use super::*;
    use crate::linalg::{sqrt_quad_form, sym_eigen};

    fn sum_of_supports(parts: &[&Ellipsoid], l: &Vector) -> f64 {
        parts.iter().map(|p| p.support(l)).sum()
    }

    /// Random points of the exact sum (each part sampled on its boundary or inside) must lie in
    /// the outer ellipsoid.
    fn assert_outer(outer: &Ellipsoid, parts: &[&Ellipsoid], rng: &mut Rng) {
        let n = outer.dim();
        let roots: Vec<Mat> = parts.iter().map(|p| psd_sqrt(p.shape()).unwrap()).collect();
        for _ in 0..200 {
            let mut x = Vector::zeros(n);
            for (p, s) in parts.iter().zip(&roots) {
                x += p.center() + s * rng.in_ball(n);
            }
            assert!(outer.contains(&x, 1e-8), "point of the sum outside the outer set");
        }
        assert!(outer.shape().iter().all(|x| x.is_finite()));
        assert!(outer.center().iter().all(|x| x.is_finite()));
    }

    /// Inner: its support never exceeds the sum of the parts' supports.
    fn assert_inner(inner: &Ellipsoid, parts: &[&Ellipsoid], rng: &mut Rng) {
        for _ in 0..500 {
            let l = rng.unit(inner.dim());
            let bound = sum_of_supports(parts, &l);
            let scale: f64 = 1.0 + parts.iter().map(|p| p.support(&l).abs()).sum::<f64>();
            assert!(inner.support(&l) <= bound + 1e-12 * scale, "inner set sticks out");
        }
        let eig = sym_eigen(inner.shape()).unwrap();
        let top = eig.eigenvalues.max().max(0.0);
        assert!(eig.eigenvalues.min() >= -1e-12 * top.max(1.0));
    }

    fn rel_close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn external_sum_is_outer_and_tight() {
        let mut rng = Rng::new(10);
        for n in [2, 3, 5] {
            for _ in 0..5 {
                let a = Ellipsoid::new(rng.vector(n), rng.psd(n, n)).unwrap();
                let b = Ellipsoid::new(rng.vector(n), rng.psd(n, n - 1)).unwrap();
                let c = Ellipsoid::new(rng.vector(n), rng.psd(n, 1)).unwrap();
                let parts = [&a, &b, &c];
                let l = rng.vector(n);
                let ext = Ellipsoid::minkowski_sum_external(&parts, &l).unwrap();
                assert!(rel_close(ext.support(&l), sum_of_supports(&parts, &l), 1e-10));
                assert_outer(&ext, &parts, &mut rng);
                // Outer in every direction, not only along l.
                for _ in 0..100 {
                    let d = rng.unit(n);
                    assert!(ext.support(&d) >= sum_of_supports(&parts, &d) - 1e-10);
                }
            }
        }
    }

    #[test]
    fn external_sum_with_zero_and_flat_parts_stays_finite_and_outer() {
        let mut rng = Rng::new(11);
        let l = v(&[1.0, 0.0, 0.0]);
        let full = Ellipsoid::new(v(&[1.0, 2.0, 3.0]), rng.psd(3, 3)).unwrap();
        let zero = Ellipsoid::point(v(&[0.5, 0.5, 0.5])).unwrap();
        // Flat parts orthogonal to l: their support along l is just <l, c>.
        let flat = Ellipsoid::new(v(&[0.0, 1.0, 0.0]), diag(&[0.0, 1.0, 4.0])).unwrap();
        let needle = Ellipsoid::new(v(&[0.0, 0.0, -1.0]), diag(&[0.0, 0.0, 9.0])).unwrap();
        let parts = [&full, &zero, &flat, &needle];
        let ext = Ellipsoid::minkowski_sum_external(&parts, &l).unwrap();
        assert_outer(&ext, &parts, &mut rng);
        // The weight floor (1e-6 relative) costs at most that much tightness.
        let exact = sum_of_supports(&parts, &l);
        assert!(ext.support(&l) >= exact - 1e-12 && rel_close(ext.support(&l), exact, 1e-5));

        // Only zero and flat parts: still finite and outer.
        let parts = [&zero, &flat, &needle];
        let ext = Ellipsoid::minkowski_sum_external(&parts, &l).unwrap();
        assert_outer(&ext, &parts, &mut rng);

        // All parts points: the result is the point at the sum of the centres.
        let other = Ellipsoid::point(v(&[1.0, 1.0, 1.0])).unwrap();
        let ext = Ellipsoid::minkowski_sum_external(&[&zero, &other], &l).unwrap();
        assert_eq!(ext.shape(), &Mat::zeros(3, 3));
        assert_eq!(ext.center(), &v(&[1.5, 1.5, 1.5]));
    }

    #[test]
    fn internal_sum_is_inner_tight_and_psd() {
        let mut rng = Rng::new(12);
        for n in [2, 3, 5] {
            for _ in 0..5 {
                let a = Ellipsoid::new(rng.vector(n), rng.psd(n, n)).unwrap();
                let b = Ellipsoid::new(rng.vector(n), rng.psd(n, n - 1)).unwrap();
                let c = Ellipsoid::new(rng.vector(n), rng.psd(n, 1)).unwrap();
                let parts = [&a, &b, &c];
                let l = rng.vector(n);
                let int = Ellipsoid::minkowski_sum_internal(&parts, &l).unwrap();
                assert!(rel_close(int.support(&l), sum_of_supports(&parts, &l), 1e-10));
                assert_inner(&int, &parts, &mut rng);
            }
        }
    }

    #[test]
    fn internal_sum_with_zero_and_flat_parts() {
        let mut rng = Rng::new(13);
        let l = v(&[1.0, 0.0, 0.0]);
        let zero = Ellipsoid::point(v(&[0.5, 0.5, 0.5])).unwrap();
        let flat = Ellipsoid::new(v(&[0.0, 1.0, 0.0]), diag(&[0.0, 1.0, 4.0])).unwrap();
        let full = Ellipsoid::new(v(&[1.0, 2.0, 3.0]), rng.psd(3, 3)).unwrap();
        for parts in [vec![&zero, &flat], vec![&flat, &zero, &full], vec![&zero]] {
            let int = Ellipsoid::minkowski_sum_internal(&parts, &l).unwrap();
            assert!(rel_close(int.support(&l), sum_of_supports(&parts, &l), 1e-10));
            assert_inner(&int, &parts, &mut rng);
        }
        // Two identical balls: the inner sum is exact, the ball of twice the radius.
        let ball = Ellipsoid::ball(v(&[0.0, 0.0, 0.0]), 1.0).unwrap();
        let int = Ellipsoid::minkowski_sum_internal(&[&ball, &ball], &l).unwrap();
        assert!((int.shape() - Mat::identity(3, 3) * 4.0).norm() < 1e-12);
    }

    #[test]
    fn aligned_factor_turns_the_image_and_keeps_the_set() {
        let mut rng = Rng::new(14);
        for _ in 0..20 {
            let s = psd_sqrt(&{
                let f = Mat::from_fn(4, 4, |_, _| rng.normal());
                &f * f.transpose()
            })
            .unwrap();
            let (l, target) = (rng.unit(4), rng.unit(4));
            let sh = aligned_factor(&s, &(&s * &l), &target);
            let image = sh.transpose() * &l;
            assert!((image.normalize() - &target).norm() < 1e-10);
            assert!((&sh * sh.transpose() - &s * &s).norm() < 1e-10);
        }
        let s = Mat::identity(3, 3);
        let u = rng.unit(3);
        assert_eq!(aligned_factor(&s, &u, &u), s);
        assert_eq!(aligned_factor(&s, &u, &Vector::zeros(3)), s);
    }

    #[test]
    fn sum_inputs_are_checked() {
        let a = Ellipsoid::ball(v(&[0.0, 0.0]), 1.0).unwrap();
        let b = Ellipsoid::ball(v(&[0.0, 0.0, 0.0]), 1.0).unwrap();
        let l = v(&[1.0, 0.0]);
        for sum in [Ellipsoid::minkowski_sum_external, Ellipsoid::minkowski_sum_internal] {
            assert_eq!(sum(&[], &l).unwrap_err().code, ErrorCode::OutOfRange);
            assert_eq!(sum(&[&a, &b], &l).unwrap_err().code, ErrorCode::DimensionMismatch);
            assert_eq!(sum(&[&a], &v(&[1.0])).unwrap_err().code, ErrorCode::DimensionMismatch);
            assert_eq!(sum(&[&a], &v(&[0.0, 0.0])).unwrap_err().code, ErrorCode::OutOfRange);
            assert_eq!(sum(&[&a], &v(&[f64::NAN, 0.0])).unwrap_err().code, ErrorCode::NonFinite);
        }
    }

    #[test]
    fn external_sum_is_tight_along_l_and_survives_degenerate_parts() {
        let m1 = Mat::from_diagonal(&Vector::from_vec(vec![4.0, 1.0]));
        let m2 = Mat::from_diagonal(&Vector::from_vec(vec![0.0, 9.0])); // flat, orthogonal to e1
        let zero = Mat::zeros(2, 2);
        let l = Vector::from_vec(vec![1.0, 0.0]);
        let mut out = Mat::zeros(2, 2);
        external_sum_into(&mut out, &[&m1, &m2, &zero], &l);
        assert!(out.iter().all(|v| v.is_finite()));
        // Tight along l up to the floor: 2 + 0.
        assert!((sqrt_quad_form(&out, &l) - 2.0).abs() < 1e-5);
        // Outer along e2: 1 + 3 = 4 at least.
        assert!(sqrt_quad_form(&out, &Vector::from_vec(vec![0.0, 1.0])) >= 4.0);
    }

    #[test]
    fn alignment_maps_direction() {
        let s = Mat::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let l = Vector::from_vec(vec![0.3, 0.8]);
        let target = Vector::from_vec(vec![-1.0, 0.2]);
        let sh = aligned_factor(&s, &(&s * &l), &target);
        let image = sh.transpose() * &l; // H S l
        let cos = image.dot(&target) / (image.norm() * target.norm());
        assert!((cos - 1.0).abs() < 1e-12);
        assert!(((&sh * sh.transpose()) - &s * &s).norm() < 1e-12);
    }
}
