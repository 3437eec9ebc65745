//! Test body shared by the native and the wasm tests: the verifier's bound between samples
//! against the exact support at times between samples.

use super::{Rng, Vector};
use reachguard::reach::ExactSupport;
use reachguard::scenario::PreparedScenario;
use reachguard::solve::compute_tubes;
use reachguard::verify::WorldTube;

/// The exact world support of aircraft `i` along position direction `l_pos` at time `t`.
pub fn exact_world_support(
    prepared: &PreparedScenario,
    exact: &mut ExactSupport,
    i: usize,
    l_pos: &Vector,
    t: f64,
) -> f64 {
    let a = &prepared.aircraft[i];
    let l = a.model.embed_position(l_pos.as_slice());
    let s = exact.support(&l, t).unwrap();
    s.value + s.error + l.dot(&a.model.trim_at(t))
}

/// For every aircraft of `name`, along position axes and random directions: the exact support
/// between samples never exceeds the verifier's bound, and the bound is within 1.5x the true
/// rise.
pub fn check_scenario(name: &str) {
    let prepared = super::scenario(name);
    let tubes = compute_tubes(&prepared, &prepared.aircraft).unwrap();
    let grid = prepared.grid;
    let mut rng = Rng::new(17);
    for (i, a) in prepared.aircraft.iter().enumerate() {
        let world = WorldTube::new(a, &tubes[i]);
        let mut exact = ExactSupport::new(&a.problem, grid.step(), 1e-10).unwrap();
        let dim = a.model.position_axes.len();
        let (mut largest_growth, mut largest_rise): (f64, f64) = (0.0, 0.0);
        for trial in 0..6 {
            let l_pos = if trial < dim {
                Vector::from_fn(dim, |k, _| if k == trial { 1.0 } else { 0.0 })
            } else {
                rng.unit(dim)
            };
            let l = a.model.embed_position(l_pos.as_slice());
            for j in (0..grid.samples).step_by(7) {
                let t = grid.time(j);
                let at_sample = tubes[i].outer_support(&l, j) + l.dot(&a.model.trim_at(t));
                let growth = world.growth(&l_pos, j);
                let bound = at_sample + growth;
                largest_growth = largest_growth.max(growth);
                let start = exact_world_support(&prepared, &mut exact, i, &l_pos, t);
                for sub in 1..=4 {
                    let s = t + grid.sample_step() * sub as f64 / 4.0;
                    let truth = exact_world_support(&prepared, &mut exact, i, &l_pos, s);
                    largest_rise = largest_rise.max(truth - start);
                    assert!(
                        truth <= bound + 1e-9 * (1.0 + bound.abs()),
                        "{name} {}: exact support {truth} at t = {s} above the interval bound {bound}",
                        a.name
                    );
                }
            }
        }
        eprintln!(
            "{name} {}: largest growth bound {largest_growth:.4} m, largest true rise {largest_rise:.4} m",
            a.name
        );
        // Not vacuous: within half again the largest true rise.
        assert!(
            largest_growth <= 1.5 * largest_rise + 1e-3,
            "{name} {}: {largest_growth} vs {largest_rise}",
            a.name
        );
    }
}
