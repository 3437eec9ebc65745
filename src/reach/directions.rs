//! Default directions: deterministic and well spread on the unit sphere of the state space.
//!
//! An ellipsoid tight along `l` is tight along `-l` too, so directions are spread on the
//! projective sphere: a few rounds of repulsion from both `l_j` and `-l_j`, started from a fixed
//! pseudo-random draw. Only `+ - * /` and `sqrt` are used, so native and WebAssembly builds
//! produce bit-identical directions.

use crate::linalg::Vector;

/// Seed of the default draw (any fixed value; changing it changes every default result).
const SEED: u64 = 0x5EED_2015_BA2A_5000;
/// Flop budget of the repulsion rounds, so large counts stay cheap.
const REPULSION_BUDGET: f64 = 2e7;
/// Most repulsion rounds.
const MAX_ROUNDS: usize = 60;

/// How many sets of directions [`kept_directions`] keeps (a default draw is at most 512 x 64
/// numbers).
const KEPT_SETS: usize = 16;

/// One kept set of directions and the key of what it was computed from.
type Kept = (Vec<u64>, Vec<Vector>);

/// The sets computed so far, newest last.
static KEPT: std::sync::Mutex<Vec<Kept>> = std::sync::Mutex::new(Vec::new());

/// The directions computed for `key` (the bits of everything they depend on, led by a tag of
/// the kind of computation), by `compute` the first time. A page or a host asks for the same
/// directions at every edit; the last `KEPT_SETS` sets are kept. One cache for every kind,
/// so that the wasm module has one copy of its code.
pub fn kept_directions<E>(
    key: Vec<u64>,
    compute: impl FnOnce() -> std::result::Result<Vec<Vector>, E>,
) -> std::result::Result<Vec<Vector>, E> {
    if let Some(found) = find_kept(&key) {
        return Ok(found);
    }
    let directions = compute()?;
    keep(key, directions.clone());
    Ok(directions)
}

fn kept_sets() -> std::sync::MutexGuard<'static, Vec<Kept>> {
    // A poisoned lock only means another call panicked; the kept sets are still whole.
    KEPT.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn find_kept(key: &[u64]) -> Option<Vec<Vector>> {
    kept_sets().iter().find(|(k, _)| k == key).map(|(_, d)| d.clone())
}

fn keep(key: Vec<u64>, directions: Vec<Vector>) {
    let mut kept = kept_sets();
    if kept.len() == KEPT_SETS {
        kept.remove(0);
    }
    kept.push((key, directions));
}

/// `count` unit directions in `R^n`, deterministic, well spread up to sign. The repulsion costs
/// `count^2 n` per round (about 10 ms for 30 directions in 10-D in wasm): the draws are kept
/// ([`kept_directions`]).
pub fn default_directions(n: usize, count: usize) -> Vec<Vector> {
    let key = vec![0, n as u64, count as u64];
    match kept_directions(key, || Ok::<_, std::convert::Infallible>(draw_directions(n, count))) {
        Ok(directions) => directions,
        Err(never) => match never {},
    }
}

fn draw_directions(n: usize, count: usize) -> Vec<Vector> {
    let mut rng = SplitMix64(SEED ^ ((n as u64) << 32) ^ count as u64);
    let mut dirs: Vec<Vector> = (0..count).map(|_| unit(Vector::from_fn(n, |_, _| rng.normal()))).collect();
    if n == 0 {
        return dirs;
    }
    let per_round = (count * count * n) as f64 * 4.0;
    let rounds = ((REPULSION_BUDGET / per_round.max(1.0)) as usize).min(MAX_ROUNDS);
    for _ in 0..rounds {
        repel(&mut dirs);
    }
    dirs
}

fn repel(dirs: &mut [Vector]) {
    let step = 0.5 / dirs.len().max(1) as f64;
    // One scratch vector for all pairs (this runs count^2 times per round); every entry is
    // computed as `a_k - s b_k` and `f_k + d_k / (r^2 r)`, as the allocating form would.
    let mut d = Vector::zeros(dirs.first().map_or(0, |v| v.len()));
    let forces: Vec<Vector> = (0..dirs.len())
        .map(|i| {
            let mut f = Vector::zeros(dirs[i].len());
            for j in (0..dirs.len()).filter(|&j| j != i) {
                for sign in [1.0, -1.0] {
                    d.copy_from(&dirs[i]);
                    d.axpy(-sign, &dirs[j], 1.0);
                    let r2 = d.norm_squared().max(1e-12);
                    let denominator = r2 * r2.sqrt();
                    f.zip_apply(&d, |f, d| *f += d / denominator);
                }
            }
            f
        })
        .collect();
    for (d, f) in dirs.iter_mut().zip(forces) {
        // Move along the tangent part of the force only, then back onto the sphere.
        let tangent = &f - &*d * d.dot(&f);
        let scale = tangent.norm().max(1e-300);
        *d = unit(&*d + tangent * (step / scale).min(step * 10.0));
    }
}

