//! The verifier's lane kernels against their scalar definitions, on whatever instruction set the
//! build uses (natively AVX2 or the baseline, in wasm the `simd128` code written out for it).

use reachguard_kernels::lanes::{clamped, least_clamped_diagonal, SampleBlocks, LANES};

/// `least_clamped_diagonal` gives, bit for bit, the least of the clamped entries over the
/// blocks: NaN, negatives and `-0.0` read as `+0.0`, an empty sample as `+inf`.
pub fn check_least_clamped_diagonal() {
    let specials = [f64::NAN, -0.0, 0.0, -1.0, f64::INFINITY, f64::NEG_INFINITY, 1e-300, -1e-300];
    // Magnitudes over many orders, every special value in several lanes and blocks.
    let value = |i: usize| match i % 7 {
        0 => specials[(i / 7) % specials.len()],
        _ => ((i * 37 % 101) as f64 - 20.0) * 10f64.powi((i % 9) as i32 - 4),
    };
    let (entries, first) = (5, 3);
    for batches in [0, 1, 2, 5] {
        let stride = entries * LANES + 2;
        let storage: Vec<f64> = (0..first + batches * stride).map(value).collect();
        let blocks = SampleBlocks { storage: &storage, first, stride, batches };
        let diagonal = [0, 2, 4, 1];
        let mut out = [f64::NAN; 4];
        least_clamped_diagonal(blocks, &diagonal, &mut out);
        for (o, &e) in out.iter().zip(&diagonal) {
            let expected = (0..batches)
                .flat_map(|b| (0..LANES).map(move |t| first + b * stride + e * LANES + t))
                .map(|i| clamped(storage[i]))
                .fold(f64::INFINITY, |m, x| if x < m { x } else { m });
            assert_eq!(o.to_bits(), expected.to_bits(), "{batches} blocks, entry {e}: {o} vs {expected}");
        }
    }
}
