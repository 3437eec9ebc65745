//! The kernels of the tube recursions, run on [`LANES`] good curves at once.
//!
//! Every good curve of a tube goes through the same products with the same step matrices
//! (`Phi X Phi'`, `Phi M`, `M M'`), only with its own `X`, `M` and `l`. Storing one [`Lane`] per
//! matrix entry (entry-major, direction-minor) turns each scalar multiply-add into one over
//! `LANES` independent values, which the compiler keeps in vector registers (SSE2, AVX2 or
//! AVX-512 natively, see [`crate::batch::Isa`]; `simd128` in wasm). Per lane the arithmetic is
//! the scalar recursion's, in a fixed order, so native and wasm results agree bit for bit.
//!
//! A loop over entries whose iterations are independent is vectorised by LLVM across the
//! entries instead (lane by lane, with gathers and scatters), several times slower: the kernels
//! keep such loops as sums or over index lists, where only the lanes are vectorised.
//!
//! Symmetric matrices are stored packed (the lower triangle, column by column); products with
//! the step matrix `Phi` skip its structural zeros (a quadrotor's `e^{A h}` has 23 non-zeros of
//! 100). The external shapes keep only the entries that can be non-zero ([`crate::pattern`]).

use crate::pattern::ABSENT;
use crate::Mat;

/// Good curves advanced together. Natively sixteen `f64` (four 256-bit registers, two 512-bit):
/// each lane's sums keep their order, so independent chains come only from more lanes, and the
/// adds of four registers no longer wait on each other's latency (the quadrotor's tubes took
/// 1.82-1.90 against 2.07-2.09 ms with eight). In wasm eight (four 128-bit registers): V8 has
/// sixteen vector registers, and sixteen lanes were no faster there and 1.1 KB larger gzipped.
/// The count changes no result: every lane is computed alone.
#[cfg(not(target_arch = "wasm32"))]
pub const LANES: usize = 16;
/// See the native [`LANES`].
#[cfg(target_arch = "wasm32")]
pub const LANES: usize = 8;

/// One value per good curve of a batch.
pub type Lane = [f64; LANES];

/// The lane of zeros.
pub const ZERO: Lane = [0.0; LANES];

/// `acc += v x`, lane-wise.
#[inline(always)]
pub fn mul_add(acc: &mut Lane, v: f64, x: &Lane) {
    for (a, x) in acc.iter_mut().zip(x) {
        *a += v * x;
    }
}

/// `acc += x y`, lane-wise.
#[inline(always)]
pub fn mul_add_lanes(acc: &mut Lane, x: &Lane, y: &Lane) {
    for ((a, x), y) in acc.iter_mut().zip(x).zip(y) {
        *a += x * y;
    }
}

/// A matrix as the non-zeros of each row, `(column, value)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseRows {
    rows: Vec<Vec<(usize, f64)>>,
}

impl SparseRows {
    /// The non-zeros of `m`, row by row.
    pub fn new(m: &Mat) -> Self {
        Self::with_cutoff(m, 0.0)
    }

    /// The entries of `m` larger than `cutoff` in magnitude, row by row.
    pub fn with_cutoff(m: &Mat, cutoff: f64) -> Self {
        let rows = (0..m.nrows())
            .map(|i| (0..m.ncols()).filter(|&j| m[(i, j)].abs() > cutoff).map(|j| (j, m[(i, j)])).collect())
            .collect();
        SparseRows { rows }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the matrix has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }

    /// The non-zeros of row `i`, `(column, value)` in ascending columns.
    pub fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.rows[i]
    }

    /// The rows holding at least one stored non-zero.
    pub fn nonzero_rows(&self) -> Vec<usize> {
        (0..self.rows.len()).filter(|&i| !self.rows[i].is_empty()).collect()
    }

    /// `out = A v` for lane vectors (`out` and `v` of length `ncols` / `nrows`).
    #[inline(always)]
    pub fn mul_vec(&self, out: &mut [Lane], v: &[Lane]) {
        for (o, row) in out.iter_mut().zip(&self.rows) {
            let mut acc = ZERO;
            for &(j, a) in row {
                mul_add(&mut acc, a, &v[j]);
            }
            *o = acc;
        }
    }

    /// `out = A v` for one vector (`out` and `v` of length `nrows` / `ncols`).
    pub fn mul_slice(&self, out: &mut [f64], v: &[f64]) {
        for (o, row) in out.iter_mut().zip(&self.rows) {
            *o = row.iter().map(|&(j, a)| a * v[j]).sum();
        }
    }

    /// `out = A M` for a square lane matrix `M` (full, column-major, `n x n`).
    #[inline(always)]
    pub fn mul_full(&self, out: &mut [Lane], m: &[Lane]) {
        let n = self.rows.len();
        for (m_col, out_col) in m.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            self.mul_vec(out_col, m_col);
        }
    }
}

