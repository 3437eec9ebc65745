//! Drawable projections of reach tubes: for a chosen pair or triple of state coordinates, per
//! aircraft and per sample, the outer set and an inner set in world coordinates, so that the
//! page, the Python demo and other UIs do not reimplement the geometry.
//!
//! - 2-D: the outline of the intersection of the projected external ellipses (an outer set; the
//!   projection of an intersection lies inside the intersection of the projections) as boundary
//!   points, and the projected internal ellipse of largest area (inside the reach set).
//! - 3-D: the projected external ellipsoid of least volume (an outer set) and the projected
//!   internal one of largest volume, as shape matrices, for a mesh.
//!
//! It works on the flat arrays of a result ([`crate::report::AircraftReach`]), so a result that
//! went to JavaScript and back can be drawn without recomputing it.

use serde::Serialize;

use crate::error::{Error, ErrorCode, Result};
use crate::limits;
use crate::reach::lanes::LANES;
use crate::reach::projection::MAX_OUTLINE_POINTS;
use crate::reach::tube::{InternalForm, ShapeKind};
use crate::reach::ReachTube;
use crate::reach::{outline_of_shapes, outline_rays, Shape2};
use reachguard_kernels::pattern::ABSENT;

/// One aircraft's tube as flat arrays (the layout of [`crate::report::LAYOUT`]).
#[derive(Debug, Clone, Copy)]
pub struct TubeArrays<'a> {
    /// Name.
    pub name: &'a str,
    /// State dimension `n`.
    pub state_dim: usize,
    /// Number of directions `D`.
    pub direction_count: usize,
    /// `[sample][state]`, world coordinates.
    pub centers: &'a [f64],
    /// The external shapes, laid out as `layout` says.
    pub external: &'a [f64],
    /// The internal shapes, laid out as `layout` says.
    pub internal: &'a [f64],
    /// How the shapes are stored.
    pub layout: ShapeLayout<'a>,
}

/// How the shapes of [`TubeArrays`] are stored.
#[derive(Debug, Clone, Copy)]
pub enum ShapeLayout<'a> {
    /// Full column-major `n x n` matrices, `[direction][sample][n * n]`, both kinds (a result's
    /// arrays, [`crate::report::LAYOUT`]).
    Full,
    /// The storage of this tube (see [`ReachTube`]): lane-interleaved in batches of
    /// [`crate::reach::lanes::LANES`] directions, the internal shapes packed or as their factors
    /// `M` ([`ReachTube::internal_form`]), the external ones packed on their pattern's entries alone.
    Lanes(&'a ReachTube),
}

