//! Singular value decomposition (`?gesdd`, `?gesvd`) by one-sided (Hestenes) Jacobi.
//!
//! Both drivers share one kernel; they differ only in their job flags and workspace
//! formulas.  One-sided Jacobi orthogonalises the columns of the (tall) matrix by plane
//! rotations, accumulating them in `V`; the column norms are the singular values and the
//! normalised columns the left singular vectors.  Left vectors for zero singular values (and
//! the extra columns of a full `U`) are completed to an orthonormal basis by twice-applied
//! Gram-Schmidt on well-chosen unit vectors.

use super::{covers, dot, gather, insertion_order, max_abs, scatter, size_i32, u};
use crate::real::Real;

/// Maximal number of sweeps before reporting non-convergence.
const MAX_SWEEPS: usize = 100;

/// A computed SVD `A = U * diag(s) * VT` of an `m x n` matrix, singular values descending.
struct Svd<T> {
    /// The `min(m, n)` singular values, descending.
    s: Vec<T>,
    /// `U`, `m x ucols`, leading dimension `m`.
    u: Vec<T>,
    /// `VT`, `vrows x n`, leading dimension `vrows`.
    vt: Vec<T>,
    /// Number of rows of `vt`.
    vrows: usize,
}

/// Result of the Jacobi kernel on a tall `r x c` matrix (`r >= c`).
struct Tall<T> {
    /// Singular values, descending.
    s: Vec<T>,
    /// Left singular vectors, `r x qcols` (`qcols` = `c`, or `r` when a full basis is asked).
    q: Vec<T>,
    /// Right singular vectors, `c x c`, column `j` belonging to `s[j]`.
    v: Vec<T>,
}