/// Index maps between full (`n x n`, column-major) and packed symmetric storage.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// Dimension `n`.
    pub n: usize,
    /// Packed index of every full entry `(i, j)` at `j n + i` (both triangles).
    pub full_to_packed: Vec<usize>,
    /// `(i, j)`, `i >= j`, of every packed index.
    pub entries: Vec<(usize, usize)>,
    /// Packed indices of the diagonal.
    pub diagonal: Vec<usize>,
}

impl Packing {
    /// The maps for dimension `n`.
    pub fn new(n: usize) -> Self {
        let mut full_to_packed = vec![0; n * n];
        let mut entries = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            for i in j..n {
                full_to_packed[j * n + i] = entries.len();
                full_to_packed[i * n + j] = entries.len();
                entries.push((i, j));
            }
        }
        let diagonal = (0..n).map(|i| full_to_packed[i * n + i]).collect();
        Packing { n, full_to_packed, entries, diagonal }
    }

    /// Number of packed entries, `n (n + 1) / 2`.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether `n = 0`.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The packed form of a symmetric matrix (its lower triangle).
    pub fn pack(&self, m: &Mat) -> Vec<f64> {
        self.entries.iter().map(|&(i, j)| m[(i, j)]).collect()
    }

    /// `out = M M'` packed (`out[e * LANES + t]`, `np` entries) for the lanes of a square
    /// factor `M` (full, column-major: entry `(i, k)` of lane `t` at `(k n + i) LANES + t`), the
    /// form in which the tubes store their internal shapes. In wasm kept out of line, one copy
    /// that callers in the size-optimised crate run as compiled here; natively inlined, into
    /// each instruction set's copy of the batch kernels too.
    #[cfg_attr(target_arch = "wasm32", inline(never))]
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    pub fn gram(&self, out: &mut [f64], m: &[f64]) {
        // Column `j` of the packed lower triangle, two entries at a time: they share the loads
        // of `m_kj`, and their sums (each over ascending `k`, as a plain loop would) do not
        // wait on each other.
        let n = self.n;
        let mut rest = out;
        for j in 0..n {
            let (column, tail) = rest.split_at_mut((n - j) * LANES);
            rest = tail;
            let mut pairs = column.chunks_exact_mut(2 * LANES);
            let mut i = j;
            for pair in &mut pairs {
                gram_block::<2>(pair, m, n, i, j);
                i += 2;
            }
            let single = pairs.into_remainder();
            if !single.is_empty() {
                gram_block::<1>(single, m, n, i, j);
            }
        }
    }

    /// The products `c_ij l_i l_j` of the packed entries (`c` as in
    /// [`crate::pattern::SymmetricPattern::outer_products`]) into `out` (length [`Packing::len`]):
    /// `l' X l` is then a [`dot`] with the packed `X`, so one direction costs `n (n + 1) / 2`
    /// multiply-adds per shape.
    pub fn products_into(&self, out: &mut [f64], l: &[f64]) {
        for (o, &(i, j)) in out.iter_mut().zip(&self.entries) {
            *o = packed_product(l, i, j);
        }
    }

    /// The products of [`Self::products_into`] that can be non-zero (`l_i l_j != 0`), with their
    /// packed indices, in packed order, into `out` (at least `n (n + 1) / 2` long); returns how
    /// many. A quadratic form summed over these ([`sparse_dot`]) is the full one bit for bit:
    /// the skipped terms are exact zeros. Position directions and their images under `A'` have
    /// three non-zeros of ten on a quadrotor, so six products instead of 55.
    pub fn nonzero_products_into(&self, out: &mut [(usize, f64)], l: &[f64]) -> usize {
        let n = self.n;
        let mut count = 0;
        // Column by column, rows downwards: the packed order (see `new`).
        for j in (0..n).filter(|&j| l[j] != 0.0) {
            for i in (j..n).filter(|&i| l[i] != 0.0) {
                out[count] = (self.full_to_packed[j * n + i], packed_product(l, i, j));
                count += 1;
            }
        }
        count
    }
}