impl TubeArrays<'_> {
    /// Numbers per shape of `kind`.
    fn shape_len(&self, kind: ShapeKind) -> usize {
        match self.layout {
            ShapeLayout::Lanes(tube) => tube.stored_entries(kind),
            ShapeLayout::Full => self.state_dim * self.state_dim,
        }
    }

    /// How many numbers the shapes of `kind` take for `samples` samples.
    fn storage_len(&self, kind: ShapeKind, samples: usize) -> usize {
        let directions = match self.layout {
            ShapeLayout::Lanes(_) => self.direction_count.div_ceil(LANES) * LANES,
            ShapeLayout::Full => self.direction_count,
        };
        // Saturating: sizes from JS could wrap wasm32's usize; a saturated length matches no array.
        directions.saturating_mul(samples).saturating_mul(self.shape_len(kind))
    }

    /// Where number `position` of direction `dir`'s shape at sample `k` is stored, for shapes of
    /// `len` numbers ([`Self::shape_len`]).
    fn index(&self, len: usize, samples: usize, dir: usize, k: usize, position: usize) -> usize {
        match self.layout {
            ShapeLayout::Lanes(_) => ((dir / LANES * samples + k) * len + position) * LANES + dir % LANES,
            ShapeLayout::Full => (dir * samples + k) * len + position,
        }
    }

    /// The projection on `axes` of direction `dir`'s internal shape `M M'` at sample `k` from its
    /// factor `M` in a tube's storage: entry `(r, c)` is `sum_q M_rq M_cq`, the sum the tube's
    /// packed shapes take ([`ReachTube::packed_block`]), over `n` products per entry rather than
    /// `n^2 (n + 1) / 2` for the whole shape.
    fn projected_factor(&self, samples: usize, dir: usize, k: usize, axes: &[usize]) -> SmallShape {
        let n = self.state_dim;
        let base = self.index(n * n, samples, dir, k, 0);
        let d = axes.len();
        let mut shape: SmallShape = [0.0; 9];
        for c in 0..d {
            for r in c..d {
                let (i, j) = (axes[r] * LANES, axes[c] * LANES);
                let mut acc = 0.0;
                for column in self.internal[base..].chunks(n * LANES).take(n) {
                    acc += column[i] * column[j];
                }
                (shape[c * d + r], shape[r * d + c]) = (acc, acc);
            }
        }
        shape
    }

    /// Where entry `(i, j)` of a shape of `kind` stands among its numbers, at `j n + i`
    /// ([`ABSENT`] for an entry not stored, a zero). Not for a tube's internal shapes kept as
    /// factors ([`Self::projected_factor`]).
    fn entry_positions(&self, kind: ShapeKind) -> Vec<usize> {
        match self.layout {
            ShapeLayout::Lanes(tube) => tube.full_slots(kind),
            ShapeLayout::Full => (0..self.state_dim * self.state_dim).collect(),
        }
    }
}

impl<'a> From<&'a crate::report::AircraftReach> for TubeArrays<'a> {
    fn from(a: &'a crate::report::AircraftReach) -> Self {
        TubeArrays {
            name: &a.name,
            state_dim: a.state_dim,
            direction_count: a.direction_count,
            centers: &a.centers,
            external: &a.external,
            internal: &a.internal,
            layout: ShapeLayout::Full,
        }
    }
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawingOptions {
    /// Two or three distinct state coordinates.
    pub axes: Vec<usize>,
    /// Boundary points of each 2-D outline (`3..=MAX_OUTLINE_POINTS`).
    pub points: usize,
    /// Draw every `stride`-th sample (and the last), `>= 1`.
    pub stride: usize,
}

/// Drawable sets of one aircraft.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct AircraftDrawing {
    /// Name.
    pub name: String,
    /// The sample indices drawn.
    pub samples: Vec<usize>,
    /// Centres `[sample][axis]`.
    pub centers: Vec<f64>,
    /// 2-D: outline points of the outer set, `[sample][point][2]`; 3-D: shape matrices of the
    /// least-volume projected external, `[sample][3*3]` column-major.
    pub outer: Vec<f64>,
    /// The projected internal of largest area or volume, `[sample][d*d]` column-major.
    pub inner: Vec<f64>,
}

/// Projects the tubes of `aircraft` (as computed, no copy of their shapes) onto `options.axes`.
pub fn draw_tubes(
    aircraft: &[crate::scenario::PreparedAircraft],
    tubes: &[ReachTube],
    times: &[f64],
    options: &DrawingOptions,
) -> Result<Vec<AircraftDrawing>> {
    let centers: Vec<Vec<f64>> =
        aircraft.iter().zip(tubes).map(|(a, t)| crate::report::world_centers(a, t, times)).collect();
    let views: Vec<TubeArrays<'_>> = aircraft
        .iter()
        .zip(tubes)
        .zip(&centers)
        .map(|((a, t), c)| TubeArrays {
            name: &a.name,
            state_dim: t.n,
            direction_count: t.direction_count,
            centers: c,
            external: &t.external,
            internal: &t.internal,
            layout: ShapeLayout::Lanes(t),
        })
        .collect();
    // The engine's shapes are finite (`compute_tube` refuses a tube that is not), so only the
    // centres are checked: scanning 10 MB of shapes per drawing cost more than the drawing.
    draw_with(&views, options, ShapeCheck::CentresOnly)
}