fn unit(v: Vector) -> Vector {
    let n = v.norm();
    if n > 0.0 && n.is_finite() {
        v / n
    } else {
        let mut e = Vector::zeros(v.len());
        if !e.is_empty() {
            e[0] = 1.0;
        }
        e
    }
}

/// The `splitmix64` generator: tiny, fast, and the same on every platform.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Approximately standard normal (Irwin–Hall sum of twelve uniforms): arithmetic only, so
    /// identical on every platform, and isotropic enough to start the repulsion.
    pub fn normal(&mut self) -> f64 {
        // A plain loop from -0.0, as `Iterator::sum` starts: the package's size-optimised build
        // called the iterator form's closure per uniform.
        let mut sum = -0.0;
        for _ in 0..12 {
            sum += self.uniform();
        }
        sum - 6.0
    }
}

/// The Gaussian steps of a [`search_unit_direction`]: `trials` steps of `dim` normals each,
/// drawn from [`SplitMix64`] at `seed`. A search takes them in order whatever it finds, so a
/// fixed seed always gives the same steps: callers that search many times (the verifier, at
/// every sample it cannot prove at once) draw them once, each normal costing twelve uniforms.
#[derive(Debug, Clone)]
pub struct GaussianSteps {
    dim: usize,
    normals: Vec<f64>,
}

impl GaussianSteps {
    /// The steps for `trials` trials in dimension `dim` from `seed`.
    pub fn new(seed: u64, trials: usize, dim: usize) -> Self {
        let mut rng = SplitMix64(seed);
        let mut normals = vec![0.0; trials * dim];
        for z in &mut normals {
            *z = rng.normal();
        }
        GaussianSteps { dim, normals }
    }
}

/// Maximises `f` over unit vectors near `start` (with `f(start) = start_value`) by random local
/// search: one trial per step of `steps`, from the best so far, the step scaled by a radius that
/// shrinks by `shrink` after each failure. Returns the best direction and its value (`start`'s,
/// unimproved, if the steps' dimension is not `start`'s: any direction is a valid one).
pub fn search_unit_direction(
    start: Vector,
    start_value: f64,
    f: &dyn Fn(&Vector) -> f64,
    steps: &GaussianSteps,
    shrink: f64,
) -> (Vector, f64) {
    let (mut best, mut best_value) = (start, start_value);
    if steps.dim != best.len() || steps.dim == 0 {
        return (best, best_value);
    }
    let mut radius = 0.3;
    // One buffer for every trial: the verifier runs this search at each sample it cannot prove
    // at once, and `f` itself is cheap.
    let mut trial = Vector::zeros(best.len());
    for step in steps.normals.chunks_exact(steps.dim) {
        for ((t, b), z) in trial.iter_mut().zip(best.iter()).zip(step) {
            *t = b + z * radius;
        }
        let norm = trial.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            continue;
        }
        trial /= norm;
        let value = f(&trial);
        if value > best_value {
            best.copy_from(&trial);
            best_value = value;
        } else {
            radius = (radius * shrink).max(1e-4);
        }
    }
    (best, best_value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_are_unit_deterministic_and_spread() {
        let a = default_directions(10, 30);
        let b = default_directions(10, 30);
        assert_eq!(a, b);
        assert_eq!(a, draw_directions(10, 30), "the cached draw is the draw");
        assert!(a.iter().all(|d| (d.norm() - 1.0).abs() < 1e-12));
        // No two directions (up to sign) closer than 30 degrees.
        for i in 0..a.len() {
            for j in 0..i {
                assert!(a[i].dot(&a[j]).abs() < 0.87, "directions {i} and {j} nearly parallel");
            }
        }
    }

    #[test]
    fn the_search_climbs_with_its_steps_and_keeps_the_start_for_steps_of_another_dimension() {
        // f peaks at e_2; from e_0 the search must get most of the way there.
        let target = Vector::from_vec(vec![0.0, 0.0, 1.0]);
        let f = |l: &Vector| l.dot(&target);
        let start = Vector::from_vec(vec![1.0, 0.0, 0.0]);
        let steps = GaussianSteps::new(0x5EA2C4, 60, 3);
        let (best, value) = search_unit_direction(start.clone(), 0.0, &f, &steps, 0.93);
        assert!(value > 0.9 && (value - f(&best)).abs() < 1e-15 && (best.norm() - 1.0).abs() < 1e-12);
        // The steps are the generator's normals in order: the same search twice is the same.
        let again = search_unit_direction(start.clone(), 0.0, &f, &GaussianSteps::new(0x5EA2C4, 60, 3), 0.93);
        assert_eq!(again.0, best);
        let planar = GaussianSteps::new(0x5EA2C4, 60, 2);
        assert_eq!(search_unit_direction(start.clone(), 0.0, &f, &planar, 0.93), (start, 0.0));
    }

    #[test]
    fn large_counts_stay_cheap_and_finite() {
        let d = default_directions(64, 512);
        assert_eq!(d.len(), 512);
        assert!(d.iter().all(|v| v.iter().all(|x| x.is_finite())));
    }
}
