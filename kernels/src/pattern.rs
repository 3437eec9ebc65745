//! The entries of the external shapes that can be non-zero, and `Phi X Phi'` on those alone.
//!
//! The external recursion `X_{k+1} = c_Y Phi X_k Phi' + sum_i c_i h W_i` only ever sums the
//! products of `Phi`, `X_0` and the `W_i`, so an entry that none of these products reaches
//! stays exactly zero for every direction and every step. Models with decoupled axes leave many:
//! the quadrotor's x, y and z chains (4 + 4 + 2 states) keep 23 of the 55 packed entries. The
//! kernels store and update only the [`SymmetricPattern`]'s entries ("active"), and
//! [`Sandwich`] is `Phi X Phi'` compiled for them.
//!
//! Skipping a structural zero removes a term `a * 0` from a sum that keeps its order, and
//! adding `+-0` leaves a finite sum as it is, so the active entries are the same bits as the
//! dense kernel's (only an overflow, caught anyway by the batch's finiteness probe, could
//! differ: `inf * 0` is NaN).

use crate::lanes::{mul_add, Lane, Packing, SparseRows, LANES, ZERO};
use crate::Mat;

/// The slot in [`SymmetricPattern::slots`] of an entry that is not active: a structural zero,
/// not stored.
pub const ABSENT: usize = usize::MAX;

/// The lower-triangle entries that may be non-zero, in packed order.
#[derive(Debug, Clone, PartialEq)]
pub struct SymmetricPattern {
    /// Packed index (see [`Packing`]) of every active entry.
    pub packed: Vec<usize>,
    /// Per packed index, the active index of that entry, or [`ABSENT`]: where a shape stored on
    /// the active entries alone (as a tube stores its external shapes) keeps it.
    pub slots: Vec<usize>,
    /// `(i, j)`, `i >= j`, of every active entry.
    pub entries: Vec<(usize, usize)>,
    /// Active indices of the diagonal entries that are active, in row order.
    pub diagonal: Vec<usize>,
}

impl SymmetricPattern {
    /// The smallest pattern holding the non-zeros of every seed (symmetric matrices: `X_0`
    /// and the `h W_i`) and closed under `X -> Phi X Phi'` (structurally: no cancellation is
    /// assumed), so that it holds every shape of the recursion.
    pub fn closure(phi: &SparseRows, seeds: &[&Mat], packing: &Packing) -> Self {
        let n = packing.n;
        let mut mask = vec![false; n * n];
        for seed in seeds {
            for (slot, v) in mask.iter_mut().zip(seed.iter()) {
                *slot |= *v != 0.0;
            }
        }
        symmetrise(&mut mask, n);
        while grow_by_sandwich(&mut mask, phi, n) {}
        Self::from_mask(&mask, packing)
    }

    /// Every entry active: the dense kernel.
    pub fn dense(packing: &Packing) -> Self {
        Self::from_mask(&vec![true; packing.n * packing.n], packing)
    }

    fn from_mask(mask: &[bool], packing: &Packing) -> Self {
        let n = packing.n;
        let (mut packed, mut entries, mut diagonal) = (Vec::new(), Vec::new(), Vec::new());
        let mut slots = vec![ABSENT; packing.len()];
        for (p, &(i, j)) in packing.entries.iter().enumerate() {
            if mask[j * n + i] {
                if i == j {
                    diagonal.push(packed.len());
                }
                slots[p] = packed.len();
                packed.push(p);
                entries.push((i, j));
            }
        }
        SymmetricPattern { packed, slots, entries, diagonal }
    }

    /// Number of active entries.
    pub fn len(&self) -> usize {
        self.packed.len()
    }

    /// Whether no entry is active (`n = 0`, or every seed zero).
    pub fn is_empty(&self) -> bool {
        self.packed.is_empty()
    }

    /// The active entries of a symmetric matrix.
    pub fn gather(&self, m: &Mat) -> Vec<f64> {
        self.entries.iter().map(|&(i, j)| m[(i, j)]).collect()
    }

    /// The products `c_ij l_i l_j` of the active entries that can be non-zero (`l_i l_j != 0`),
    /// with their active indices, in order, into `out` (at least [`Self::len`] long); returns
    /// how many: [`Packing::nonzero_products_into`] for a shape stored on the active entries
    /// (the inactive ones are zeros, whose terms it leaves out as it leaves out those of the
    /// zeros of `l`).
    pub fn nonzero_products_into(&self, out: &mut [(usize, f64)], l: &[f64]) -> usize {
        let mut count = 0;
        for (s, &(i, j)) in self.entries.iter().enumerate() {
            if l[i] != 0.0 && l[j] != 0.0 {
                out[count] = (s, if i == j { l[i] * l[i] } else { 2.0 * l[i] * l[j] });
                count += 1;
            }
        }
        count
    }