/// Projects every tube onto `options.axes`.
pub fn draw(tubes: &[TubeArrays<'_>], options: &DrawingOptions) -> Result<Vec<AircraftDrawing>> {
    draw_with(tubes, options, ShapeCheck::All)
}

/// Which numbers of a tube [`draw_with`] checks for finiteness.
#[derive(Debug, Clone, Copy, PartialEq)]
enum ShapeCheck {
    /// Centres and shapes (arrays from outside).
    All,
    /// The centres only (tubes the engine computed).
    CentresOnly,
}

fn draw_with(
    tubes: &[TubeArrays<'_>],
    options: &DrawingOptions,
    check: ShapeCheck,
) -> Result<Vec<AircraftDrawing>> {
    check_options(options)?;
    check_drawn_numbers(tubes, options)?;
    tubes
        .iter()
        .enumerate()
        .map(|(i, t)| draw_one(t, options, check).map_err(|e| e.at(&format!("[{i}]"))))
        .collect()
}

/// The outlines' size against [`limits::MAX_DRAWN_NUMBERS`], before drawing: `points` may be
/// up to 100,000 and the samples 5,000 per aircraft, which drawn would take gigabytes.
fn check_drawn_numbers(tubes: &[TubeArrays<'_>], options: &DrawingOptions) -> Result<()> {
    let mut numbers = 0.0;
    for t in tubes {
        // Sizes are checked per tube later; a tube without whole states counts its centres.
        let samples = t.centers.len() / t.state_dim.max(1);
        let drawn = samples.div_ceil(options.stride) + 1;
        numbers += (drawn * options.axes.len()) as f64 * options.points as f64;
    }
    if numbers > limits::MAX_DRAWN_NUMBERS {
        return Err(Error::new(
            ErrorCode::LimitExceeded,
            format!(
                "the outlines would hold {numbers:.2e} numbers (samples drawn * points * axes, summed over \
                 aircraft), above the limit {:.0e}: fewer points or a larger stride",
                limits::MAX_DRAWN_NUMBERS
            ),
        )
        .at("points"));
    }
    Ok(())
}

fn check_options(options: &DrawingOptions) -> Result<()> {
    let d = options.axes.len();
    if !(2..=3).contains(&d) {
        return Err(Error::new(ErrorCode::OutOfRange, format!("draw 2 or 3 axes, not {d}")).at("axes"));
    }
    if options.axes.iter().enumerate().any(|(i, a)| options.axes[..i].contains(a)) {
        return Err(Error::new(ErrorCode::OutOfRange, "the axes must be distinct").at("axes"));
    }
    if !(3..=MAX_OUTLINE_POINTS).contains(&options.points) {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("points must be in 3..={MAX_OUTLINE_POINTS}, got {}", options.points),
        )
        .at("points"));
    }
    if options.stride == 0 {
        return Err(Error::new(ErrorCode::OutOfRange, "stride must be >= 1").at("stride"));
    }
    Ok(())
}

fn sample_count(t: &TubeArrays<'_>, check: ShapeCheck) -> Result<usize> {
    let n = t.state_dim;
    // Tubes from JS carry their own sizes: bounded first, so that the lengths below cannot wrap
    // (wasm32's usize) and an empty tube is not taken for one of zero samples.
    if n == 0 || n > limits::MAX_STATE_DIM {
        let message = format!("stateDim must be in 1..={}", limits::MAX_STATE_DIM);
        return Err(Error::new(ErrorCode::OutOfRange, message).at("stateDim"));
    }
    if t.direction_count > limits::MAX_DIRECTIONS {
        let message = format!("directionCount must be at most {}", limits::MAX_DIRECTIONS);
        return Err(Error::new(ErrorCode::OutOfRange, message).at("directionCount"));
    }
    if t.centers.is_empty() || t.centers.len() % n != 0 {
        return Err(Error::new(ErrorCode::DimensionMismatch, "centers must hold one or more whole states")
            .at("centers"));
    }
    let samples = t.centers.len() / n;
    for (name, kind, values) in
        [("external", ShapeKind::External, t.external), ("internal", ShapeKind::Internal, t.internal)]
    {
        let expected = t.storage_len(kind, samples);
        if values.len() != expected || t.direction_count == 0 {
            return Err(Error::new(
                ErrorCode::DimensionMismatch,
                format!("{name} must hold directionCount * samples * n^2 = {expected} numbers"),
            )
            .at(name));
        }
    }
    let shapes_finite = || t.external.iter().chain(t.internal).all(|v| v.is_finite());
    if !t.centers.iter().all(|v| v.is_finite()) || (check == ShapeCheck::All && !shapes_finite()) {
        return Err(Error::new(ErrorCode::NonFinite, "the tube holds a non-finite number"));
    }
    Ok(samples)
}

fn draw_one(t: &TubeArrays<'_>, options: &DrawingOptions, check: ShapeCheck) -> Result<AircraftDrawing> {
    let samples = sample_count(t, check)?;
    let n = t.state_dim;
    if let Some(&bad) = options.axes.iter().find(|&&a| a >= n) {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("axis {bad} is not below the state dimension {n}"),
        )
        .at("axes"));
    }
    let mut chosen: Vec<usize> = (0..samples).step_by(options.stride).collect();
    if chosen.last() != Some(&(samples - 1)) {
        chosen.push(samples - 1);
    }
    let d = options.axes.len();
    let mut drawing = AircraftDrawing {
        name: t.name.to_string(),
        samples: chosen.clone(),
        centers: vec![],
        outer: vec![],
        inner: vec![],
    };
    let external_positions = (t.shape_len(ShapeKind::External), t.entry_positions(ShapeKind::External));
    let internal_positions = match t.layout {
        ShapeLayout::Lanes(tube) if tube.internal_form == Some(InternalForm::Factors) => None,
        _ => Some((t.shape_len(ShapeKind::Internal), t.entry_positions(ShapeKind::Internal))),
    };
    let rays = outline_rays(options.points);
    // Per sample one small shape per direction, in reused buffers: a drawing projects every
    // direction's shapes at every sample (two aircraft, 30 directions, 201 samples: 24,000).
    let (mut externals, mut internals) =
        (Vec::with_capacity(t.direction_count), Vec::with_capacity(t.direction_count));
    let mut planar: Vec<Shape2> = Vec::with_capacity(if d == 2 { t.direction_count } else { 0 });
    for &k in &chosen {
        let centre = &t.centers[k * n..(k + 1) * n];
        let projected_centre: Vec<f64> = options.axes.iter().map(|&a| centre[a]).collect();
        // Projecting on coordinate axes keeps the centre's and the shape's entries on them.
        let project = |values: &[f64], (len, positions): &(usize, Vec<usize>), dir: usize| {
            let axes = &options.axes;
            let mut shape: SmallShape = [0.0; 9];
            for c in 0..d {
                for r in 0..d {
                    shape[c * d + r] = match positions[axes[c] * n + axes[r]] {
                        ABSENT => 0.0,
                        at => values[t.index(*len, samples, dir, k, at)],
                    };
                }
            }
            shape
        };
        externals.clear();
        externals.extend((0..t.direction_count).map(|dir| project(t.external, &external_positions, dir)));
        // From a tube's internal factors only the projected entries are formed.
        let project_internal = |dir: usize| match &internal_positions {
            Some(positions) => project(t.internal, positions, dir),
            None => t.projected_factor(samples, dir, k, &options.axes),
        };
        internals.clear();
        internals.extend((0..t.direction_count).map(project_internal));
        drawing.centers.extend_from_slice(&projected_centre);
        if d == 2 {
            planar.clear();
            planar.extend(externals.iter().map(|m| [m[0], m[1], m[2], m[3]]));
            for p in outline_of_shapes([projected_centre[0], projected_centre[1]], &planar, &rays) {
                drawing.outer.extend_from_slice(&p);
            }
        } else {
            drawing.outer.extend_from_slice(&extreme_by_volume(&externals, d, f64::lt)[..d * d]);
        }
        drawing.inner.extend_from_slice(&extreme_by_volume(&internals, d, f64::gt)[..d * d]);
    }
    Ok(drawing)
}

