//! External and internal ellipsoidal tubes along good curves (DESIGN.md §2).
//!
//! For each initial direction `l_0` the good curve is `l_{k+1} = Phi^{-T} l_k`, renormalised at
//! every step (never `e^{-A t}` for large `t`). The external shape follows
//! `X_{k+1} = ext_sum(Phi X_k Phi', h W_1, ...)` tight along `l_{k+1}`; the internal one keeps a
//! square-root factor `M_{k+1} = Phi M_k + sum_i S_i H_i` with reflections `H_i` aligning every
//! part's image of `l_{k+1}`, so it stays PSD. The intersection of the externals is the outer
//! tube, the union of the internals the inner tube.

use nalgebra::DMatrixView;

use super::structured::gram_into;
use super::{Propagator, ReachProblem, TimeGrid};
use crate::ellipsoid::minkowski::{add_aligned_factor_with, external_sum_with_floors_into, weight_floor};
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{check_finite, sqrt_quad_form, Mat, Vector};

/// A computed tube in the problem's (deviation) coordinates.
///
/// Bulk storage is flat and column-major: the shape for direction `d` at sample `k` occupies
/// `[(d * (samples + 1) + k) * n * n ..][.. n * n]`; good-curve directions the same with `n`.
#[derive(Debug, Clone)]
pub struct ReachTube {
    /// The time grid.
    pub grid: TimeGrid,
    /// State dimension `n`.
    pub n: usize,
    /// Number of directions.
    pub direction_count: usize,
    /// Centre `c_k` at each sample (shared by all approximations: the centre is exact).
    pub centers: Vec<Vector>,
    /// Good-curve directions (unit), `[direction][sample][n]`.
    pub good_curves: Vec<f64>,
    /// External shapes, `[direction][sample][n x n]` column-major.
    pub external: Vec<f64>,
    /// Internal shapes, same layout; empty for a tube from [`compute_outer_tube`].
    pub internal: Vec<f64>,
    /// The step matrices the tube was computed with (for support bounds).
    pub propagator: Propagator,
    /// Initial shape `X0` (for support bounds).
    pub initial_shape: Mat,
}

/// Computes the tube of `problem` on `grid` along the good curves starting at `directions`.
pub fn compute_tube(problem: &ReachProblem, grid: &TimeGrid, directions: &[Vector]) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, true)
}

/// [`compute_tube`] without the internal approximations (`internal` is empty; the inner
/// accessors must not be called): what the verifier needs, at about half the cost.
pub fn compute_outer_tube(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
) -> Result<ReachTube> {
    compute_tube_parts(problem, grid, directions, false)
}

fn compute_tube_parts(
    problem: &ReachProblem,
    grid: &TimeGrid,
    directions: &[Vector],
    with_internal: bool,
) -> Result<ReachTube> {
    let n = problem.state_dim();
    let initial: Vec<Vector> = directions
        .iter()
        .enumerate()
        .map(|(i, l)| checked_direction(l, n).map_err(|e| e.at(&format!("directions[{i}]"))))
        .collect::<Result<_>>()?;
    let propagator = Propagator::new(problem, grid.step())?;
    let samples = grid.samples + 1;
    let mut tube = ReachTube {
        grid: *grid,
        n,
        direction_count: initial.len(),
        centers: centre_trajectory(problem, &propagator, grid),
        good_curves: Vec::with_capacity(initial.len() * samples * n),
        external: Vec::with_capacity(initial.len() * samples * n * n),
        internal: Vec::with_capacity(if with_internal { initial.len() * samples * n * n } else { 0 }),
        initial_shape: problem.initial.shape().clone(),
        propagator,
    };
    for l0 in &initial {
        propagate_direction(&mut tube, problem, l0, with_internal);
    }
    let all_finite =
        [&tube.external, &tube.internal, &tube.good_curves].iter().all(|v| check_finite(v).is_ok());
    if !all_finite {
        return Err(Error::new(ErrorCode::Numerical, "the tube overflowed; shorten the horizon or the step"));
    }
    Ok(tube)
}

fn checked_direction(l: &Vector, n: usize) -> Result<Vector> {
    if l.len() != n {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("a direction must have {n} entries, got {}", l.len()),
        ));
    }
    check_finite(l.as_slice())?;
    let norm = l.norm();
    if norm == 0.0 {
        return Err(Error::new(ErrorCode::OutOfRange, "a direction must be non-zero"));
    }
    Ok(l / norm)
}

fn centre_trajectory(problem: &ReachProblem, p: &Propagator, grid: &TimeGrid) -> Vec<Vector> {
    let mut c = problem.initial.center().clone();
    let mut out = vec![c.clone()];
    for step in 1..=grid.total_steps() {
        c = p.step_centre(&c);
        if step % grid.substeps == 0 {
            out.push(c.clone());
        }
    }
    out
}

/// Scratch of one good curve's recursions, allocated once per direction, so the steps allocate
/// nothing.
struct Workspace {
    l_next: Vector,
    reference: Vector,
    images: Vec<Vector>,
    w: Vector,
    sw: Vector,
    tmp: Mat,
    y: Mat,
    weights: Vec<Option<f64>>,
}