/// Packed sizes up to this (`n <= 10`) keep [`with_products`]' and [`with_nonzero_products`]'
/// products on the stack.
const STACK_PRODUCTS: usize = 55;

/// `f` of the products of `l` ([`Packing::products_into`]), on the stack for small packings:
/// the searches for separating directions take thousands of supports per certificate.
#[inline]
pub fn with_products<T>(packing: &Packing, l: &[f64], f: impl FnOnce(&[f64]) -> T) -> T {
    let np = packing.len();
    with_scratch(
        np,
        0.0,
        |out| {
            packing.products_into(out, l);
            np
        },
        f,
    )
}

/// `f` of the non-zero products of `l` ([`Packing::nonzero_products_into`]), on the stack for
/// small packings: the verifier takes thousands of quadratic forms per certificate.
#[inline]
pub fn with_nonzero_products<T>(packing: &Packing, l: &[f64], f: impl FnOnce(&[(usize, f64)]) -> T) -> T {
    with_scratch(packing.len(), (0, 0.0), |out| packing.nonzero_products_into(out, l), f)
}

/// `f` of the products that `fill` writes into a scratch of `len` and counts (on the stack up to
/// `STACK_PRODUCTS`): for products formed by a caller's own rule, e.g. on a pattern's active
/// entries ([`crate::pattern::SymmetricPattern::nonzero_products_into`]).
#[inline]
pub fn with_product_scratch<T>(
    len: usize,
    fill: impl FnOnce(&mut [(usize, f64)]) -> usize,
    f: impl FnOnce(&[(usize, f64)]) -> T,
) -> T {
    with_scratch(len, (0, 0.0), fill, f)
}

/// `f` of the first `fill(buffer)` entries of a buffer of `len` (on the stack up to
/// [`STACK_PRODUCTS`], else on the heap) that `fill` writes.
#[inline(always)]
fn with_scratch<E: Copy, T>(
    len: usize,
    zero: E,
    fill: impl FnOnce(&mut [E]) -> usize,
    f: impl FnOnce(&[E]) -> T,
) -> T {
    if len <= STACK_PRODUCTS {
        let mut stack = [zero; STACK_PRODUCTS];
        let count = fill(&mut stack[..len]);
        f(&stack[..count])
    } else {
        let mut heap = vec![zero; len];
        let count = fill(&mut heap);
        f(&heap[..count])
    }
}

/// `sum x_e p_e` over the `(e, p_e)` of [`Packing::nonzero_products_into`]: the quadratic form
/// `l' X l` of the packed shape `x`.
#[inline]
pub fn sparse_dot(x: &[f64], products: &[(usize, f64)]) -> f64 {
    products.iter().map(|&(e, p)| x[e] * p).sum()
}

/// `out[u] = sum_k M_{i+u,k} M_jk` for `u < W` (`M` full, column-major, `n x n`, lanes
/// interleaved as in [`Packing::gram`]).
#[inline(always)]
fn gram_block<const W: usize>(out: &mut [f64], m: &[f64], n: usize, i: usize, j: usize) {
    let mut acc = [ZERO; W];
    for m_k in m.chunks_exact(n * LANES) {
        let c = &m_k[j * LANES..][..LANES];
        for (w, a) in acc.iter_mut().enumerate() {
            let x = &m_k[(i + w) * LANES..][..LANES];
            for ((a, x), c) in a.iter_mut().zip(x).zip(c) {
                *a += x * c;
            }
        }
    }
    out.copy_from_slice(acc.as_flattened());
}

/// `c_ij l_i l_j` for packed entry `(i, j)`: `c = 1` on the diagonal, 2 off it.
#[inline(always)]
fn packed_product(l: &[f64], i: usize, j: usize) -> f64 {
    if i == j {
        l[i] * l[i]
    } else {
        2.0 * l[i] * l[j]
    }
}

/// `sum_e x_e ll_e` lane-wise: with `ll` from [`crate::pattern::SymmetricPattern::outer_products`]
/// of `l`, the quadratic form `l' X l` of a shape `X` on the same entries.
#[inline(always)]
pub fn lane_quad_form(x: &[Lane], ll: &[Lane]) -> Lane {
    let mut acc = ZERO;
    for (x, p) in x.iter().zip(ll) {
        mul_add_lanes(&mut acc, x, p);
    }
    acc
}