    /// The active entries of a symmetric matrix, broadcast to lanes.
    pub fn gather_lanes(&self, m: &Mat) -> Vec<Lane> {
        self.entries.iter().map(|&(i, j)| [m[(i, j)]; LANES]).collect()
    }
}

impl SymmetricPattern {
    /// The products `c_ij l_i l_j` of the active entries, `c = 1` on the diagonal and 2 off
    /// it, so that `l' X l = sum_e X_e ll_e` ([`crate::lanes::lane_quad_form`]).
    #[inline(always)]
    pub fn outer_products(&self, out: &mut [Lane], l: &[Lane]) {
        for (o, &(i, j)) in out.iter_mut().zip(&self.entries) {
            let c = if i == j { 1.0 } else { 2.0 };
            for t in 0..LANES {
                o[t] = c * l[i][t] * l[j][t];
            }
        }
    }

    /// `l' X l` of one shape `X` given on the active entries (inactive ones are zeros), with
    /// no scratch: the cheap form for a single direction. Four partial sums, so that the adds
    /// do not wait on each other (the rigorous support bound runs this once per step).
    pub fn quad_form(&self, x: &[f64], l: &[f64]) -> f64 {
        let term =
            |&(i, j): &(usize, usize), x: f64| if i == j { x * l[i] * l[i] } else { 2.0 * x * l[i] * l[j] };
        let mut acc = [0.0; 4];
        let (entries, x_head) = (self.entries.chunks_exact(4), x.chunks_exact(4));
        let (entries_tail, x_tail) = (entries.remainder(), x_head.remainder());
        for (e, x) in entries.zip(x_head) {
            for k in 0..4 {
                acc[k] += term(&e[k], x[k]);
            }
        }
        for (e, &x) in entries_tail.iter().zip(x_tail) {
            acc[0] += term(e, x);
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// Lane-wise size of a shape on the active entries, for the external-sum weight floor: its
    /// trace, or `max_ij |X_ij|` where the trace is not positive (0 only for `X = 0`). For a PSD
    /// `X` this is reachguard's `ellipsoid::minkowski::weight_floor`'s `max(trace, max |X_ij|)`:
    /// the trace is the larger. (The inactive entries are zeros, which change neither.)
    #[inline(always)]
    pub fn size(&self, x: &[Lane]) -> Lane {
        let mut trace = ZERO;
        for &e in &self.diagonal {
            for t in 0..LANES {
                trace[t] += x[e][t];
            }
        }
        for t in 0..LANES {
            if trace[t].is_nan() || trace[t] <= 0.0 {
                trace[t] = x.iter().fold(0.0_f64, |m, v| m.max(v[t].abs()));
            }
        }
        trace
    }
}

fn symmetrise(mask: &mut [bool], n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            let either = mask[j * n + i] || mask[i * n + j];
            mask[j * n + i] = either;
            mask[i * n + j] = either;
        }
    }
}

/// Adds the structural non-zeros of `Phi X Phi'` to the mask of `X`; returns whether it grew.
fn grow_by_sandwich(mask: &mut [bool], phi: &SparseRows, n: usize) -> bool {
    let mut grew = false;
    for i in 0..n {
        for j in 0..=i {
            if mask[j * n + i] {
                continue;
            }
            let reached = phi.row(i).iter().any(|&(k, _)| phi.row(j).iter().any(|&(l, _)| mask[l * n + k]));
            if reached {
                mask[j * n + i] = true;
                mask[i * n + j] = true;
                grew = true;
            }
        }
    }
    grew
}

/// `Phi X Phi'` on a [`SymmetricPattern`]'s entries, compiled into two lists of terms: the
/// needed entries of `T = Phi X` (`T_ik = sum_l Phi_il X_lk`), then the active entries of
/// `T Phi'` (`sum_k T_ik Phi_jk`), each sum over the structural non-zeros in ascending order.
#[derive(Debug, Clone, PartialEq)]
pub struct Sandwich {
    /// Per needed entry of `T`, the end of its terms in `t_terms`.
    t_ends: Vec<u32>,
    /// `(active index into X, Phi_il)`.
    t_terms: Vec<(u32, f64)>,
    /// Per active entry of the result, the end of its terms in `out_terms`.
    out_ends: Vec<u32>,
    /// `(index into T's needed entries, Phi_jk)`.
    out_terms: Vec<(u32, f64)>,
}