impl Workspace {
    fn new(n: usize, inner_parts: usize) -> Self {
        Workspace {
            l_next: Vector::zeros(n),
            reference: Vector::zeros(n),
            images: vec![Vector::zeros(n); inner_parts],
            w: Vector::zeros(n),
            sw: Vector::zeros(n),
            tmp: Mat::zeros(n, n),
            y: Mat::zeros(n, n),
            weights: Vec::with_capacity(inner_parts),
        }
    }
}

/// Runs the recursions (the internal one if `with_internal`) along one good curve, appending
/// every sample to the tube's storage.
fn propagate_direction(tube: &mut ReachTube, problem: &ReachProblem, l0: &Vector, with_internal: bool) {
    let n = tube.n;
    let p = &tube.propagator;
    let total_steps = tube.grid.total_steps();
    let substeps = tube.grid.substeps;
    let mut l = l0.clone();
    let mut x = problem.initial.shape().clone();
    let mut factor = p.initial_factor.clone();
    let mut ws = Workspace::new(n, p.inner_factors.len());
    let mut samples = Samples {
        directions: &mut tube.good_curves,
        external: &mut tube.external,
        internal: &mut tube.internal,
        inner: Mat::zeros(n, n),
        with_internal,
    };
    samples.push(&l, &x, &factor);
    for step in 1..=total_steps {
        advance_direction(&p.phi_inv_t, &mut l, &mut ws.l_next);
        // External: X <- ext_sum(Phi X Phi', h W_i) tight along l.
        p.transition.sandwich_into(&mut ws.y, &x, &mut ws.tmp);
        let y = (&ws.y, weight_floor(&ws.y));
        let parts = std::iter::once(y).chain(p.outer_parts.iter().zip(p.outer_floors.iter().copied()));
        external_sum_with_floors_into(&mut x, parts, &l, &mut ws.weights);
        if with_internal {
            // Internal: M <- Phi M + sum_i S_i H_i, all images of l aligned.
            p.transition.left_mul_into(&mut ws.tmp, &factor);
            std::mem::swap(&mut factor, &mut ws.tmp);
            alignment_reference(&factor, &p.inner_factors, &l, &mut ws.reference);
            for (s, image) in p.inner_factors.iter().zip(&mut ws.images) {
                // S_i is symmetric, so its image of l is S_i l.
                image.gemv(1.0, s, &l, 0.0);
                add_aligned_factor_with(&mut factor, s, image, &ws.reference, &mut ws.w, &mut ws.sw);
            }
        }
        if step % substeps == 0 {
            samples.push(&l, &x, &factor);
        }
    }
}

/// The common direction every part's image of `l` is turned to: that of `M' l`, or of the first
/// non-zero input part when `M' l = 0` (a point initial set).
fn alignment_reference(factor: &Mat, inner: &[Mat], l: &Vector, out: &mut Vector) {
    out.gemv_tr(1.0, factor, l, 0.0);
    if out.norm() > 0.0 {
        return;
    }
    if let Some(s) = inner.iter().find(|s| (*s * l).norm() > 0.0) {
        out.gemv(1.0, s, l, 0.0);
    }
}

/// `l <- Phi^{-T} l / |Phi^{-T} l|`; keeps `l` if that is zero or not finite (a purely stiff `l`).
fn advance_direction(phi_inv_t: &Mat, l: &mut Vector, scratch: &mut Vector) {
    scratch.gemv(1.0, phi_inv_t, l, 0.0);
    let norm = scratch.norm();
    if norm > 0.0 && norm.is_finite() {
        *scratch /= norm;
        std::mem::swap(l, scratch);
    }
}

/// Appends samples straight into the tube's storage.
struct Samples<'a> {
    directions: &'a mut Vec<f64>,
    external: &'a mut Vec<f64>,
    internal: &'a mut Vec<f64>,
    inner: Mat,
    with_internal: bool,
}

impl Samples<'_> {
    fn push(&mut self, l: &Vector, x: &Mat, factor: &Mat) {
        self.directions.extend_from_slice(l.as_slice());
        self.external.extend_from_slice(x.as_slice());
        if self.with_internal {
            gram_into(&mut self.inner, factor);
            self.internal.extend_from_slice(self.inner.as_slice());
        }
    }
}

/// The external ellipsoids of one tube at one sample, projected on position (`p x p` blocks,
/// column-major) with the world centre: the support along a position direction costs `D p^2`
/// instead of `D n^2`, which is what the searches for separating directions spend their time on.
pub struct PositionExternals {
    p: usize,
    centre: Vector,
    blocks: Vec<f64>,
}

