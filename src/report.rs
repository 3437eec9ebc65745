//! Results as data: the reach tubes of every aircraft in world coordinates, and at the closest
//! time of each pair whether their outer sets, inflated by the separation, can be told apart.
//!
//! Bulk numbers are flat arrays with a documented layout (see [`LAYOUT`]), so they cross to
//! JavaScript as typed arrays without reshaping.

use serde::Serialize;

use crate::dynamics::LinearizedModel;
use crate::ellipsoid::{Ellipsoid, Proximity};
use crate::error::Result;
use crate::linalg::{stable_order, Mat, Vector};
use crate::reach::directions::{search_unit_direction, GaussianSteps};
use crate::reach::parallel::{map_on_threads, thread_limit};
use crate::reach::tube::ShapeKind;
use crate::reach::{PositionExternals, ReachTube};
use crate::scenario::{PreparedAircraft, PreparedScenario};
use crate::verify::rounding_allowance;

/// Layout of the flat arrays of an [`AircraftReach`].
pub const LAYOUT: &str = "centers: [sample][state]; goodCurves: [direction][sample][state]; \
external, internal: [direction][sample][n*n] column-major shape matrices; samples are at `times`";

/// How many inner ellipsoids per aircraft enter the inner-distance check (the ones reaching
/// furthest towards the other aircraft).
const INNER_CANDIDATES: usize = 6;
/// Hill-climbing trials when searching a separating direction.
const SEARCH_TRIALS: usize = 400;

/// The result of `reach`.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ReachReport {
    /// Engine name and version.
    pub engine: String,
    /// Scenario name, if it has one.
    pub scenario: Option<String>,
    /// Sample times (s), `samples + 1` of them.
    pub times: Vec<f64>,
    /// Recursion step (s).
    pub step: f64,
    /// Required separation (m).
    pub separation: f64,
    /// Layout of the flat arrays.
    pub layout: &'static str,
    /// Per aircraft.
    pub aircraft: Vec<AircraftReach>,
    /// Per pair of aircraft with the same position dimension, the closest approach.
    pub closest: Vec<ClosestApproach>,
}

/// One aircraft's model, sets and tube (world coordinates).
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct AircraftReach {
    /// Name.
    pub name: String,
    /// The model used.
    pub model: ModelReport,
    /// Initial set (world coordinates).
    pub initial_set: SetReport,
    /// Control set (absolute units).
    pub control_set: SetReport,
    /// Disturbance set, if any.
    pub disturbance: Option<SetReport>,
    /// State dimension `n`.
    pub state_dim: usize,
    /// Number of directions.
    pub direction_count: usize,
    /// Centres per sample, world coordinates, flat `[sample][state]`.
    pub centers: Vec<f64>,
    /// Good-curve directions (unit), flat `[direction][sample][state]`.
    pub good_curves: Vec<f64>,
    /// External shapes, flat `[direction][sample][n*n]` column-major.
    pub external: Vec<f64>,
    /// Internal shapes, same layout.
    pub internal: Vec<f64>,
}

/// The model an aircraft's tube was computed with.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ModelReport {
    /// `quadrotor`, `fixedWing` or `linear`.
    pub kind: &'static str,
    /// `A`, rows.
    pub a: Vec<Vec<f64>>,
    /// `B`, rows.
    pub b: Vec<Vec<f64>>,
    /// `G`, rows, if there is a disturbance.
    pub g: Option<Vec<Vec<f64>>>,
    /// State names.
    pub state_names: Vec<String>,
    /// Input names.
    pub input_names: Vec<String>,
    /// Indices of the position coordinates.
    pub position_axes: Vec<usize>,
    /// `x*(0)`.
    pub trim_state: Vec<f64>,
    /// `dx*/dt`.
    pub trim_rate: Vec<f64>,
    /// `u*`.
    pub trim_input: Vec<f64>,
}

/// An ellipsoid as centre and shape rows.
#[derive(Debug, Clone, Serialize)]
pub struct SetReport {
    /// Centre.
    pub center: Vec<f64>,
    /// Shape matrix, rows.
    pub shape: Vec<Vec<f64>>,
}

/// Closest approach of two aircraft along their nominal (centre) trajectories.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ClosestApproach {
    /// Names of the two aircraft, `[first, second]`.
    pub pair: [String; 2],
    /// Sample index of the closest approach of the centres.
    pub sample: usize,
    /// Its time (s).
    pub time: f64,
    /// Distance between the centres' positions there (m).
    pub centre_distance: f64,
    /// Best separating direction found (unit, position space, pointing from first to second).
    pub direction: Vec<f64>,
    /// `min over second's outer set <l, x> - max over first's outer set <l, x> - separation`
    /// along `direction`, from rigorous support bounds, less the verifier's rounding allowance
    /// ([`crate::verify::rounding_allowance`]): `>= 0` proves the outer sets inflated by the
    /// separation are apart at this time.
    pub separation_margin: f64,
    /// Whether `separation_margin >= 0`.
    pub outer_sets_separated: bool,
    /// An upper bound on the true distance between the reach sets at this time: the distance of
    /// two inner ellipsoids (inner sets contain only reachable states), plus the rounding
    /// allowance.
    pub inner_distance_upper_bound: f64,
    /// Whether `inner_distance_upper_bound < separation`: some pair of reachable states is
    /// provably closer than the separation, so no certificate can exist.
    pub separation_violated: bool,
}

