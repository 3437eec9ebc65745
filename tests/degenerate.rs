//! Degenerate cases of DESIGN.md §2: rank-deficient `B P B'`, a point `X0`, directions orthogonal
//! to every input's influence, nilpotent, marginally stable and stiff stable `A`, and a 60 s
//! fixed-wing horizon. Each must give finite tubes whose externals are outer and internals inner.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{sqrtm, Mat, Rng, Simulator, Vector};
use reachguard::dynamics::LinearSystem;
use reachguard::ellipsoid::Ellipsoid;
use reachguard::reach::{compute_tube, default_directions, ExactSupport, ReachProblem, ReachTube, TimeGrid};

const TOL: f64 = 1e-9;

fn problem(a: &[f64], b: &[f64], x0: Ellipsoid, p: Mat) -> ReachProblem {
    let n = x0.dim();
    let m = p.nrows();
    let system = LinearSystem { a: Mat::from_row_slice(n, n, a), b: Mat::from_row_slice(n, m, b), g: None };
    let control = Ellipsoid::new(Vector::from_element(m, 0.1), p).unwrap();
    ReachProblem::new(&system, x0, control, None).unwrap()
}

fn diag(v: &[f64]) -> Mat {
    Mat::from_diagonal(&Vector::from_row_slice(v))
}

fn point(v: &[f64]) -> Ellipsoid {
    Ellipsoid::point(Vector::from_row_slice(v)).unwrap()
}

/// Finite, outer along good curves and random directions against the exact support, inner
/// likewise, and simulated bang-bang trajectories inside every external ellipsoid.
fn check(label: &str, problem: &ReachProblem, grid: TimeGrid, extra_directions: &[Vector]) -> ReachTube {
    let n = problem.state_dim();
    let mut dirs = default_directions(n, 8);
    dirs.extend_from_slice(extra_directions);
    let tube = compute_tube(problem, &grid, &dirs).unwrap();
    assert!(tube.external.iter().chain(&tube.internal).all(|v| v.is_finite()), "{label}: non-finite shape");
    let mut exact = ExactSupport::new(problem, grid.sample_step(), 1e-12).unwrap();
    let mut rng = Rng::new(9);
    for k in (1..tube.sample_count()).step_by((tube.sample_count() / 10).max(1)) {
        let t = grid.time(k);
        let mut probes: Vec<Vector> = (0..tube.direction_count).map(|d| tube.direction(d, k)).collect();
        probes.extend((0..20).map(|_| rng.unit(n)));
        for l in &probes {
            let rho = exact.support(l, t).unwrap();
            let scale = 1.0 + rho.value.abs();
            let outer = tube.outer_support(l, k);
            let inner = tube.inner_support(l, k);
            assert!(outer >= rho.value - TOL * scale, "{label} k{k}: outer {outer} < exact {}", rho.value);
            assert!(inner <= rho.value + TOL * scale, "{label} k{k}: inner {inner} > exact {}", rho.value);
            for d in 0..tube.direction_count {
                let ext = tube.external_ellipsoid(d, k).support(l);
                assert!(
                    ext >= rho.value - TOL * scale,
                    "{label} d{d} k{k}: external {ext} < exact {}",
                    rho.value
                );
            }
        }
    }
    simulate_inside(label, problem, &tube);
    tube
}

fn simulate_inside(label: &str, problem: &ReachProblem, tube: &ReachTube) {
    let pieces = 4;
    let sim = Simulator::new(problem, tube.grid.sample_step() / pieces as f64);
    let root_u = sqrtm(problem.inputs[0].set.shape());
    let root_x = sqrtm(problem.initial.shape());
    let m = root_u.nrows();
    let mut rng = Rng::new(3);
    for _ in 0..200 {
        let mut x = problem.initial.center() + &root_x * rng.unit(problem.state_dim());
        let mut w = rng.unit(m);
        for j in 0..tube.grid.samples * pieces {
            if rng.uniform() < 0.2 {
                w = rng.unit(m);
            }
            x = sim.step(&x, &[problem.inputs[0].set.center() + &root_u * &w]);
            if (j + 1) % pieces == 0 {
                let k = (j + 1) / pieces;
                for d in 0..tube.direction_count {
                    assert!(
                        tube.external_ellipsoid(d, k).contains(&x, 1e-7),
                        "{label}: trajectory left d{d} at k{k}"
                    );
                }
            }
        }
    }
}