/// [`lane_quad_form`] for a shape shared by all lanes (scalar entries).
#[inline(always)]
pub fn lane_quad_form_shared(x: &[f64], ll: &[Lane]) -> Lane {
    let mut acc = ZERO;
    for (&x, p) in x.iter().zip(ll) {
        mul_add(&mut acc, x, p);
    }
    acc
}

/// `max(0, x)`, NaN to 0: `x.max(0.0)`'s value for every `x` (`-0.0` and negatives give `+0.0`),
/// as a comparison: in wasm `f64::max` is a call to `fmax`, which the verifier's per-step sums
/// made thousands of times per bound.
#[inline(always)]
pub fn clamped(x: f64) -> f64 {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// One sample's lane blocks in a tube's lane-interleaved storage: `batches` blocks of
/// `[stored entry][LANES]`, the first at `first`, each `stride` after the previous. Entries are
/// addressed by their slot in the block ([`crate::pattern::SymmetricPattern::slots`]; [`ABSENT`] reads as
/// zeros). Every lane holds a shape (a last batch's extra lanes repeat its last direction), so a
/// least value over all lanes is the least over the directions.
#[derive(Debug, Clone, Copy)]
pub struct SampleBlocks<'a> {
    /// The storage.
    pub storage: &'a [f64],
    /// Where the first block starts.
    pub first: usize,
    /// From one block to the next.
    pub stride: usize,
    /// Number of blocks.
    pub batches: usize,
}

/// What an [`ABSENT`] slot reads as.
static ZERO_LANE: Lane = ZERO;

impl SampleBlocks<'_> {
    /// The lanes of the entry in `slot` of block `b`.
    #[inline(always)]
    fn entry(&self, b: usize, slot: usize) -> &[f64] {
        if slot == ABSENT {
            return &ZERO_LANE;
        }
        &self.storage[self.first + b * self.stride + slot * LANES..][..LANES]
    }
}

/// Appends the lanes of the entries in the slots `at` of every block, block by block, to
/// `groups` (`[block][entry][lane]`, the form [`least_lane_form`] reads).
pub fn gather_entries(blocks: SampleBlocks<'_>, at: &[usize], groups: &mut Vec<Lane>) {
    groups.reserve(blocks.batches * at.len());
    for b in 0..blocks.batches {
        for &e in at {
            let mut lane = ZERO;
            lane.copy_from_slice(blocks.entry(b, e));
            groups.push(lane);
        }
    }
}

/// `out[i] = min_d max(0, (X_d)_ii)` over the sample's shapes, for the slots `diagonal` of the
/// diagonal entries (`+inf` without blocks): lane by lane across the blocks,
/// then across the lanes, so that no comparison waits on the previous one.
pub fn least_clamped_diagonal(blocks: SampleBlocks<'_>, diagonal: &[usize], out: &mut [f64]) {
    // Natively on AVX2 where the CPU has it, as [`least_lane_form`].
    #[cfg(target_arch = "x86_64")]
    if crate::batch::Isa::Avx2.is_supported() {
        // SAFETY: this CPU supports AVX2, checked just above.
        #[allow(unsafe_code)]
        return unsafe { x86::least_clamped_diagonal_avx2(blocks, diagonal, out) };
    }
    least_clamped_diagonal_baseline(blocks, diagonal, out);
}

/// [`least_clamped_diagonal`] for the target's default instruction set (in wasm `simd128`, the
/// copy below).
#[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
#[inline(always)]
fn least_clamped_diagonal_baseline(blocks: SampleBlocks<'_>, diagonal: &[usize], out: &mut [f64]) {
    for (o, &e) in out.iter_mut().zip(diagonal) {
        let mut least = [f64::INFINITY; LANES];
        for b in 0..blocks.batches {
            for (v, &x) in least.iter_mut().zip(blocks.entry(b, e)) {
                let x = clamped(x);
                *v = if x < *v { x } else { *v };
            }
        }
        *o = lane_minimum(least);
    }
}

