//! Shared helpers of the integration tests: loading the shipped scenarios, an independent
//! simulator (nalgebra's Padé matrix exponential, not the engine's discretisation), and a
//! deterministic random source.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{DMatrix, DVector};
use reachguard::reach::directions::SplitMix64;
use reachguard::reach::ReachProblem;
use reachguard::scenario::{parse_scenario, prepare, PreparedScenario};

pub type Mat = DMatrix<f64>;
pub type Vector = DVector<f64>;

pub mod kernels;
pub mod soundness;
pub mod synthesis;
pub mod tightness;
pub mod verifier;

/// The text of a shipped scenario (compiled in, so the same tests run on wasm without a file
/// system).
pub fn scenario_text(name: &str) -> &'static str {
    match name {
        "quadrotor-pair" => include_str!("../../scenarios/quadrotor-pair.json"),
        "fixedwing-pair" => include_str!("../../scenarios/fixedwing-pair.json"),
        _ => panic!("no shipped scenario {name}"),
    }
}

/// A shipped scenario, parsed and prepared.
pub fn scenario(name: &str) -> PreparedScenario {
    prepare(&parse_scenario(scenario_text(name)).unwrap()).unwrap()
}

/// The same scenario with a different grid.
pub fn scenario_with_grid(name: &str, samples: usize, substeps: usize) -> PreparedScenario {
    let mut s = parse_scenario(scenario_text(name)).unwrap();
    s.samples = samples;
    s.substeps = substeps;
    prepare(&s).unwrap()
}

pub struct Rng(pub SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64(seed))
    }
    pub fn uniform(&mut self) -> f64 {
        self.0.uniform()
    }
    /// Exact standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn unit(&mut self, n: usize) -> Vector {
        loop {
            let v = Vector::from_fn(n, |_, _| self.normal());
            let norm = v.norm();
            if norm > 1e-12 {
                return v / norm;
            }
        }
    }
    /// Uniform in the unit ball.
    pub fn in_ball(&mut self, n: usize) -> Vector {
        self.unit(n) * self.uniform().powf(1.0 / n as f64)
    }
}

/// Symmetric PSD square root (test-side, by eigen-decomposition).
pub fn sqrtm(m: &Mat) -> Mat {
    let e = nalgebra::SymmetricEigen::new((m + m.transpose()) * 0.5);
    let d = e.eigenvalues.map(|v| v.max(0.0).sqrt());
    &e.eigenvectors * Mat::from_diagonal(&d) * e.eigenvectors.transpose()
}

/// Exact zero-order-hold step: `x+ = Phi x + Gamma_i u_i` for each input channel, from
/// `exp([[A, B_1, B_2], [0, 0, 0]] h)` (nalgebra's matrix exponential).
pub struct Simulator {
    pub phi: Mat,
    pub gamma: Vec<Mat>,
    pub h: f64,
}

impl Simulator {
    pub fn new(problem: &ReachProblem, h: f64) -> Self {
        let n = problem.state_dim();
        let widths: Vec<usize> = problem.inputs.iter().map(|c| c.matrix.ncols()).collect();
        let total: usize = widths.iter().sum();
        let mut big = Mat::zeros(n + total, n + total);
        big.view_mut((0, 0), (n, n)).copy_from(&(&problem.a * h));
        let mut col = n;
        for c in &problem.inputs {
            big.view_mut((0, col), (n, c.matrix.ncols())).copy_from(&(&c.matrix * h));
            col += c.matrix.ncols();
        }
        let e = big.exp();
        let phi = e.view((0, 0), (n, n)).into_owned();
        let mut gamma = Vec::new();
        let mut col = n;
        for w in widths {
            gamma.push(e.view((0, col), (n, w)).into_owned());
            col += w;
        }
        Simulator { phi, gamma, h }
    }

    pub fn step(&self, x: &Vector, inputs: &[Vector]) -> Vector {
        let mut next = &self.phi * x;
        for (g, u) in self.gamma.iter().zip(inputs) {
            next += g * u;
        }
        next
    }
}

/// Relative membership `(x - c)' X^{-1} (x - c)` via Cholesky (shapes of the shipped scenarios
/// are positive definite); `None` if the shape is singular.
pub fn membership(shape: &Mat, center: &Vector, x: &Vector) -> Option<f64> {
    let chol = nalgebra::Cholesky::new(shape.clone())?;
    let d = x - center;
    let z = chol.l().solve_lower_triangular(&d)?;
    Some(z.norm_squared())
}
