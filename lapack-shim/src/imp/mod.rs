//! Safe, generic implementations of the LAPACK routines exported by this crate.
//!
//! Every routine returns the LAPACK `info` value: `0` on success, `-i` when the `i`-th
//! argument is invalid (including slices shorter than the region the routine must touch),
//! and a positive value on numerical failure as documented per routine.  On an argument
//! error no output is written.

#![forbid(unsafe_code)]

pub(crate) mod chol;
pub(crate) mod eig;
pub(crate) mod lu;
pub(crate) mod svd;

use crate::real::Real;

/// Parses a `uplo` flag: `Some(true)` for `U`, `Some(false)` for `L` (either case).
pub(crate) fn upper_flag(c: u8) -> Option<bool> {
    match c.to_ascii_uppercase() {
        b'U' => Some(true),
        b'L' => Some(false),
        _ => None,
    }
}

/// `0..n` ordered so that no index follows one it is `after`, ties in index order (what a
/// stable sort gives for a consistent comparator). An insertion sort: its `O(n^2)` compares are
/// small beside the `O(n^3)` decompositions it orders, and it is a fraction of the code of the
/// standard library's sort, which every comparator instantiates anew in the wasm module.
pub(crate) fn insertion_order(n: usize, after: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    for i in 1..n {
        let mut j = i;
        while j > 0 && after(order[j - 1], order[j]) {
            order.swap(j - 1, j);
            j -= 1;
        }
    }
    order
}

/// Converts a dimension already checked to be non-negative.
pub(crate) fn u(x: i32) -> usize {
    usize::try_from(x).unwrap_or(0)
}

/// `true` iff a slice of length `len` covers a `rows x cols` column-major matrix with
/// leading dimension `ld` (overflow counts as "does not cover").
pub(crate) fn covers(len: usize, rows: usize, cols: usize, ld: usize) -> bool {
    if rows == 0 || cols == 0 {
        return true;
    }
    (cols - 1).checked_mul(ld).and_then(|x| x.checked_add(rows)).is_some_and(|need| len >= need)
}

/// Converts a workspace size to the `i32` LAPACK reports, saturating at `i32::MAX`.
pub(crate) fn size_i32(n: usize) -> i32 {
    i32::try_from(n).unwrap_or(i32::MAX)
}

/// Copies the `rows x cols` matrix stored at `src` (leading dimension `ld`) into a dense
/// column-major vector (leading dimension `rows`).
pub(crate) fn gather<T: Real>(src: &[T], rows: usize, cols: usize, ld: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(rows * cols);
    for j in 0..cols {
        out.extend_from_slice(&src[j * ld..j * ld + rows]);
    }
    out
}

/// Writes the dense `rows x cols` matrix `src` (leading dimension `rows`) into `dst` with
/// leading dimension `ld`; entries of `dst` outside that block are not touched.
pub(crate) fn scatter<T: Real>(src: &[T], rows: usize, cols: usize, dst: &mut [T], ld: usize) {
    for j in 0..cols {
        dst[j * ld..j * ld + rows].copy_from_slice(&src[j * rows..(j + 1) * rows]);
    }
}

/// Dot product of two equally long slices.
pub(crate) fn dot<T: Real>(x: &[T], y: &[T]) -> T {
    let mut s = T::ZERO;
    for (&a, &b) in x.iter().zip(y) {
        s += a * b;
    }
    s
}

/// Largest absolute value in `x` (`0` for an empty slice); `None` if an entry is not finite.
pub(crate) fn max_abs<T: Real>(x: &[T]) -> Option<T> {
    let mut m = T::ZERO;
    for &v in x {
        if !v.is_finite() {
            return None;
        }
        let a = v.abs();
        if a > m {
            m = a;
        }
    }
    Some(m)
}

#[cfg(test)]
mod order_tests {
    use super::insertion_order;

    #[test]
    fn insertion_order_is_a_stable_sort() {
        let keys = [3.0_f64, 1.0, 3.0, 2.0, 1.0, 0.0];
        let mut expected: Vec<usize> = (0..keys.len()).collect();
        expected.sort_by(|&p, &q| keys[p].total_cmp(&keys[q]));
        assert_eq!(insertion_order(keys.len(), |p, q| keys[p] > keys[q]), expected);
        assert!(insertion_order(0, |_, _| true).is_empty());
    }
}