/// One-sided Jacobi on the dense tall matrix `w` (`r x c`, `r >= c`, leading dimension `r`,
/// entries finite). `full` asks for a full `r x r` left basis. `Err(k)`: `k` pairs unconverged.
fn jacobi_tall<T: Real>(mut w: Vec<T>, r: usize, c: usize, full: bool) -> Result<Tall<T>, usize> {
    let amax = max_abs(&w).unwrap_or(T::ZERO);
    let scale = if amax > T::ZERO { T::ONE / amax } else { T::ONE };
    if scale != T::ONE {
        w.iter_mut().for_each(|x| *x *= scale);
    }
    let mut v = vec![T::ZERO; c * c];
    for i in 0..c {
        v[i + i * c] = T::ONE;
    }
    let tol = T::EPS * T::from_usize(r.max(1)).sqrt();
    let big = T::ONE / T::EPS;
    let mut converged = false;
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..c {
            for q in p + 1..c {
                let (left, right) = w.split_at_mut(q * r);
                let wp = &mut left[p * r..(p + 1) * r];
                let wq = &mut right[..r];
                let gamma = dot(wp, wq);
                if gamma == T::ZERO {
                    continue;
                }
                let alpha = dot(wp, wp);
                let beta = dot(wq, wq);
                if gamma.abs() <= tol * alpha.sqrt() * beta.sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (gamma + gamma);
                let t = if zeta.abs() > big {
                    T::ONE / (zeta + zeta)
                } else {
                    let t = T::ONE / (zeta.abs() + (zeta * zeta + T::ONE).sqrt());
                    if zeta < T::ZERO {
                        -t
                    } else {
                        t
                    }
                };
                let cs = T::ONE / (t * t + T::ONE).sqrt();
                let sn = cs * t;
                rotate(wp, wq, cs, sn);
                let (vl, vr) = v.split_at_mut(q * c);
                rotate(&mut vl[p * c..(p + 1) * c], &mut vr[..c], cs, sn);
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        let mut bad = 0;
        for p in 0..c {
            for q in p + 1..c {
                let (wp, wq) = (&w[p * r..(p + 1) * r], &w[q * r..(q + 1) * r]);
                let g = dot(wp, wq);
                if g != T::ZERO && g.abs() > tol * dot(wp, wp).sqrt() * dot(wq, wq).sqrt() {
                    bad += 1;
                }
            }
        }
        return Err(bad.max(1));
    }
    // Column norms, computed with an extra scaling pass so tiny columns keep their digits.
    let norms: Vec<T> = (0..c).map(|j| nrm2(&w[j * r..(j + 1) * r])).collect();
    // Largest norm first.
    let order = insertion_order(c, |p, q| norms[q] > norms[p]);
    let qcols = if full { r } else { c };
    let mut qm = vec![T::ZERO; r * qcols];
    let mut valid = vec![false; qcols];
    let mut vs = vec![T::ZERO; c * c];
    // Columns whose squared norm is below this were not reliably orthogonalised (their
    // Gram products may have underflowed); they are treated as null directions.
    let tiny = T::SAFMIN / T::EPS;
    for (k, &j) in order.iter().enumerate() {
        let col = &w[j * r..(j + 1) * r];
        let nj = norms[j];
        if nj > T::ZERO && dot(col, col) > tiny {
            for (dst, &x) in qm[k * r..(k + 1) * r].iter_mut().zip(col) {
                *dst = x / nj;
            }
            valid[k] = true;
        }
        vs[k * c..(k + 1) * c].copy_from_slice(&v[j * c..(j + 1) * c]);
    }
    complete_basis(&mut qm, r, &mut valid);
    let s = order.iter().map(|&j| if scale != T::ONE { norms[j] / scale } else { norms[j] }).collect();
    Ok(Tall { s, q: qm, v: vs })
}

/// Applies the plane rotation `[x y] := [c*x - s*y, s*x + c*y]`.
fn rotate<T: Real>(x: &mut [T], y: &mut [T], c: T, s: T) {
    for (a, b) in x.iter_mut().zip(y.iter_mut()) {
        let (g, h) = (*a, *b);
        *a = c * g - s * h;
        *b = s * g + c * h;
    }
}

/// Euclidean norm, scaled to avoid under- and overflow.
fn nrm2<T: Real>(x: &[T]) -> T {
    let m = max_abs(x).unwrap_or(T::ZERO);
    if m == T::ZERO {
        return T::ZERO;
    }
    let mut s = T::ZERO;
    for &v in x {
        let y = v / m;
        s += y * y;
    }
    m * s.sqrt()
}

/// Replaces the columns of `q` (`r x k`, leading dimension `r`) not marked `valid` by unit
/// vectors orthogonal to all others, assuming the valid columns are orthonormal.
fn complete_basis<T: Real>(q: &mut [T], r: usize, valid: &mut [bool]) {
    for j in 0..valid.len() {
        if valid[j] {
            continue;
        }
        // Pick the coordinate direction with the largest component outside the current span.
        let mut best = 0;
        let mut best_res = -T::ONE;
        for i in 0..r {
            let mut res = T::ONE;
            for (c, &ok) in valid.iter().enumerate() {
                if ok {
                    let x = q[i + c * r];
                    res -= x * x;
                }
            }
            if res > best_res {
                best_res = res;
                best = i;
            }
        }
        let mut x = vec![T::ZERO; r];
        x[best] = T::ONE;
        for _ in 0..2 {
            for (c, &ok) in valid.iter().enumerate() {
                if ok {
                    let qc = &q[c * r..(c + 1) * r];
                    let d = dot(qc, &x);
                    for (xi, &qi) in x.iter_mut().zip(qc) {
                        *xi -= d * qi;
                    }
                }
            }
        }
        let nx = nrm2(&x);
        for (dst, &xi) in q[j * r..(j + 1) * r].iter_mut().zip(&x) {
            *dst = xi / nx;
        }
        valid[j] = true;
    }
}

/// SVD of the `m x n` matrix at `a` (leading dimension `lda`, entries finite).
/// `full_u` / `full_v` request all `m` columns of `U` / all `n` rows of `VT`; otherwise
/// `min(m, n)` of them are returned.
fn svd<T: Real>(
    m: usize,
    n: usize,
    a: &[T],
    lda: usize,
    full_u: bool,
    full_v: bool,
) -> Result<Svd<T>, usize> {
    let k = m.min(n);
    if m >= n {
        let t = jacobi_tall(gather(a, m, n, lda), m, n, full_u)?;
        // VT = V' (n x n).
        let mut vt = vec![T::ZERO; n * n];
        for i in 0..n {
            for j in 0..n {
                vt[i + j * n] = t.v[j + i * n];
            }
        }
        Ok(Svd { s: t.s, u: t.q, vt, vrows: n })
    } else {
        // A' = Q S V'  =>  A = V S Q', so U = V (m x m) and VT = Q' (rows: m or n).
        let at = gather(a, m, n, lda);
        let mut tr = vec![T::ZERO; n * m];
        for j in 0..n {
            for i in 0..m {
                tr[j + i * n] = at[i + j * m];
            }
        }
        let t = jacobi_tall(tr, n, m, full_v)?;
        let vrows = if full_v { n } else { k };
        let mut vt = vec![T::ZERO; vrows * n];
        for i in 0..vrows {
            for j in 0..n {
                vt[i + j * vrows] = t.q[j + i * n];
            }
        }
        Ok(Svd { s: t.s, u: t.v, vt, vrows })
    }
}

/// Job for one factor in the drivers.
#[derive(Clone, Copy, PartialEq)]
enum Job {
    /// All columns/rows, returned in the dedicated array.
    All,
    /// The leading `min(m, n)`, returned in the dedicated array.
    Some,
    /// The leading `min(m, n)`, overwriting `a`.
    Over,
    /// Not computed.
    None,
}

/// Parses a job flag `A`/`S`/`O`/`N` (either case).
fn job_flag(c: u8) -> Option<Job> {
    match c.to_ascii_uppercase() {
        b'A' => Some(Job::All),
        b'S' => Some(Job::Some),
        b'O' => Some(Job::Over),
        b'N' => Some(Job::None),
        _ => None,
    }
}

/// Slice positions (1-based) of the arguments of a driver, for `-i` error codes.
struct ArgPos {
    /// Position of `a`.
    a: i32,
    /// Position of `s`.
    s: i32,
    /// Position of `u`.
    u: i32,
    /// Position of `vt`.
    vt: i32,
}

/// Shared second half of the drivers: checks slices, computes, and stores the factors
/// according to the per-factor jobs (`Over` means "into `a`").
#[allow(clippy::too_many_arguments)]
fn run<T: Real>(
    ju: Job,
    jv: Job,
    m: usize,
    n: usize,
    a: &mut [T],
    lda: usize,
    s: &mut [T],
    u: &mut [T],
    ldu: usize,
    vt: &mut [T],
    ldvt: usize,
    pos: &ArgPos,
) -> i32 {
    let k = m.min(n);
    if !covers(a.len(), m, n, lda) {
        return -pos.a;
    }
    if s.len() < k {
        return -pos.s;
    }
    let ucols = match ju {
        Job::All => m,
        Job::Some => k,
        _ => 0,
    };
    let vrows = match jv {
        Job::All => n,
        Job::Some => k,
        _ => 0,
    };
    if !covers(u.len(), m, ucols, ldu) {
        return -pos.u;
    }
    if !covers(vt.len(), vrows, n, ldvt) {
        return -pos.vt;
    }
    if max_abs(&gather(a, m, n, lda)).is_none() {
        return -pos.a;
    }
    let f = match svd(m, n, a, lda, ju == Job::All, jv == Job::All) {
        Ok(f) => f,
        Err(bad) => return size_i32(bad),
    };
    s[..k].copy_from_slice(&f.s);
    match ju {
        Job::All | Job::Some => scatter(&f.u[..m * ucols], m, ucols, u, ldu),
        Job::Over => scatter(&f.u[..m * k], m, k, a, lda),
        Job::None => {}
    }
    // Leading `rows` rows of f.vt (f.vrows x n) into `dst` with leading dimension `ld`.
    let put_vt = |rows: usize, dst: &mut [T], ld: usize| {
        for j in 0..n {
            for i in 0..rows {
                dst[i + j * ld] = f.vt[i + j * f.vrows];
            }
        }
    };
    match jv {
        Job::All | Job::Some => put_vt(vrows, vt, ldvt),
        Job::Over => put_vt(k, a, lda),
        Job::None => {}
    }
    0
}

/// `?gesdd`: SVD with `jobz` in `A`/`S`/`O`/`N` (see the crate-level wrappers).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gesdd<T: Real>(
    jobz: u8,
    m: i32,
    n: i32,
    a: &mut [T],
    lda: i32,
    s: &mut [T],
    u_: &mut [T],
    ldu: i32,
    vt: &mut [T],
    ldvt: i32,
    work: &mut [T],
    lwork: i32,
) -> i32 {
    let Some(job) = job_flag(jobz) else { return -1 };
    if m < 0 {
        return -2;
    }
    if n < 0 {
        return -3;
    }
    if lda < m.max(1) {
        return -5;
    }
    let mn = m.min(n);
    let wide = m < n;
    if ldu < 1 || ((matches!(job, Job::All | Job::Some) || (job == Job::Over && wide)) && ldu < m) {
        return -8;
    }
    if ldvt < 1
        || (job == Job::All && ldvt < n)
        || (job == Job::Some && ldvt < mn)
        || (job == Job::Over && !wide && ldvt < n)
    {
        return -10;
    }
    let (mnu, mxu) = (u(mn), u(m.max(n)));
    let minwrk = if mnu == 0 {
        1
    } else {
        let sq = mnu.saturating_mul(mnu);
        match job {
            Job::None => 3 * mnu + mxu.max(7 * mnu),
            Job::Over => 3 * mnu + mxu.max(sq.saturating_mul(5).saturating_add(4 * mnu)),
            Job::Some => sq.saturating_mul(4).saturating_add(7 * mnu),
            Job::All => sq.saturating_mul(4).saturating_add(6 * mnu).saturating_add(mxu),
        }
    };
    let lquery = lwork == -1;
    if !lquery && i64::from(lwork) < minwrk as i64 {
        return -12;
    }
    if work.is_empty() || (!lquery && work.len() < u(lwork)) {
        return -11;
    }
    work[0] = T::work_size(minwrk);
    if lquery {
        return 0;
    }
    let (mu, nu) = (u(m), u(n));
    if mu == 0 || nu == 0 {
        return 0;
    }
    // 'O': U over A when m >= n (VT separate), VT over A when m < n (U separate).
    let (ju, jv) = match job {
        Job::Over if wide => (Job::All, Job::Over),
        Job::Over => (Job::Over, Job::All),
        j => (j, j),
    };
    let pos = ArgPos { a: 4, s: 6, u: 7, vt: 9 };
    run(ju, jv, mu, nu, a, u(lda), s, u_, u(ldu), vt, u(ldvt), &pos)
}