impl PositionExternals {
    /// Upper bound of the world support along position direction `l` (the least external one).
    pub fn support(&self, l: &Vector) -> f64 {
        let p = self.p;
        let least = self
            .blocks
            .chunks_exact(p * p)
            .map(|block| {
                let q: f64 =
                    (0..p).map(|j| l[j] * (0..p).map(|i| block[j * p + i] * l[i]).sum::<f64>()).sum();
                q.max(0.0).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        l.dot(&self.centre) + least
    }
}

/// Accessors take a direction index `d < direction_count`, a sample index
/// `k < sample_count()` and directions `l` of the state dimension; they panic otherwise (the
/// indices come from the tube itself; the JS API validates what users pass before calling).
impl ReachTube {
    /// Number of samples (`grid.samples + 1`).
    pub fn sample_count(&self) -> usize {
        self.grid.samples + 1
    }

    fn shape_offset(&self, d: usize, k: usize) -> usize {
        (d * self.sample_count() + k) * self.n * self.n
    }

    /// The external shape for direction `d` at sample `k` (no copy). Panics if out of range.
    pub fn external_shape(&self, d: usize, k: usize) -> DMatrixView<'_, f64> {
        let o = self.shape_offset(d, k);
        DMatrixView::from_slice(&self.external[o..o + self.n * self.n], self.n, self.n)
    }

    /// The internal shape for direction `d` at sample `k` (no copy). Panics if out of range.
    pub fn internal_shape(&self, d: usize, k: usize) -> DMatrixView<'_, f64> {
        let o = self.shape_offset(d, k);
        DMatrixView::from_slice(&self.internal[o..o + self.n * self.n], self.n, self.n)
    }

    /// The good-curve direction `l_k` of direction `d` (unit).
    pub fn direction(&self, d: usize, k: usize) -> Vector {
        let o = (d * self.sample_count() + k) * self.n;
        Vector::from_column_slice(&self.good_curves[o..o + self.n])
    }

    /// The external ellipsoid of direction `d` at sample `k`.
    pub fn external_ellipsoid(&self, d: usize, k: usize) -> Ellipsoid {
        Ellipsoid::from_parts_unchecked(self.centers[k].clone(), self.external_shape(d, k).into_owned())
    }

    /// The internal ellipsoid of direction `d` at sample `k`.
    pub fn internal_ellipsoid(&self, d: usize, k: usize) -> Ellipsoid {
        Ellipsoid::from_parts_unchecked(self.centers[k].clone(), self.internal_shape(d, k).into_owned())
    }

    /// Rigorous upper bound on `rho(l | R(t_k))`, from the per-step outer sets (DESIGN.md §2).
    pub fn support_upper_bound(&self, l: &Vector, k: usize) -> f64 {
        let steps = k * self.grid.substeps;
        l.dot(&self.centers[k]) + self.propagator.half_width_upper_bound(&self.initial_shape, l, steps)
    }

    /// Upper bound on `rho(l | R(t_k))` from the external ellipsoids alone (each is an outer set by
    /// construction): the least of their supports. Cost `O(directions n^2)`.
    pub fn external_support(&self, l: &Vector, k: usize) -> f64 {
        let external = (0..self.direction_count)
            .map(|d| sqrt_quad_form(&self.external_shape(d, k), l))
            .fold(f64::INFINITY, f64::min);
        l.dot(&self.centers[k]) + external
    }

    /// Upper bound on `rho(l | R(t_k))` from the outer tube: the least of the external supports
    /// and the rigorous bound. Every term bounds the true support, so the minimum does too.
    pub fn outer_support(&self, l: &Vector, k: usize) -> f64 {
        self.external_support(l, k).min(self.support_upper_bound(l, k))
    }

    /// The external shapes at sample `k` restricted to the coordinates `axes`, with `centre` (the
    /// world centre on those axes), for cheap supports along directions in that subspace.
    pub fn position_externals(&self, k: usize, axes: &[usize], centre: Vector) -> PositionExternals {
        let p = axes.len();
        let mut blocks = Vec::with_capacity(self.direction_count * p * p);
        for d in 0..self.direction_count {
            let shape = self.external_shape(d, k);
            for &j in axes {
                blocks.extend(axes.iter().map(|&i| shape[(i, j)]));
            }
        }
        PositionExternals { p, centre, blocks }
    }

    /// Lower bound on `rho(l | R(t_k))` from the inner tube: the largest internal support.
    pub fn inner_support(&self, l: &Vector, k: usize) -> f64 {
        let centre = l.dot(&self.centers[k]);
        let internal = (0..self.direction_count)
            .map(|d| sqrt_quad_form(&self.internal_shape(d, k), l))
            .fold(0.0, f64::max);
        centre + internal
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{parse_scenario, prepare};

    #[test]
    fn outer_only_tubes_have_the_same_externals_and_no_internals() {
        let mut s = parse_scenario(include_str!("../../scenarios/fixedwing-pair.json")).unwrap();
        s.samples = 30;
        let prepared = prepare(&s).unwrap();
        let a = &prepared.aircraft[0];
        let full = compute_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        let outer = compute_outer_tube(&a.problem, &prepared.grid, &a.directions).unwrap();
        assert_eq!(outer.external, full.external);
        assert_eq!(outer.good_curves, full.good_curves);
        assert!(outer.internal.is_empty());
        assert_eq!(full.internal.len(), full.external.len());
    }
}
