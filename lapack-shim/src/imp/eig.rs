//! Symmetric eigenvalue decomposition (`?syevr`) by the cyclic Jacobi method.
//!
//! Jacobi is slower than LAPACK's MRRR for large matrices but simple, unconditionally
//! stable, and at least as accurate (it attains high relative accuracy on well-behaved
//! graded matrices); the matrices Clarabel decomposes are the blocks of its PSD cones.

use super::{covers, insertion_order, max_abs, size_i32, u, upper_flag};
use crate::real::Real;

/// Maximal number of Jacobi sweeps before reporting non-convergence (quadratic convergence
/// makes 6-12 the norm).
const MAX_SWEEPS: usize = 100;

/// Which eigenvalues `syevr` computes.
#[derive(Clone, Copy, PartialEq)]
enum Range {
    /// All of them.
    All,
    /// Those in the half-open interval `(vl, vu]`.
    Value,
    /// The `il`-th through `iu`-th (1-based, ascending).
    Index,
}

/// Arguments of `?syevr` after the scalar flags have been passed through unchanged.
#[allow(clippy::too_many_arguments)]
pub(crate) fn syevr<T: Real>(
    jobz: u8,
    range: u8,
    uplo: u8,
    n: i32,
    a: &mut [T],
    lda: i32,
    vl: T,
    vu: T,
    il: i32,
    iu: i32,
    _abstol: T,
    m: &mut i32,
    w: &mut [T],
    z: &mut [T],
    ldz: i32,
    isuppz: &mut [i32],
    work: &mut [T],
    lwork: i32,
    iwork: &mut [i32],
    liwork: i32,
) -> i32 {
    let wantz = match jobz.to_ascii_uppercase() {
        b'V' => true,
        b'N' => false,
        _ => return -1,
    };
    let rng = match range.to_ascii_uppercase() {
        b'A' => Range::All,
        b'V' => Range::Value,
        b'I' => Range::Index,
        _ => return -2,
    };
    let Some(upper) = upper_flag(uplo) else { return -3 };
    if n < 0 {
        return -4;
    }
    if lda < n.max(1) {
        return -6;
    }
    if rng == Range::Value && n > 0 && (vu <= vl || vl.is_nan() || vu.is_nan()) {
        return -8;
    }
    if rng == Range::Index {
        if il < 1 || il > n.max(1) {
            return -9;
        }
        if iu < n.min(il) || iu > n {
            return -10;
        }
    }
    if ldz < 1 || (wantz && ldz < n) {
        return -15;
    }
    let nn = u(n);
    let lwmin = nn.saturating_mul(26).max(1);
    let liwmin = nn.saturating_mul(10).max(1);
    let lquery = lwork == -1 || liwork == -1;
    if !lquery && i64::from(lwork) < lwmin as i64 {
        return -18;
    }
    if !lquery && i64::from(liwork) < liwmin as i64 {
        return -20;
    }
    if work.is_empty() || (!lquery && work.len() < u(lwork)) {
        return -17;
    }
    if iwork.is_empty() || (!lquery && iwork.len() < u(liwork)) {
        return -19;
    }
    work[0] = T::work_size(lwmin);
    iwork[0] = size_i32(liwmin);
    if lquery {
        return 0;
    }
    *m = 0;
    if nn == 0 {
        return 0;
    }
    let (lda, ldz) = (u(lda), u(ldz));
    if !covers(a.len(), nn, nn, lda) {
        return -5;
    }
    if w.len() < nn {
        return -13;
    }
    // Number of eigenpairs, if known before the computation.
    let known_m = match rng {
        Range::All => Some(nn),
        Range::Index => Some(if nn == 0 { 0 } else { u(iu - il + 1) }),
        Range::Value => None,
    };
    if let Some(mc) = known_m {
        if wantz && !covers(z.len(), nn, mc, ldz) {
            return -14;
        }
        if wantz && isuppz.len() < 2 * mc.max(1) {
            return -16;
        }
    }

    // Dense symmetric copy of the referenced triangle (the input is left untouched, which
    // LAPACK's "contents destroyed" allows).
    let mut s = vec![T::ZERO; nn * nn];
    for j in 0..nn {
        let rows = if upper { 0..j + 1 } else { j..nn };
        for i in rows {
            let v = a[i + j * lda];
            s[i + j * nn] = v;
            s[j + i * nn] = v;
        }
    }
    let Some(anrm) = max_abs(&s) else { return -5 };
    // Scale into a safe range, as LAPACK does, so that squares neither over- nor underflow.
    let smlnum = T::SAFMIN / T::EPS;
    let rmin = smlnum.sqrt();
    let rmax = (T::ONE / smlnum).sqrt();
    let sigma = if anrm > T::ZERO && anrm < rmin {
        rmin / anrm
    } else if anrm > rmax {
        rmax / anrm
    } else {
        T::ONE
    };
    if sigma != T::ONE {
        s.iter_mut().for_each(|x| *x *= sigma);
    }
    let mut v = if wantz { Some(vec![T::ZERO; nn * nn]) } else { None };
    let unconverged = jacobi(nn, &mut s, v.as_deref_mut());
    if unconverged > 0 {
        return size_i32(unconverged);
    }
    // Sort ascending.
    let order = insertion_order(nn, |p, q| s[p + p * nn] > s[q + q * nn]);
    let lambda: Vec<T> = order.iter().map(|&k| s[k + k * nn] / sigma).collect();
    let selected: Vec<usize> = match rng {
        Range::All => (0..nn).collect(),
        Range::Index => (u(il - 1)..u(iu)).collect(),
        Range::Value => (0..nn).filter(|&k| vl < lambda[k] && lambda[k] <= vu).collect(),
    };
    let mc = selected.len();
    if wantz && !covers(z.len(), nn, mc, ldz) {
        return -14;
    }
    if wantz && isuppz.len() < 2 * mc.max(1) {
        return -16;
    }
    for (c, &k) in selected.iter().enumerate() {
        w[c] = lambda[k];
    }
    if let Some(v) = v {
        for (c, &k) in selected.iter().enumerate() {
            let src = &v[order[k] * nn..(order[k] + 1) * nn];
            z[c * ldz..c * ldz + nn].copy_from_slice(src);
            let first = src.iter().position(|&x| x != T::ZERO).unwrap_or(0);
            let last = src.iter().rposition(|&x| x != T::ZERO).unwrap_or(nn - 1);
            isuppz[2 * c] = size_i32(first + 1);
            isuppz[2 * c + 1] = size_i32(last + 1);
        }
    }
    *m = size_i32(mc);
    0
}