#[test]
fn rank_deficient_input_weight() {
    // P = diag(1, 0): the second input does nothing, B P B' has rank 1.
    let x0 = Ellipsoid::new(Vector::zeros(2), diag(&[0.01, 0.01])).unwrap();
    let p = problem(&[0.0, 1.0, -1.0, -0.5], &[1.0, 0.0, 0.0, 1.0], x0, diag(&[1.0, 0.0]));
    check("rank-deficient", &p, TimeGrid::new(4.0, 80, 1).unwrap(), &[]);
}

#[test]
fn point_initial_set() {
    let p = problem(&[0.0, 1.0, -2.0, -0.3], &[0.0, 1.0], point(&[1.0, 0.0]), diag(&[0.5]));
    let tube = check("point X0", &p, TimeGrid::new(3.0, 60, 2).unwrap(), &[]);
    // At t = 0 the sets are the point itself.
    assert!(tube.external_shape(0, 0).iter().all(|v| *v == 0.0));
}

#[test]
fn directions_orthogonal_to_every_input() {
    // The second state is not reachable from the input: e2 is orthogonal to Phi^j B for all j.
    let e2 = Vector::from_row_slice(&[0.0, 1.0]);
    let p = problem(&[-1.0, 0.0, 0.0, -2.0], &[1.0, 0.0], point(&[0.0, 0.0]), diag(&[1.0]));
    let tube = check("orthogonal", &p, TimeGrid::new(2.0, 40, 1).unwrap(), std::slice::from_ref(&e2));
    // Along e2 the reach set is a point: the outer tube must say (nearly) so.
    let k = tube.grid.samples;
    assert!(tube.outer_support(&e2, k).abs() < 1e-9);
}

#[test]
fn nilpotent_double_integrator() {
    let x0 = Ellipsoid::new(Vector::zeros(2), diag(&[0.0, 0.04])).unwrap(); // flat X0 too
    let p = problem(&[0.0, 1.0, 0.0, 0.0], &[0.0, 1.0], x0, diag(&[1.0]));
    check("nilpotent", &p, TimeGrid::new(5.0, 100, 1).unwrap(), &[]);
}

#[test]
fn marginally_stable_oscillator_over_sixty_seconds() {
    let x0 = Ellipsoid::new(Vector::zeros(2), diag(&[0.01, 0.01])).unwrap();
    let p = problem(&[0.0, 1.0, -1.0, 0.0], &[0.0, 1.0], x0, diag(&[0.25]));
    check("oscillator", &p, TimeGrid::new(60.0, 600, 1).unwrap(), &[]);
}

#[test]
fn stiff_stable_system() {
    // A fast mode (-1e6) coupled to a slow one: e^{A h} has an entry that underflows to zero.
    let x0 = Ellipsoid::new(Vector::zeros(2), diag(&[0.01, 0.01])).unwrap();
    let p = problem(&[-1e6, 1e3, 0.0, -1.0], &[1.0, 1.0], x0, diag(&[1.0]));
    check("stiff", &p, TimeGrid::new(2.0, 40, 1).unwrap(), &[]);
}

#[test]
fn fixedwing_sixty_second_horizon_stays_finite() {
    let mut prepared = common::scenario("fixedwing-pair");
    prepared.grid = TimeGrid::new(60.0, 600, 2).unwrap();
    for a in &prepared.aircraft {
        let tube = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        assert!(tube.external.iter().chain(&tube.internal).chain(&tube.good_curves).all(|v| v.is_finite()));
        let l = Vector::from_fn(6, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let bound = tube.outer_support(&l, tube.grid.samples);
        let mut exact = ExactSupport::new(&a.problem, prepared.grid.sample_step(), 1e-12).unwrap();
        let rho = exact.support(&l, 60.0).unwrap();
        assert!(bound.is_finite() && bound >= rho.value - 1e-9 * (1.0 + rho.value.abs()));
    }
}

#[test]
fn centres_that_overflow_are_an_error_even_when_the_shapes_stay_finite() {
    // Point sets: the shapes stay zero while e^{600 s} carries the centre past f64::MAX.
    let p = problem(&[1.0], &[1.0], point(&[1e100]), Mat::zeros(1, 1));
    let grid = TimeGrid::new(600.0, 10, 1).unwrap();
    let e = compute_tube(&p, &grid, &default_directions(1, 1)).unwrap_err();
    assert_eq!(e.code, reachguard::ErrorCode::Numerical, "{e}");
}