/// [`least_clamped_diagonal`] in wasm `simd128`, two lanes per instruction written out: LLVM
/// keeps the portable loop's clamp-then-minimum scalar there (about 4% of a plain-wasm quadrotor
/// `solve`). The same bits: `pmax(0, x)` is `0 < x ? x : 0`, [`clamped`] (NaN and -0.0 to
/// +0.0), and `pmin(m, x)` is `x < m ? x : m`.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
#[inline(always)]
fn least_clamped_diagonal_baseline(blocks: SampleBlocks<'_>, diagonal: &[usize], out: &mut [f64]) {
    use core::arch::wasm32::{f64x2, f64x2_extract_lane, f64x2_pmax, f64x2_pmin, v128};
    let zero = f64x2(0.0, 0.0);
    for (o, &e) in out.iter_mut().zip(diagonal) {
        let mut least: [v128; LANES / 2] = [f64x2(f64::INFINITY, f64::INFINITY); LANES / 2];
        for b in 0..blocks.batches {
            for (m, pair) in least.iter_mut().zip(blocks.entry(b, e).chunks_exact(2)) {
                *m = f64x2_pmin(*m, f64x2_pmax(zero, f64x2(pair[0], pair[1])));
            }
        }
        let mut lanes = ZERO;
        for (pair, m) in lanes.chunks_exact_mut(2).zip(&least) {
            pair[0] = f64x2_extract_lane::<0>(*m);
            pair[1] = f64x2_extract_lane::<1>(*m);
        }
        *o = lane_minimum(lanes);
    }
}

/// `min_t v[t]`, pairwise (exact: a minimum does not round).
#[inline(always)]
fn lane_minimum(mut v: Lane) -> f64 {
    let mut width = LANES / 2;
    while width > 0 {
        for t in 0..width {
            v[t] = if v[t + width] < v[t] { v[t + width] } else { v[t] };
        }
        width /= 2;
    }
    v[0]
}

/// `sum_e x_e p_e` over the non-zero products `(e, p)` ([`Packing::nonzero_products_into`])
/// for every lane of a lane-interleaved block of packed shapes (`block[e * LANES + t]`): each
/// lane's sum in the products' order from -0.0, the bits of a [`sparse_dot`] of that lane's
/// shape, [`LANES`] shapes per multiply-add.
pub fn block_sparse_forms(block: &[f64], products: &[(usize, f64)]) -> Lane {
    let mut forms = [-0.0; LANES];
    for &(e, p) in products {
        for (form, x) in forms.iter_mut().zip(&block[e * LANES..(e + 1) * LANES]) {
            *form += x * p;
        }
    }
    forms
}

/// `min` over groups and lanes of `sum_e x_e ll_e`, for shapes stored [`LANES`] to a group,
/// entry-major (`groups[g * ll.len() + e][t]`): the least quadratic form of
/// many shapes along one direction, [`LANES`] shapes per multiply-add. Each shape's sum keeps its
/// order (the bits of a [`dot`]); `+inf` for no group (and for an empty `ll`, where the
/// groups cannot say how many shapes there are: callers handle `0 x 0` shapes themselves).
pub fn least_lane_form(groups: &[Lane], ll: &[f64]) -> f64 {
    // The verifier's searches call this some hundred thousand times per solve: natively on AVX2
    // where the CPU has it (four lanes per instruction instead of SSE2's two; the same bits).
    #[cfg(target_arch = "x86_64")]
    if crate::batch::Isa::Avx2.is_supported() {
        // SAFETY: this CPU supports AVX2, checked just above.
        #[allow(unsafe_code)]
        return unsafe { x86::least_lane_form_avx2(groups, ll) };
    }
    least_lane_form_baseline(groups, ll)
}

/// The native instruction sets' copies of the verifier's lane kernels.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{least_clamped_diagonal_baseline, least_lane_form_baseline, Lane, SampleBlocks};

    #[target_feature(enable = "avx2")]
    pub(super) fn least_lane_form_avx2(groups: &[Lane], ll: &[f64]) -> f64 {
        least_lane_form_baseline(groups, ll)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn least_clamped_diagonal_avx2(blocks: SampleBlocks<'_>, diagonal: &[usize], out: &mut [f64]) {
        least_clamped_diagonal_baseline(blocks, diagonal, out);
    }
}

/// [`least_lane_form`] for the target's default instruction set.
#[inline(always)]
fn least_lane_form_baseline(groups: &[Lane], ll: &[f64]) -> f64 {
    if ll.is_empty() {
        return f64::INFINITY;
    }
    // Lane by lane across the groups, then across the lanes: no comparison waits on the
    // previous one (a minimum does not round, so the order does not change it).
    let mut least = [f64::INFINITY; LANES];
    for group in groups.chunks_exact(ll.len()) {
        let mut q = ZERO;
        for (x, &p) in group.iter().zip(ll) {
            mul_add(&mut q, p, x);
        }
        for (m, &v) in least.iter_mut().zip(&q) {
            *m = if v < *m { v } else { *m };
        }
    }
    lane_minimum(least)
}