impl Sandwich {
    /// Compiles `X -> Phi X Phi'` for `X` and the result on `pattern` (which must be closed
    /// under it, as [`SymmetricPattern::closure`] is).
    pub fn compile(phi: &SparseRows, pattern: &SymmetricPattern, packing: &Packing) -> Self {
        let n = packing.n;
        let mut active_index = vec![u32::MAX; n * n];
        for (a, &(i, j)) in pattern.entries.iter().enumerate() {
            active_index[j * n + i] = a as u32;
            active_index[i * n + j] = a as u32;
        }
        let mut t_slot = vec![u32::MAX; n * n];
        let (mut t_ends, mut t_terms) = (Vec::new(), Vec::new());
        let (mut out_ends, mut out_terms) = (Vec::new(), Vec::new());
        for &(i, j) in &pattern.entries {
            for &(k, phi_jk) in phi.row(j) {
                let slot = &mut t_slot[k * n + i];
                if *slot == u32::MAX {
                    let terms = phi.row(i).iter().filter_map(|&(l, phi_il)| {
                        let x = active_index[k * n + l];
                        (x != u32::MAX).then_some((x, phi_il))
                    });
                    let before = t_terms.len();
                    t_terms.extend(terms);
                    if t_terms.len() == before {
                        continue; // T_ik is a structural zero
                    }
                    *slot = t_ends.len() as u32;
                    t_ends.push(t_terms.len() as u32);
                }
                out_terms.push((*slot, phi_jk));
            }
            out_ends.push(out_terms.len() as u32);
        }
        Sandwich { t_ends, t_terms, out_ends, out_terms }
    }

    /// Entries of `T = Phi X` it computes (the scratch [`Sandwich::apply`] needs).
    pub fn scratch_len(&self) -> usize {
        self.t_ends.len()
    }

    /// Multiply-adds per lane of one [`Sandwich::apply`].
    pub fn madds(&self) -> usize {
        self.t_terms.len() + self.out_terms.len()
    }