/// Cyclic Jacobi on the dense symmetric `n x n` matrix `s` (both triangles stored), which is
/// reduced to diagonal form in place; the rotations are accumulated in `v` (set to the
/// identity first) when present.  Returns the number of off-diagonal pairs that are still
/// not negligible after [`MAX_SWEEPS`] sweeps (0 on success).
fn jacobi<T: Real>(n: usize, s: &mut [T], mut v: Option<&mut [T]>) -> usize {
    if let Some(v) = v.as_deref_mut() {
        v.iter_mut().for_each(|x| *x = T::ZERO);
        for i in 0..n {
            v[i + i * n] = T::ONE;
        }
    }
    let fro = super::dot(s, s).sqrt();
    if fro == T::ZERO {
        return 0;
    }
    // Off-diagonal entries below this are negligible in any sense (far below LAPACK's
    // eps * ||A|| backward error); it guarantees termination for (numerically) zero
    // diagonal entries, where the relative test alone never fires.
    let floor = T::EPS * T::EPS * fro;
    // Threshold above which the rotation tangent is approximated by 1 / (2 theta).
    let big = T::ONE / T::EPS;
    let negligible = |apq: T, app: T, aqq: T| {
        let r = apq.abs();
        r <= floor || r <= T::EPS * app.abs().sqrt() * aqq.abs().sqrt()
    };
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let apq = s[p + q * n];
                if apq == T::ZERO {
                    continue;
                }
                let app = s[p + p * n];
                let aqq = s[q + q * n];
                if negligible(apq, app, aqq) {
                    s[p + q * n] = T::ZERO;
                    s[q + p * n] = T::ZERO;
                    continue;
                }
                rotated = true;
                let theta = (aqq - app) / (apq + apq);
                let t = if theta.abs() > big {
                    T::ONE / (theta + theta)
                } else {
                    let t = T::ONE / (theta.abs() + (theta * theta + T::ONE).sqrt());
                    if theta < T::ZERO {
                        -t
                    } else {
                        t
                    }
                };
                let c = T::ONE / (t * t + T::ONE).sqrt();
                let sn = t * c;
                let tau = sn / (T::ONE + c);
                s[p + p * n] = app - t * apq;
                s[q + q * n] = aqq + t * apq;
                s[p + q * n] = T::ZERO;
                s[q + p * n] = T::ZERO;
                for r in 0..n {
                    if r == p || r == q {
                        continue;
                    }
                    let g = s[r + p * n];
                    let h = s[r + q * n];
                    let gp = g - sn * (h + g * tau);
                    let hq = h + sn * (g - h * tau);
                    s[r + p * n] = gp;
                    s[p + r * n] = gp;
                    s[r + q * n] = hq;
                    s[q + r * n] = hq;
                }
                if let Some(v) = v.as_deref_mut() {
                    for r in 0..n {
                        let g = v[r + p * n];
                        let h = v[r + q * n];
                        v[r + p * n] = g - sn * (h + g * tau);
                        v[r + q * n] = h + sn * (g - h * tau);
                    }
                }
            }
        }
        if !rotated {
            return 0;
        }
    }
    let mut bad = 0;
    for p in 0..n {
        for q in p + 1..n {
            if !negligible(s[p + q * n], s[p + p * n], s[q + q * n]) {
                bad += 1;
            }
        }
    }
    bad
}