/// Copies lane `t` of a packed lane matrix into a full column-major `n x n` slice.
#[cfg(test)]
fn unpack_lane(out: &mut [f64], x: &[Lane], packing: &Packing, t: usize) {
    for (o, &p) in out.iter_mut().zip(&packing.full_to_packed) {
        *o = x[p][t];
    }
}

/// The full symmetric matrix of a packed one.
pub fn unpack(packed: &[f64], packing: &Packing) -> Mat {
    let n = packing.n;
    Mat::from_iterator(n, n, packing.full_to_packed.iter().map(|&p| packed[p]))
}

/// `l' X l` for a packed `X` (no copy, no scratch; the same bits as a [`dot`] with
/// [`Packing::products_into`]).
pub fn packed_quad_form(packed: &[f64], packing: &Packing, l: &[f64]) -> f64 {
    with_nonzero_products(packing, l, |products| sparse_dot(packed, products))
}

/// `sum_e a_e b_e`; with `b` from [`Packing::products_into`] of `l`, the quadratic form `l' A l`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{Sandwich, SymmetricPattern};

    fn lanes_of(m: &Mat, scale: [f64; LANES]) -> Vec<Lane> {
        m.as_slice().iter().map(|v| scale.map(|s| s * v)).collect()
    }

    #[test]
    fn lane_kernels_match_the_dense_products_and_are_exactly_symmetric() {
        let a = Mat::from_row_slice(
            4,
            4,
            &[1.0, 0.5, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.2, 1.0, 0.0, 0.3, 0.0, 0.0, 0.9],
        );
        let rows = SparseRows::new(&a);
        assert_eq!(rows.nnz(), 8);
        let packing = Packing::new(4);
        let m = Mat::from_fn(4, 4, |i, j| ((i * 7 + j * 3) % 5) as f64 - 1.5);
        let x = &m * m.transpose();
        let scales: [f64; LANES] = std::array::from_fn(|t| [1.0, -2.0, 0.5, 3.0][t % 4] * (1 + t / 4) as f64);
        let x_lanes: Vec<Lane> = packing.pack(&x).iter().map(|v| scales.map(|s| s * s * v)).collect();
        let dense = SymmetricPattern::dense(&packing);
        let sandwich = Sandwich::compile(&rows, &dense, &packing);
        let (mut out, mut tmp) = (vec![ZERO; packing.len()], vec![ZERO; sandwich.scratch_len()]);
        sandwich.apply(&mut out, &x_lanes, &mut tmp);
        let expected = &a * &x * a.transpose();
        let mut full = vec![0.0; 16];
        for (t, s) in scales.iter().enumerate() {
            unpack_lane(&mut full, &out, &packing, t);
            let got = Mat::from_column_slice(4, 4, &full);
            assert!((&got - &expected * (s * s)).norm() < 1e-11 * (1.0 + s * s));
            assert_eq!(got, got.transpose());
        }
        let m_lanes = lanes_of(&m, scales);
        let mut am = vec![ZERO; 16];
        rows.mul_full(&mut am, &m_lanes);
        let mut gram = vec![ZERO; packing.len()];
        packing.gram(gram.as_flattened_mut(), m_lanes.as_flattened());
        for (t, s) in scales.iter().enumerate() {
            let got: Vec<f64> = am.iter().map(|v| v[t]).collect();
            assert!((Mat::from_column_slice(4, 4, &got) - &a * &m * *s).norm() < 1e-12 * (1.0 + s.abs()));
            unpack_lane(&mut full, &gram, &packing, t);
            assert!((Mat::from_column_slice(4, 4, &full) - &x * (s * s)).norm() < 1e-11 * (1.0 + s * s));
        }
    }

    #[test]
    fn the_gram_of_stored_factors_takes_each_sum_in_order() {
        let n = 5;
        let packing = Packing::new(n);
        let m: Vec<Lane> = (0..n * n)
            .map(|e| std::array::from_fn(|t| ((e * 31 + t * 17) % 13) as f64 / 7.0 - 0.9))
            .collect();
        let mut gram = vec![f64::NAN; packing.len() * LANES];
        packing.gram(&mut gram, m.as_flattened());
        let gram: Vec<Lane> = gram.chunks_exact(LANES).map(|c| std::array::from_fn(|t| c[t])).collect();
        for (e, &(i, j)) in packing.entries.iter().enumerate() {
            for t in 0..LANES {
                // Each entry's sum over ascending `k` from 0, as a plain loop would take it.
                let expected = (0..n).fold(0.0, |acc, k| acc + m[k * n + i][t] * m[k * n + j][t]);
                assert_eq!(gram[e][t].to_bits(), expected.to_bits(), "entry {e} lane {t}");
            }
        }
    }

    #[test]
    fn packed_quadratic_forms_traces_and_maxima_match_the_full_ones() {
        let packing = Packing::new(3);
        let x = Mat::from_row_slice(3, 3, &[4.0, -1.0, 0.5, -1.0, 3.0, -7.0, 0.5, -7.0, 2.0]);
        let rows = [[1.0, 0.0, 2.0, -1.0], [0.5, 1.0, 0.0, 1.0], [-1.0, 0.0, 1.0, 3.0]];
        let l: Vec<Lane> = rows.iter().map(|r| std::array::from_fn(|t| r[t % 4])).collect();
        let dense = SymmetricPattern::dense(&packing);
        let mut ll = vec![ZERO; packing.len()];
        dense.outer_products(&mut ll, &l);
        let xl: Vec<Lane> = dense.gather_lanes(&x);
        let lane = lane_quad_form(&xl, &ll);
        let shared = lane_quad_form_shared(&dense.gather(&x), &ll);
        for t in 0..LANES {
            let v = crate::Vector::from_iterator(3, l.iter().map(|li| li[t]));
            let expected = v.dot(&(&x * &v));
            assert!((lane[t] - expected).abs() < 1e-12 && (shared[t] - expected).abs() < 1e-12);
        }
        assert_eq!(dense.size(&xl)[0], 9.0);
        let indefinite: Vec<Lane> = xl.iter().map(|v| v.map(|x| -x)).collect();
        assert_eq!(dense.size(&indefinite)[0], 7.0);
        assert_eq!(dense.size(&vec![ZERO; 6])[0], 0.0);
    }

    /// The verifier's lane kernels, dispatched (AVX2 where this CPU has it, else the baseline
    /// itself), against their baseline copies, bit for bit: as the tube kernels' instruction sets
    /// are checked in reachguard's `reach::tube` tests.
    #[test]
    fn the_verifier_kernels_give_the_baselines_bits_on_this_cpu() {
        // Magnitudes over many orders, signs mixed, so that any reordering or fusing would show.
        let value = |i: usize| ((i * 37 % 101) as f64 - 50.0) * 10f64.powi((i % 9) as i32 - 4);
        let (np, batches) = (13, 3);
        let ll: Vec<f64> = (0..np).map(|e| value(7 * e + 3)).collect();
        let groups: Vec<Lane> =
            (0..batches * np).map(|e| std::array::from_fn(|t| value(e * LANES + t))).collect();
        assert_eq!(least_lane_form(&groups, &ll).to_bits(), least_lane_form_baseline(&groups, &ll).to_bits());
        // Positive variances (negatives would clamp every minimum to 0, which proves nothing).
        let storage: Vec<f64> = (0..batches * np * LANES + 5).map(|i| value(i).abs() + 1e-3).collect();
        let blocks = SampleBlocks { storage: &storage, first: 5, stride: np * LANES, batches };
        let diagonal = [0, 4, 9, 12];
        let (mut dispatched, mut baseline) = ([f64::NAN; 4], [f64::NAN; 4]);
        least_clamped_diagonal(blocks, &diagonal, &mut dispatched);
        least_clamped_diagonal_baseline(blocks, &diagonal, &mut baseline);
        assert_eq!(dispatched.map(f64::to_bits), baseline.map(f64::to_bits));
    }

    /// `clamped` stands in for `x.max(0.0)` in the verifier's sums: the same value for every
    /// input, and never a negative zero (whose root would be `-0.0`).
    #[test]
    fn clamped_is_max_with_zero_and_never_negative_zero() {
        for x in [f64::NAN, f64::NEG_INFINITY, -1.0, -1e-300, -0.0, 0.0, 1e-300, 2.5, f64::INFINITY] {
            let c = clamped(x);
            assert_eq!(c, x.max(0.0), "{x}");
            assert!(c.is_sign_positive() && !c.is_nan(), "{x} -> {c}");
        }
    }

    #[test]
    fn the_sample_minima_are_the_plain_minima_over_the_shapes() {
        // Two blocks of two packed entries, 3 samples apart in the storage; NaN and negatives clamp to 0.
        let value = |b: usize, e: usize, t: usize| ((b * 13 + e * 7 + t * 5) % 11) as f64 - 2.5;
        let (np, stride) = (2, 3 * 2 * LANES);
        let mut storage = vec![f64::NAN; stride + np * LANES + 4];
        for b in 0..2 {
            for e in 0..np {
                for t in 0..LANES {
                    storage[4 + b * stride + e * LANES + t] = value(b, e, t);
                }
            }
        }
        storage[4 + LANES + 3] = f64::NAN;
        let blocks = SampleBlocks { storage: &storage, first: 4, stride, batches: 2 };
        let shapes = |f: &dyn Fn(usize, usize, usize) -> f64| -> Vec<[f64; 2]> {
            (0..2).flat_map(|b| (0..LANES).map(move |t| [f(b, 0, t), f(b, 1, t)])).collect()
        };
        let clamp = |x: f64| if x > 0.0 { x } else { 0.0 };
        let stored = |b: usize, e: usize, t: usize| clamp(storage[4 + b * stride + e * LANES + t]);
        let all = shapes(&stored);
        let mut out = [f64::NAN; 2];
        least_clamped_diagonal(blocks, &[0, 1], &mut out);
        for (i, o) in out.iter().enumerate() {
            assert_eq!(*o, all.iter().map(|x| x[i]).fold(f64::INFINITY, f64::min));
        }
        let none = SampleBlocks { batches: 0, ..blocks };
        least_clamped_diagonal(none, &[0, 1], &mut out);
        assert_eq!(out, [f64::INFINITY; 2]);
        // An absent slot (a structural zero, not stored) reads as zeros.
        least_clamped_diagonal(blocks, &[ABSENT, 1], &mut out);
        assert_eq!(out[0].to_bits(), 0.0_f64.to_bits());
        let mut groups = Vec::new();
        gather_entries(blocks, &[1, ABSENT], &mut groups);
        assert_eq!(groups.len(), 4);
        assert!(groups[1] == ZERO && groups[3] == ZERO);
        assert!((0..LANES).all(|t| groups[2][t].to_bits() == storage[4 + stride + LANES + t].to_bits()));
    }

    #[test]
    fn forms_over_the_nonzero_products_are_the_full_forms_bit_for_bit() {
        let n = 12;
        let packing = Packing::new(n);
        let m = Mat::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 7) as f64 - 2.9);
        let x = &m * m.transpose();
        let packed: Vec<f64> = packing.entries.iter().map(|&(i, j)| x[(i, j)]).collect();
        let mut full = vec![0.0; packing.len()];
        let mut sparse = vec![(0, 0.0); packing.len()];
        // Dense, one and three non-zeros, and all zero; n = 12 takes the heap path.
        let zeros = vec![0.0; n];
        let mut single = zeros.clone();
        single[7] = -0.3;
        let triple: Vec<f64> = (0..n).map(|i| if i % 5 == 1 { 0.1 * i as f64 - 0.45 } else { 0.0 }).collect();
        let dense: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        for l in [dense, single, triple, zeros] {
            packing.products_into(&mut full, &l);
            let count = packing.nonzero_products_into(&mut sparse, &l);
            let nonzero = l.iter().filter(|v| **v != 0.0).count();
            assert_eq!(count, nonzero * (nonzero + 1) / 2);
            assert!(sparse[..count].windows(2).all(|w| w[0].0 < w[1].0), "packed order");
            let expected = dot(&packed, &full);
            // Equal up to the sign of an exact zero (an empty sum is -0).
            let magnitude = |v: f64| v.to_bits() & !(1 << 63);
            assert_eq!(magnitude(sparse_dot(&packed, &sparse[..count])), magnitude(expected));
            assert_eq!(packed_quad_form(&packed, &packing, &l), sparse_dot(&packed, &sparse[..count]));
        }
        // The stack path (n <= 10) gives the same as the products.
        let small = Packing::new(4);
        let l = [0.0, 1.5, 0.0, -2.0];
        let x4: Vec<f64> = (0..small.len()).map(|e| e as f64 + 0.5).collect();
        let mut ll = vec![0.0; small.len()];
        small.products_into(&mut ll, &l);
        assert_eq!(packed_quad_form(&x4, &small, &l), dot(&x4, &ll));
    }
}