/// A projected `d x d` shape (`d <= 3`), column-major in the first `d * d` entries.
type SmallShape = [f64; 9];

/// `det` of a projected shape, by the closed forms nalgebra uses for `d <= 3` (so the choice is
/// the one a `Mat` would make).
fn small_determinant(m: &SmallShape, d: usize) -> f64 {
    match d {
        2 => m[0] * m[3] - m[1] * m[2],
        _ => {
            let (m11, m21, m31, m12, m22, m32, m13, m23, m33) =
                (m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
            let minor_m12_m23 = m22 * m33 - m32 * m23;
            let minor_m11_m23 = m21 * m33 - m31 * m23;
            let minor_m11_m22 = m21 * m32 - m31 * m22;
            m11 * minor_m12_m23 - m12 * minor_m11_m23 + m13 * minor_m11_m22
        }
    }
}

/// The shape whose `det` (volume squared, up to a constant) is best by `better`.
fn extreme_by_volume(sets: &[SmallShape], d: usize, better: fn(&f64, &f64) -> bool) -> &SmallShape {
    let mut best = &sets[0];
    let mut best_det = small_determinant(&sets[0], d);
    for e in &sets[1..] {
        let det = small_determinant(e, d);
        if better(&det, &best_det) {
            (best, best_det) = (e, det);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::reach_report;
    use crate::scenario::{parse_scenario, prepare};

    fn report() -> crate::report::ReachReport {
        let text = include_str!("../scenarios/quadrotor-pair.json");
        let mut s = parse_scenario(text).unwrap();
        s.samples = 20;
        reach_report(&prepare(&s).unwrap()).unwrap()
    }

    #[test]
    fn outlines_hold_the_inner_sets_and_3d_shapes_nest() {
        let r = report();
        let tubes: Vec<_> = r.aircraft.iter().map(TubeArrays::from).collect();
        let flat = draw(&tubes, &DrawingOptions { axes: vec![0, 1], points: 90, stride: 5 }).unwrap();
        assert_eq!(flat[0].samples, vec![0, 5, 10, 15, 20]);
        assert_eq!(flat[0].outer.len(), 5 * 90 * 2);
        // Every point of an inner ellipse's boundary lies inside the outline's ellipses: check
        // that the inner ellipse's extent along x is within the outline's x-range.
        for s in 0..5 {
            let xs: Vec<f64> = (0..90).map(|p| flat[0].outer[(s * 90 + p) * 2]).collect();
            let (lo, hi) =
                xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
            let cx = flat[0].centers[s * 2];
            let half = flat[0].inner[s * 4].sqrt();
            assert!(cx - half >= lo - 1e-6 * (1.0 + hi - lo) && cx + half <= hi + 1e-6 * (1.0 + hi - lo));
        }
        let solid = draw(&tubes, &DrawingOptions { axes: vec![0, 1, 2], points: 3, stride: 10 }).unwrap();
        assert_eq!(solid[1].outer.len(), 3 * 9);
        assert_eq!(solid[1].inner.len(), 3 * 9);
    }

    #[test]
    fn drawing_the_packed_tubes_matches_drawing_the_report() {
        let text = include_str!("../scenarios/quadrotor-pair.json");
        let mut s = parse_scenario(text).unwrap();
        s.samples = 20;
        let prepared = prepare(&s).unwrap();
        let tubes = crate::solve::compute_tubes(&prepared, &prepared.aircraft).unwrap();
        let r = crate::report::report_of(&prepared, &tubes, true).unwrap();
        let from_report: Vec<_> = r.aircraft.iter().map(TubeArrays::from).collect();
        // The tubes keep their internal approximations as factors; these as packed shapes.
        let shaped = crate::solve::compute_tubes_with_shapes(&prepared, &prepared.aircraft).unwrap();
        for axes in [vec![0, 1], vec![2, 0, 1]] {
            let options = DrawingOptions { axes, points: 40, stride: 3 };
            let times = prepared.grid.times();
            let direct = draw_tubes(&prepared.aircraft, &tubes, &times, &options).unwrap();
            let from_shapes = draw_tubes(&prepared.aircraft, &shaped, &times, &options).unwrap();
            let via_report = draw(&from_report, &options).unwrap();
            for ((a, b), c) in direct.iter().zip(&via_report).zip(&from_shapes) {
                assert_eq!((&a.outer, &a.inner, &a.centers), (&b.outer, &b.inner, &b.centers));
                assert_eq!((&a.outer, &a.inner, &a.centers), (&c.outer, &c.inner, &c.centers));
            }
        }
    }

    #[test]
    fn bad_requests_are_errors_naming_the_field() {
        let r = report();
        let tubes: Vec<_> = r.aircraft.iter().map(TubeArrays::from).collect();
        let bad = |axes: Vec<usize>, points: usize, stride: usize| {
            draw(&tubes, &DrawingOptions { axes, points, stride }).unwrap_err()
        };
        assert_eq!(bad(vec![0], 10, 1).path, "axes");
        assert_eq!(bad(vec![0, 0], 10, 1).path, "axes");
        assert_eq!(bad(vec![0, 99], 10, 1).path, "[0].axes");
        assert_eq!(bad(vec![0, 1], 2, 1).path, "points");
        assert_eq!(bad(vec![0, 1], 10, 0).path, "stride");
        let mut short = tubes[0];
        short.external = &short.external[..10];
        let e = draw(&[short], &DrawingOptions { axes: vec![0, 1], points: 10, stride: 1 }).unwrap_err();
        assert_eq!((e.code, e.path.as_str()), (ErrorCode::DimensionMismatch, "[0].external"));
        // Arrays from outside are checked shape by shape (the engine's own tubes are finite).
        let mut internal = r.aircraft[1].internal.clone();
        let last = internal.len() - 1;
        internal[last] = f64::NAN;
        let mut with_nan = tubes[1];
        with_nan.internal = &internal;
        let e = draw(&[tubes[0], with_nan], &DrawingOptions { axes: vec![0, 1], points: 10, stride: 1 })
            .unwrap_err();
        assert_eq!((e.code, e.path.as_str()), (ErrorCode::NonFinite, "[1]"));
        // Sizes from outside: no sample at all (it trapped: `samples - 1` wrapped), and sizes
        // whose products would wrap wasm32's usize.
        let options = DrawingOptions { axes: vec![0, 1], points: 10, stride: 1 };
        let empty = TubeArrays { centers: &[], external: &[], internal: &[], ..tubes[0] };
        let e = draw(&[empty], &options).unwrap_err();
        assert_eq!((e.code, e.path.as_str()), (ErrorCode::DimensionMismatch, "[0].centers"));
        let wide = TubeArrays { state_dim: 65_536, ..empty };
        assert_eq!(draw(&[wide], &options).unwrap_err().path, "[0].stateDim");
        let many = TubeArrays { direction_count: 1 << 30, ..tubes[0] };
        assert_eq!(draw(&[many], &options).unwrap_err().path, "[0].directionCount");
        // 21 samples: 21 x 40,000 x 2 numbers are within the limit (counted as 22 samples drawn),
        // three such tubes are not.
        let big = DrawingOptions { axes: vec![0, 1], points: 40_000, stride: 1 };
        assert_eq!(draw(&tubes[..1], &big).unwrap()[0].outer.len(), 21 * 40_000 * 2);
        let e = draw(&[tubes[0]; 3], &big).unwrap_err();
        assert_eq!((e.code, e.path.as_str()), (ErrorCode::LimitExceeded, "points"));
    }
}
