//! Test body shared by the native and the wasm tests: the paper's scenarios are certified after
//! exact-support synthesis, and every synthesised set lies inside its original set.

use super::{Mat, Vector};
use reachguard::ellipsoid::Ellipsoid;
use reachguard::scenario::{PreparedScenario, SynthesisMethod};
use reachguard::solve::{solve, SolveOutcome, SolveRun};

pub fn ellipsoid(set: &reachguard::report::SetReport) -> Ellipsoid {
    let n = set.center.len();
    let shape = Mat::from_fn(n, n, |i, j| set.shape[i][j]);
    Ellipsoid::new(Vector::from_column_slice(&set.center), shape).unwrap()
}

/// `name` solved with `method`.
pub fn solved(name: &str, method: SynthesisMethod) -> (PreparedScenario, SolveRun) {
    let mut prepared = super::scenario(name);
    prepared.scenario.synthesis.method = method;
    let run = solve(&prepared).unwrap();
    (prepared, run)
}

/// The initial tubes of `name` are not certified; after exact-support synthesis the final ones
/// are, and each synthesised set lies inside its original (checked by containment, not the LMI).
pub fn check_paper_scenario(name: &str) {
    let (_, run) = solved(name, SynthesisMethod::ExactSupport);
    let r = &run.report;
    eprintln!(
        "{name}: initial least margin {:.4} m; outcome {:?} after {} attempt(s), {} constraint(s)",
        r.initial.pairs[0].min_margin,
        r.outcome,
        r.attempts.len(),
        r.constraints.len()
    );
    assert!(!r.initial.certified, "{name}: the initial tubes must not be certified");
    assert!(r.initial.pairs[0].failed_samples > 0);
    assert_eq!(r.outcome, SolveOutcome::Certified, "{name}");
    assert!(r.certified);
    let certificate = r.final_certificate.as_ref().unwrap();
    assert!(certificate.certified && certificate.pairs.iter().all(|p| p.min_margin >= 0.0));
    // Every sample and every interval has a non-negative margin.
    let pair = &certificate.pairs[0];
    assert_eq!(pair.sample_margins.len(), 1 + super::scenario(name).grid.samples);
    assert!(pair.sample_margins.iter().chain(&pair.interval_margins).all(|&m| m >= 0.0));
    assert_eq!(r.control_sets.len(), 2);
    for set in &r.control_sets {
        let (original, synthesised) = (ellipsoid(&set.original), ellipsoid(&set.synthesised));
        assert!(
            original.contains_ellipsoid(&synthesised, 1e-7).unwrap(),
            "{name}: the synthesised set of {} leaves its original set",
            set.name
        );
        assert!(set.log_volume_ratio <= 1e-9 && set.log_volume_ratio.is_finite(), "{}", set.log_volume_ratio);
    }
}
