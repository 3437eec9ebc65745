//! The transition matrix with its structural zeros skipped, and the allocation-free kernels of
//! the tube recursions. Aircraft models are chains of integrators (a quadrotor's `e^{A h}` has
//! 23 non-zeros of 100), so the products `Phi X`, `Phi X Phi'` and `Phi M` cost `nnz * n`
//! instead of `n^3`; symmetric results are computed on one triangle and mirrored, so they are
//! exactly symmetric.

use crate::linalg::Mat;

/// Above this fill ratio the dense product is faster than skipping zeros.
const DENSE_FILL: f64 = 0.6;

/// `Phi`, stored row-wise as `(column, value)` pairs when sparse enough, else dense.
#[derive(Debug, Clone, PartialEq)]
pub enum Transition {
    /// Non-zeros of each row.
    Sparse(Vec<Vec<(usize, f64)>>),
    /// Dense `Phi` and `Phi'`.
    Dense(Mat, Mat),
}

impl Transition {
    /// Picks the representation of `phi` by its fill.
    pub fn new(phi: &Mat) -> Self {
        let n = phi.nrows();
        let nnz = phi.iter().filter(|v| **v != 0.0).count();
        if (nnz as f64) > DENSE_FILL * (n * n) as f64 {
            return Transition::Dense(phi.clone(), phi.transpose());
        }
        let rows = (0..n)
            .map(|i| (0..n).filter(|&j| phi[(i, j)] != 0.0).map(|j| (j, phi[(i, j)])).collect())
            .collect();
        Transition::Sparse(rows)
    }

    /// `out = Phi x`.
    pub fn left_mul_into(&self, out: &mut Mat, x: &Mat) {
        match self {
            Transition::Dense(phi, _) => out.gemm(1.0, phi, x, 0.0),
            Transition::Sparse(rows) => {
                let n = x.nrows();
                for (x_col, out_col) in
                    x.as_slice().chunks_exact(n).zip(out.as_mut_slice().chunks_exact_mut(n))
                {
                    for (o, row) in out_col.iter_mut().zip(rows) {
                        *o = row.iter().map(|&(j, v)| v * x_col[j]).sum();
                    }
                }
            }
        }
    }

    /// `out = Phi x Phi'` for a symmetric `x`, exactly symmetric; `tmp` is scratch (`n x n`).
    pub fn sandwich_into(&self, out: &mut Mat, x: &Mat, tmp: &mut Mat) {
        match self {
            Transition::Dense(phi, phi_t) => {
                tmp.gemm(1.0, phi, x, 0.0);
                out.gemm(1.0, tmp, phi_t, 0.0);
            }
            Transition::Sparse(rows) => {
                self.left_mul_into(tmp, x);
                // Column j of the lower triangle: out_ij = sum_k tmp_ik Phi_jk, i >= j.
                let n = x.nrows();
                let t = tmp.as_slice();
                let o = out.as_mut_slice();
                for (j, row) in rows.iter().enumerate() {
                    let column = &mut o[j * n + j..(j + 1) * n];
                    column.fill(0.0);
                    for &(k, v) in row {
                        for (oi, ti) in column.iter_mut().zip(&t[k * n + j..(k + 1) * n]) {
                            *oi += v * ti;
                        }
                    }
                }
            }
        }
        mirror_lower(out);
    }
}

/// `out = m m'`, exactly symmetric, without a transposed copy.
pub fn gram_into(out: &mut Mat, m: &Mat) {
    let n = m.nrows();
    let cols = m.ncols();
    let a = m.as_slice();
    let o = out.as_mut_slice();
    for j in 0..n {
        let column = &mut o[j * n + j..(j + 1) * n];
        column.fill(0.0);
        for k in 0..cols {
            let m_jk = a[k * n + j];
            if m_jk == 0.0 {
                continue;
            }
            for (oi, mi) in column.iter_mut().zip(&a[k * n + j..(k + 1) * n]) {
                *oi += mi * m_jk;
            }
        }
    }
    mirror_lower(out);
}

/// Copies the lower triangle of a square matrix onto its upper one.
pub fn mirror_lower(m: &mut Mat) {
    let n = m.nrows();
    let s = m.as_mut_slice();
    for j in 0..n {
        for i in j + 1..n {
            s[i * n + j] = s[j * n + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_and_dense_products_agree() {
        let phi = Mat::from_row_slice(3, 3, &[1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.2, 1.0]);
        let x = Mat::from_fn(3, 3, |i, j| (i * 3 + j) as f64 + 0.5);
        let sparse = Transition::new(&phi);
        assert!(matches!(sparse, Transition::Sparse(_)));
        let mut out = Mat::zeros(3, 3);
        sparse.left_mul_into(&mut out, &x);
        assert!((&out - &phi * &x).norm() < 1e-14);
        let dense = Transition::new(&Mat::from_element(3, 3, 0.7));
        assert!(matches!(dense, Transition::Dense(..)));
    }

    #[test]
    fn symmetric_kernels_match_the_dense_products_and_are_exactly_symmetric() {
        let phi = Mat::from_row_slice(
            4,
            4,
            &[1.0, 0.5, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.2, 1.0, 0.0, 0.3, 0.0, 0.0, 0.9],
        );
        let m = Mat::from_fn(4, 4, |i, j| ((i * 7 + j * 3) % 5) as f64 - 1.5);
        let x = &m * m.transpose();
        for t in [Transition::new(&phi), Transition::Dense(phi.clone(), phi.transpose())] {
            let (mut out, mut tmp) = (Mat::zeros(4, 4), Mat::zeros(4, 4));
            t.sandwich_into(&mut out, &x, &mut tmp);
            assert!((&out - &phi * &x * phi.transpose()).norm() < 1e-12);
            assert_eq!(out, out.transpose());
        }
        let mut g = Mat::zeros(4, 4);
        gram_into(&mut g, &m);
        assert!((&g - &x).norm() < 1e-12);
        assert_eq!(g, g.transpose());
    }
}
