//! Test body shared by the native and the wasm tests: tightness of the tubes along good curves.

use reachguard::linalg::sqrt_quad_form;
use reachguard::reach::{compute_tube, ExactSupport};

struct Gaps {
    /// Per direction: largest relative gap over samples, and the summed absolute gaps.
    worst_relative: Vec<f64>,
    external_sum: Vec<f64>,
    internal_sum: Vec<f64>,
}

/// Gaps of one aircraft's tube on the grid `samples x substeps`, against the exact support at
/// the default sample times; `refinement` multiplies the substeps (keeping the sample times).
fn gaps(name: &str, aircraft: usize, refinement: usize) -> Gaps {
    let base = super::scenario(name);
    let prepared = super::scenario_with_grid(name, base.grid.samples, base.grid.substeps * refinement);
    let a = &prepared.aircraft[aircraft];
    let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
    let mut exact = ExactSupport::new(&a.problem, prepared.grid.sample_step(), 1e-13).unwrap();
    let mut g = Gaps { worst_relative: vec![], external_sum: vec![], internal_sum: vec![] };
    for d in 0..tube.direction_count {
        let (mut worst, mut ext_sum, mut int_sum) = (0.0_f64, 0.0, 0.0);
        for k in 1..tube.sample_count() {
            let l = tube.direction(d, k);
            let rho = exact.support(&l, prepared.grid.time(k)).unwrap();
            let half = rho.value - l.dot(&tube.centers[k]);
            assert!(rho.error <= 1e-9 * half, "quadrature error {} too large", rho.error);
            let ext = sqrt_quad_form(&tube.external_shape(d, k), &l) - half;
            let int = half - sqrt_quad_form(&tube.internal_shape(d, k), &l);
            // Soundness along the curve, to rounding: outer is never below, inner never above.
            assert!(ext >= -1e-9 * half, "{name}[{aircraft}] d{d} k{k}: external below exact by {ext:e}");
            assert!(int >= -1e-9 * half, "{name}[{aircraft}] d{d} k{k}: internal above exact by {int:e}");
            worst = worst.max(ext / half).max(int / half);
            ext_sum += ext.max(0.0);
            int_sum += int.max(0.0);
        }
        g.worst_relative.push(worst);
        g.external_sum.push(ext_sum);
        g.internal_sum.push(int_sum);
    }
    g
}

/// Along every good curve of both aircraft of the shipped scenario `name`: externals and
/// internals within 1e-3 of the exact half-width, and the gap shrinking at least 3x when the
/// step is halved.
pub fn check(name: &str) {
    for aircraft in 0..2 {
        let coarse = gaps(name, aircraft, 1);
        let fine = gaps(name, aircraft, 2);
        for d in 0..coarse.worst_relative.len() {
            assert!(
                coarse.worst_relative[d] <= 1e-3,
                "{name}[{aircraft}] direction {d}: gap {:.3e} of the half-width",
                coarse.worst_relative[d]
            );
            let ext_ratio = coarse.external_sum[d] / fine.external_sum[d];
            let int_ratio = coarse.internal_sum[d] / fine.internal_sum[d];
            assert!(ext_ratio >= 3.0, "{name}[{aircraft}] d{d}: external gap shrank only {ext_ratio:.2}x");
            assert!(int_ratio >= 3.0, "{name}[{aircraft}] d{d}: internal gap shrank only {int_ratio:.2}x");
        }
    }
}