    /// `out = Phi X Phi'` on the active entries (`x` and `out` indexed as the pattern), exactly
    /// symmetric; `t` is scratch of [`Sandwich::scratch_len`] lanes.
    #[inline(always)]
    pub fn apply(&self, out: &mut [Lane], x: &[Lane], t: &mut [Lane]) {
        let mut start = 0;
        for (t, &end) in t.iter_mut().zip(&self.t_ends) {
            let mut acc = ZERO;
            for &(l, a) in &self.t_terms[start..end as usize] {
                mul_add(&mut acc, a, &x[l as usize]);
            }
            *t = acc;
            start = end as usize;
        }
        let mut start = 0;
        for (o, &end) in out.iter_mut().zip(&self.out_ends) {
            let mut acc = ZERO;
            for &(k, a) in &self.out_terms[start..end as usize] {
                mul_add(&mut acc, a, &t[k as usize]);
            }
            *o = acc;
            start = end as usize;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two decoupled chains, `(0, 1)` and `(2, 3, 4)`, of a 5-state system.
    fn block_phi() -> Mat {
        Mat::from_row_slice(
            5,
            5,
            &[
                1.0, 0.5, 0.0, 0.0, 0.0, //
                0.0, 0.9, 0.0, 0.0, 0.0, //
                0.0, 0.0, 1.0, 0.2, 0.1, //
                0.0, 0.0, 0.0, 1.0, 0.3, //
                0.0, 0.0, 0.0, 0.0, 0.8,
            ],
        )
    }

    /// `block_phi` and a shape on its two blocks, with their pattern.
    struct Fixture {
        phi_m: Mat,
        packing: Packing,
        phi: SparseRows,
        block: Mat,
        pattern: SymmetricPattern,
    }

    fn fixture() -> Fixture {
        let phi_m = block_phi();
        let packing = Packing::new(5);
        let phi = SparseRows::new(&phi_m);
        let block =
            Mat::from_fn(5, 5, |i, j| if (i < 2) == (j < 2) { 1.0 / (1 + i + j) as f64 } else { 0.0 });
        let pattern = SymmetricPattern::closure(&phi, &[&block], &packing);
        Fixture { phi_m, packing, phi, block, pattern }
    }

    #[test]
    fn the_closure_of_block_diagonal_seeds_keeps_the_blocks() {
        let packing = Packing::new(5);
        let phi = SparseRows::new(&block_phi());
        let x0 = Mat::from_diagonal_element(5, 5, 1.0);
        let pattern = SymmetricPattern::closure(&phi, &[&x0], &packing);
        // 3 + 6 entries of the two blocks' lower triangles.
        assert_eq!(pattern.len(), 9);
        assert!(pattern.entries.iter().all(|&(i, j)| (i < 2) == (j < 2)));
        assert_eq!(pattern.diagonal.len(), 5);
        // A seed coupling the blocks makes everything reachable from it active.
        let mut coupled = x0.clone();
        coupled[(4, 1)] = 0.1;
        coupled[(1, 4)] = 0.1;
        assert_eq!(SymmetricPattern::closure(&phi, &[&x0, &coupled], &packing).len(), 15);
    }

    #[test]
    fn the_compiled_sandwich_matches_the_dense_product_bit_for_bit_on_its_pattern() {
        let Fixture { phi_m, packing, phi, block, pattern } = fixture();
        let dense = SymmetricPattern::dense(&packing);
        let sparse = Sandwich::compile(&phi, &pattern, &packing);
        let full = Sandwich::compile(&phi, &dense, &packing);
        assert!(sparse.madds() < full.madds());
        let scale: Lane = std::array::from_fn(|t| 1.0 + t as f64);
        let x_of = |p: &SymmetricPattern| -> Vec<Lane> {
            p.gather(&block).iter().map(|v| scale.map(|s| s * v)).collect()
        };
        let run = |s: &Sandwich, p: &SymmetricPattern| {
            let (mut out, mut t) = (vec![ZERO; p.len()], vec![ZERO; s.scratch_len()]);
            s.apply(&mut out, &x_of(p), &mut t);
            out
        };
        let (got, want) = (run(&sparse, &pattern), run(&full, &dense));
        let expected = &phi_m * &block * phi_m.transpose();
        for (a, &(i, j)) in dense.entries.iter().enumerate() {
            match pattern.entries.iter().position(|&e| e == (i, j)) {
                Some(s) => assert!(got[s] == want[a], "entry ({i}, {j}) differs"),
                None => assert!(want[a] == ZERO, "entry ({i}, {j}) is not a structural zero"),
            }
            for t in 0..LANES {
                assert!((want[a][t] - scale[t] * expected[(i, j)]).abs() < 1e-12 * scale[t]);
            }
        }
    }

    #[test]
    fn the_scalar_forms_match_the_dense_products() {
        let Fixture { phi_m, packing, phi, block, pattern } = fixture();
        let l = [0.3, -1.2, 0.7, 2.0, -0.4];
        let v = crate::Vector::from_column_slice(&l);
        let want = v.dot(&(&block * &v));
        let got = pattern.quad_form(&pattern.gather(&block), &l);
        assert!((got - want).abs() < 1e-14 * want.abs(), "{got} vs {want}");
        let mut out = [0.0; 5];
        phi.mul_slice(&mut out, &l);
        let expected = &phi_m * &v;
        assert!(out.iter().zip(expected.iter()).all(|(a, b)| (a - b).abs() < 1e-15));
        let mut ll = vec![0.0; packing.len()];
        packing.products_into(&mut ll, &l);
        let packed = packing.pack(&block);
        assert!(crate::lanes::dot(&packed, &ll) == crate::lanes::packed_quad_form(&packed, &packing, &l));
        assert!((crate::lanes::dot(&packed, &ll) - want).abs() < 1e-14 * want.abs());
    }

    #[test]
    fn forms_on_the_active_entries_alone_are_the_packed_forms_bit_for_bit() {
        let Fixture { packing, block, pattern, .. } = fixture();
        // The slots invert the active entries' packed indices; the other entries are absent.
        assert!(pattern.packed.iter().enumerate().all(|(s, &e)| pattern.slots[e] == s));
        assert_eq!(pattern.slots.iter().filter(|&&s| s == ABSENT).count(), packing.len() - pattern.len());
        let (active, packed) = (pattern.gather(&block), packing.pack(&block));
        let mut dense = vec![(0, 0.0); packing.len()];
        let mut sparse = vec![(0, 0.0); pattern.len()];
        for l in [[0.3, -1.2, 0.7, 2.0, -0.4], [0.0, 1.5, 0.0, -0.2, 0.0], [0.0; 5]] {
            let count = packing.nonzero_products_into(&mut dense, &l);
            let full: f64 = dense[..count].iter().map(|&(e, p)| packed[e] * p).sum();
            let count = pattern.nonzero_products_into(&mut sparse, &l);
            assert!(sparse[..count].iter().all(|&(_, p)| p != 0.0));
            let on_pattern: f64 = sparse[..count].iter().map(|&(s, p)| active[s] * p).sum();
            assert_eq!(on_pattern.to_bits(), full.to_bits(), "l = {l:?}");
        }
    }
}