/// Computes the tubes of every aircraft and the closest-approach checks.
pub fn reach_report(prepared: &PreparedScenario) -> Result<ReachReport> {
    reach_report_with_tubes(prepared).map(|(report, _)| report)
}

/// [`reach_report`] and the tubes behind it (for a certificate of the same tubes).
pub fn reach_report_with_tubes(prepared: &PreparedScenario) -> Result<(ReachReport, Vec<ReachTube>)> {
    let tubes = crate::solve::compute_tubes_with_shapes(prepared, &prepared.aircraft)?;
    Ok((report_of(prepared, &tubes, true)?, tubes))
}

/// The report of computed `tubes`; without `with_shapes`, the aircraft's `goodCurves`,
/// `external` and `internal` stay empty (no copy of the shapes, for callers that only draw).
pub fn report_of(prepared: &PreparedScenario, tubes: &[ReachTube], with_shapes: bool) -> Result<ReachReport> {
    let times = prepared.grid.times();
    let separation = prepared.scenario.separation;
    let mut closest = Vec::new();
    for i in 0..tubes.len() {
        for j in i + 1..tubes.len() {
            let (a, b) = (&prepared.aircraft[i], &prepared.aircraft[j]);
            if a.model.position_axes.len() == b.model.position_axes.len() {
                closest.push(closest_approach([a, b], [&tubes[i], &tubes[j]], &times, separation)?);
            }
        }
    }
    let aircraft = prepared
        .aircraft
        .iter()
        .zip(tubes)
        .map(|(a, t)| if with_shapes { aircraft_reach(a, t, &times) } else { aircraft_summary(a, t, &times) })
        .collect();
    Ok(ReachReport {
        engine: format!("reachguard {}", env!("CARGO_PKG_VERSION")),
        scenario: prepared.scenario.name.clone(),
        times,
        step: prepared.grid.step(),
        separation,
        layout: LAYOUT,
        aircraft,
        closest,
    })
}

/// The centres of a tube in world coordinates (the trim added), `[sample][state]`.
pub fn world_centers(a: &PreparedAircraft, tube: &ReachTube, times: &[f64]) -> Vec<f64> {
    tube.centers.iter().zip(times).flat_map(|(c, &t)| (c + a.model.trim_at(t)).as_slice().to_vec()).collect()
}

/// One aircraft's tube as flat arrays in world coordinates (see [`LAYOUT`]).
pub fn aircraft_reach(a: &PreparedAircraft, tube: &ReachTube, times: &[f64]) -> AircraftReach {
    AircraftReach {
        good_curves: tube.good_curves.clone(),
        external: tube.full_shapes(ShapeKind::External, thread_limit()),
        internal: tube.full_shapes(ShapeKind::Internal, thread_limit()),
        ..aircraft_summary(a, tube, times)
    }
}

/// [`aircraft_reach`] without the shapes and good curves (empty).
pub fn aircraft_summary(a: &PreparedAircraft, tube: &ReachTube, times: &[f64]) -> AircraftReach {
    let centers = world_centers(a, tube, times);
    AircraftReach {
        name: a.name.clone(),
        model: model_report(a.model_kind, &a.model),
        initial_set: set_report(&a.initial_set),
        control_set: set_report(&a.control_set),
        disturbance: a.disturbance.as_ref().map(set_report),
        state_dim: tube.n,
        direction_count: tube.direction_count,
        centers,
        good_curves: Vec::new(),
        external: Vec::new(),
        internal: Vec::new(),
    }
}

fn rows(m: &Mat) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn model_report(kind: &'static str, m: &LinearizedModel) -> ModelReport {
    ModelReport {
        kind,
        a: rows(&m.a),
        b: rows(&m.b),
        g: m.g.as_ref().map(rows),
        state_names: m.state_names.clone(),
        input_names: m.input_names.clone(),
        position_axes: m.position_axes.clone(),
        trim_state: m.trim_state.as_slice().to_vec(),
        trim_rate: m.trim_rate.as_slice().to_vec(),
        trim_input: m.trim_input.as_slice().to_vec(),
    }
}

/// An ellipsoid as centre and shape rows.
pub fn set_report(e: &Ellipsoid) -> SetReport {
    SetReport { center: e.center().as_slice().to_vec(), shape: rows(e.shape()) }
}

/// World-coordinate views of one aircraft's tube at one sample.
struct AtSample<'a> {
    aircraft: &'a PreparedAircraft,
    tube: &'a ReachTube,
    sample: usize,
    trim: Vector,
}