/// `?gesvd`: SVD with independent `jobu`/`jobvt` in `A`/`S`/`O`/`N` (not both `O`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gesvd<T: Real>(
    jobu: u8,
    jobvt: u8,
    m: i32,
    n: i32,
    a: &mut [T],
    lda: i32,
    s: &mut [T],
    u_: &mut [T],
    ldu: i32,
    vt: &mut [T],
    ldvt: i32,
    work: &mut [T],
    lwork: i32,
) -> i32 {
    let Some(ju) = job_flag(jobu) else { return -1 };
    let Some(jv) = job_flag(jobvt) else { return -2 };
    if ju == Job::Over && jv == Job::Over {
        return -2;
    }
    if m < 0 {
        return -3;
    }
    if n < 0 {
        return -4;
    }
    if lda < m.max(1) {
        return -6;
    }
    let mn = m.min(n);
    if ldu < 1 || (matches!(ju, Job::All | Job::Some) && ldu < m) {
        return -9;
    }
    if ldvt < 1 || (jv == Job::All && ldvt < n) || (jv == Job::Some && ldvt < mn) {
        return -11;
    }
    let (mnu, mxu) = (u(mn), u(m.max(n)));
    let minwrk = if mnu == 0 { 1 } else { (3 * mnu + mxu).max(5 * mnu) };
    let lquery = lwork == -1;
    if !lquery && i64::from(lwork) < minwrk as i64 {
        return -13;
    }
    if work.is_empty() || (!lquery && work.len() < u(lwork)) {
        return -12;
    }
    work[0] = T::work_size(minwrk);
    if lquery {
        return 0;
    }
    let (mu, nu) = (u(m), u(n));
    if mu == 0 || nu == 0 {
        return 0;
    }
    let pos = ArgPos { a: 5, s: 7, u: 8, vt: 10 };
    run(ju, jv, mu, nu, a, u(lda), s, u_, u(ldu), vt, u(ldvt), &pos)
}