impl AtSample<'_> {
    fn embed(&self, l_pos: &Vector) -> Vector {
        self.aircraft.model.embed_position(l_pos.as_slice())
    }

    fn position(&self) -> Vector {
        self.aircraft.model.position_of(&(&self.tube.centers[self.sample] + &self.trim))
    }

    fn position_externals(&self) -> PositionExternals {
        self.tube.position_externals(self.sample, &self.aircraft.model.position_axes, self.position())
    }

    /// Rigorous upper bound of the world support in position direction `l_pos`.
    fn outer_support(&self, l_pos: &Vector) -> f64 {
        let l = self.embed(l_pos);
        self.tube.outer_support(&l, self.sample) + l.dot(&self.trim)
    }

    /// Inner ellipsoids projected onto position, world coordinates, those reaching furthest
    /// along `l_pos` first.
    fn inner_candidates(&self, l_pos: &Vector) -> Result<Vec<Ellipsoid>> {
        let l = self.embed(l_pos);
        let widths = self.tube.internal_half_widths(self.sample, &l);
        stable_order(&widths, true)
            .into_iter()
            .take(INNER_CANDIDATES)
            .map(|d| {
                let e = self.tube.internal_ellipsoid(d, self.sample);
                Ellipsoid::from_parts_unchecked(e.center() + &self.trim, e.shape().clone())
                    .project(&self.aircraft.model.position_axes)
            })
            .collect()
    }
}

fn closest_approach(
    aircraft: [&PreparedAircraft; 2],
    tubes: [&ReachTube; 2],
    times: &[f64],
    separation: f64,
) -> Result<ClosestApproach> {
    let at = |i: usize, k: usize| AtSample {
        aircraft: aircraft[i],
        tube: tubes[i],
        sample: k,
        trim: aircraft[i].model.trim_at(times[k]),
    };
    let sample = (0..times.len())
        .map(|k| (k, (at(0, k).position() - at(1, k).position()).norm()))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .map_or(0, |(k, _)| k);
    let (first, second) = (at(0, sample), at(1, sample));
    let offset = second.position() - first.position();
    let centre_distance = offset.norm();
    let start = if centre_distance > 0.0 { &offset / centre_distance } else { unit_axis(offset.len()) };
    // Search with the externals alone (cheap on position blocks), then take the best bound,
    // the rigorous per-step one included, along the direction found.
    let (first_externals, second_externals) = (first.position_externals(), second.position_externals());
    let cheap = |l: &Vector| PositionExternals::gap(&first_externals, &second_externals, l) - separation;
    let direction = hill_climb(&start, &cheap);
    let margin = |l: &Vector| -second.outer_support(&(-l)) - first.outer_support(l) - separation;
    let allowance = rounding_allowance(first.position().as_slice(), second.position().as_slice(), separation);
    let separation_margin = margin(&direction).max(cheap(&direction)) - allowance;
    let inner_distance_upper_bound = inner_distance(&first, &second, &start)? + allowance;
    Ok(ClosestApproach {
        pair: [aircraft[0].name.clone(), aircraft[1].name.clone()],
        sample,
        time: times[sample],
        centre_distance,
        direction: direction.as_slice().to_vec(),
        separation_margin,
        outer_sets_separated: separation_margin >= 0.0,
        inner_distance_upper_bound,
        separation_violated: inner_distance_upper_bound < separation,
    })
}

fn unit_axis(n: usize) -> Vector {
    let mut e = Vector::zeros(n);
    if n > 0 {
        e[0] = 1.0;
    }
    e
}

/// Maximises `f` over unit vectors near `start` (deterministic). Any direction is a valid
/// certificate, so a local optimum is enough.
fn hill_climb(start: &Vector, f: &dyn Fn(&Vector) -> f64) -> Vector {
    let steps = GaussianSteps::new(0x0C10_5E57, SEARCH_TRIALS, start.len());
    search_unit_direction(start.clone(), f(start), f, &steps, 0.97).0
}

/// Least distance between an inner ellipsoid of each aircraft (an upper bound on the distance
/// of the true reach sets, since inner sets hold only reachable states).
fn inner_distance(first: &AtSample<'_>, second: &AtSample<'_>, towards_second: &Vector) -> Result<f64> {
    let a = first.inner_candidates(towards_second)?;
    let b = second.inner_candidates(&(-towards_second))?;
    // The 36 distances are a tenth of a `reach`: a row of them per task, on the pool when
    // there is one (the least is the same whichever order they come in).
    let rows: Vec<&Ellipsoid> = a.iter().collect();
    let least_per_row = map_on_threads(rows, thread_limit(), |ea| {
        b.iter()
            // A pair whose distance did not converge proves nothing; the others still do.
            .filter_map(|eb| match ea.distance(eb) {
                Ok(Proximity::Separated { upper, .. }) => Some(upper),
                Ok(Proximity::Intersecting { gap, .. }) => Some(gap),
                Err(_) => None,
            })
            .fold(f64::INFINITY, f64::min)
    });
    Ok(least_per_row.into_iter().fold(f64::INFINITY, f64::min))
}
