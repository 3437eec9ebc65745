//! Validation of a parsed [`Scenario`] into models and reach problems. Every check names the
//! offending field, and all limits are checked before any heavy work.

use super::{AircraftSpec, DirectionAnchor, DirectionSpec, MatrixSpec, ModelSpec, Scenario, SetSpec};
use crate::dynamics::discretize::expm;
use crate::dynamics::fixedwing::{cruise_model, AerosondeParams};
use crate::dynamics::quadrotor::{hover_model, QuadrotorParams};
use crate::dynamics::{numbered_names, LinearizedModel};
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::limits;
use crate::linalg::{check_finite, unit, Mat, Vector};
use crate::reach::directions::kept_directions;
use crate::reach::{default_directions, ReachProblem, TimeGrid};

/// Default number of directions.
pub const DEFAULT_DIRECTIONS: usize = 30;

/// One validated aircraft: its model, its sets in world/absolute units, and the reach problem
/// in deviation coordinates (`x - x*(t)`, `u - u*`).
#[derive(Debug, Clone)]
pub struct PreparedAircraft {
    /// Name from the scenario.
    pub name: String,
    /// `"quadrotor"`, `"fixedWing"` or `"linear"`.
    pub model_kind: &'static str,
    /// The linearised model with its trim.
    pub model: LinearizedModel,
    /// Initial set in world coordinates.
    pub initial_set: Ellipsoid,
    /// Control set in absolute input units.
    pub control_set: Ellipsoid,
    /// Disturbance set, if any.
    pub disturbance: Option<Ellipsoid>,
    /// The reach problem of the deviation dynamics.
    pub problem: ReachProblem,
    /// Initial directions of the approximations (unit), from the scenario's `directions`.
    pub directions: Vec<Vector>,
}

/// A validated scenario, ready for reach computations.
#[derive(Debug, Clone)]
pub struct PreparedScenario {
    /// The scenario as given.
    pub scenario: Scenario,
    /// Its time grid.
    pub grid: TimeGrid,
    /// The aircraft, in order.
    pub aircraft: Vec<PreparedAircraft>,
}

/// Validates `scenario` and builds its models and problems.
pub fn prepare(scenario: &Scenario) -> Result<PreparedScenario> {
    let grid = TimeGrid::new(scenario.horizon, scenario.samples, scenario.substeps)?;
    check_scalars(scenario)?;
    check_aircraft_count(scenario)?;
    let mut aircraft = scenario
        .aircraft
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let aircraft = prepare_aircraft(a).map_err(|e| e.at(&format!("[{i}]")).at("aircraft"))?;
            // Directions are one top-level field shared by all aircraft; errors name it there.
            let directions = build_directions(&scenario.directions, aircraft.model.state_dim())
                .map_err(|e| e.at("directions"))?;
            Ok(PreparedAircraft { directions, ..aircraft })
        })
        .collect::<Result<Vec<_>>>()?;
    // The limits first: carrying the directions back costs `samples n^2` each (16 aircraft at
    // n = 64 and 512 directions took 34 s before being refused).
    check_work(&aircraft, &grid)?;
    for (i, a) in aircraft.iter_mut().enumerate() {
        // Dynamics too fast for the grid (`e^{A h}` overflows) are the model's fault, named
        // there whichever step finds them; the default anchor finds them carrying the
        // directions back, and is asked again only then.
        let steppable =
            |a: &Mat| expm(a, grid.sample_step()).map_err(|e| e.at(&format!("aircraft[{i}].model")));
        if matches!(scenario.directions.anchor, DirectionAnchor::End) {
            let given = std::mem::take(&mut a.directions);
            a.directions = directions_at_start(given, &a.problem.a, &grid)
                .map_err(|e| steppable(&a.problem.a).err().unwrap_or_else(|| e.at("directions.anchor")))?;
        } else {
            steppable(&a.problem.a)?;
        }
    }
    check_synthesis(scenario, &aircraft)?;
    Ok(PreparedScenario { scenario: scenario.clone(), grid, aircraft })
}

fn check_scalars(s: &Scenario) -> Result<()> {
    non_negative(s.separation, "separation")?;
    let k = s.synthesis.k;
    if !k.is_finite() {
        return Err(Error::new(ErrorCode::NonFinite, "k must be finite").at("synthesis.k"));
    }
    if k <= 0.0 {
        return Err(
            Error::new(ErrorCode::OutOfRange, format!("k must be positive, got {k}")).at("synthesis.k")
        );
    }
    if s.synthesis.pareto_k.len() > limits::MAX_PARETO_POINTS {
        return Err(Error::new(
            ErrorCode::LimitExceeded,
            format!("{} values of k; the limit is {}", s.synthesis.pareto_k.len(), limits::MAX_PARETO_POINTS),
        )
        .at("synthesis.paretoK"));
    }
    for (i, &k) in s.synthesis.pareto_k.iter().enumerate() {
        let path = format!("synthesis.paretoK[{i}]");
        if !k.is_finite() {
            return Err(Error::new(ErrorCode::NonFinite, "k must be finite").at(&path));
        }
        if k <= 0.0 {
            return Err(Error::new(ErrorCode::OutOfRange, format!("k must be positive, got {k}")).at(&path));
        }
    }
    if let Some(tau) = s.synthesis.tau {
        if !tau.is_finite() {
            return Err(Error::new(ErrorCode::NonFinite, "tau must be finite").at("synthesis.tau"));
        }
        if !(0.0..=s.horizon).contains(&tau) {
            return Err(Error::new(
                ErrorCode::OutOfRange,
                format!("tau must be within [0, horizon], got {tau}"),
            )
            .at("synthesis.tau"));
        }
    }
    Ok(())
}

fn non_negative(value: f64, path: &str) -> Result<()> {
    if !value.is_finite() {
        return Err(Error::new(ErrorCode::NonFinite, format!("{path} must be finite")).at(path));
    }
    if value < 0.0 {
        return Err(Error::new(ErrorCode::OutOfRange, format!("{path} must be >= 0, got {value}")).at(path));
    }
    Ok(())
}

fn check_aircraft_count(s: &Scenario) -> Result<()> {
    let count = s.aircraft.len();
    if count == 0 {
        return Err(
            Error::new(ErrorCode::OutOfRange, "a scenario needs at least one aircraft").at("aircraft")
        );
    }
    if count > limits::MAX_AIRCRAFT {
        return Err(Error::new(
            ErrorCode::LimitExceeded,
            format!("{count} aircraft; the limit is {}", limits::MAX_AIRCRAFT),
        )
        .at("aircraft"));
    }
    for (i, a) in s.aircraft.iter().enumerate() {
        if a.name.trim().is_empty() {
            return Err(Error::new(ErrorCode::OutOfRange, "the name must not be empty")
                .at(&format!("aircraft[{i}].name")));
        }
        if s.aircraft[..i].iter().any(|b| b.name == a.name) {
            return Err(Error::new(ErrorCode::OutOfRange, format!("the name {:?} is used twice", a.name))
                .at(&format!("aircraft[{i}].name")));
        }
    }
    Ok(())
}

fn check_work(aircraft: &[PreparedAircraft], grid: &TimeGrid) -> Result<()> {
    let (steps, samples) = (grid.total_steps() as f64, (grid.samples + 1) as f64);
    let work = sum_per_direction(aircraft, |n| steps * n * n * n);
    if work > limits::MAX_WORK {
        return Err(limit_at_samples(format!(
            "the work estimate directions * samples * substeps * n^3 = {work:.2e} exceeds the limit {:.0e}",
            limits::MAX_WORK
        )));
    }
    let stored = sum_per_direction(aircraft, |n| samples * (n * (n + 1.0) / 2.0 + n * n + n));
    if stored > limits::MAX_STORED_NUMBERS {
        return Err(limit_at_samples(format!(
            "the tubes would store directions * (samples + 1) * (n (n + 1) / 2 + n^2 + n) = {stored:.2e} \
             numbers, above the limit {:.0e}",
            limits::MAX_STORED_NUMBERS
        )));
    }
    Ok(())
}

/// `sum over aircraft of directions * per_direction(n)`, `n` the state dimension.
fn sum_per_direction(aircraft: &[PreparedAircraft], per_direction: impl Fn(f64) -> f64) -> f64 {
    aircraft.iter().map(|a| a.directions.len() as f64 * per_direction(a.model.state_dim() as f64)).sum()
}

fn limit_at_samples(message: String) -> Error {
    Error::new(ErrorCode::LimitExceeded, message).at("samples")
}

fn check_synthesis(s: &Scenario, aircraft: &[PreparedAircraft]) -> Result<()> {
    if let Some(name) = &s.synthesis.yielding {
        if !aircraft.iter().any(|a| &a.name == name) {
            return Err(Error::new(ErrorCode::OutOfRange, format!("no aircraft is named {name:?}"))
                .at("synthesis.yielding"));
        }
    }
    if let Some(l) = &s.synthesis.l_star {
        check_finite(l).map_err(|e| e.at("synthesis.lStar"))?;
        for a in aircraft {
            if l.len() != a.model.position_axes.len() {
                return Err(Error::new(
                    ErrorCode::DimensionMismatch,
                    format!("lStar must have {} entries (the position axes)", a.model.position_axes.len()),
                )
                .at("synthesis.lStar"));
            }
        }
        if l.iter().all(|v| *v == 0.0) {
            return Err(Error::new(ErrorCode::OutOfRange, "lStar must be non-zero").at("synthesis.lStar"));
        }
    }
    Ok(())
}

fn prepare_aircraft(spec: &AircraftSpec) -> Result<PreparedAircraft> {
    let (model_kind, mut model) = build_model(&spec.model).map_err(|e| e.at("model"))?;
    let n = model.state_dim();
    let initial_set = build_set(&spec.initial_set, &model.trim_state).map_err(|e| e.at("initialSet"))?;
    let control_set = build_set(&spec.control_set, &model.trim_input).map_err(|e| e.at("controlSet"))?;
    let disturbance = match &spec.disturbance {
        None => None,
        Some(d) => {
            let g = match &d.matrix {
                Some(m) => to_matrix(m, limits::MAX_STATE_DIM, limits::MAX_INPUT_DIM)
                    .map_err(|e| e.at("matrix").at("disturbance"))?,
                None => Mat::identity(n, n),
            };
            check_model_matrix(&g, n, None).map_err(|e| e.at("matrix").at("disturbance"))?;
            let set =
                build_set(&d.set, &Vector::zeros(g.ncols())).map_err(|e| e.at("set").at("disturbance"))?;
            model.g = Some(g);
            Some(set)
        }
    };
    let deviation_initial = shifted(&initial_set, &model.trim_state);
    let deviation_control = shifted(&control_set, &model.trim_input);
    let problem =
        ReachProblem::new(&model.system(), deviation_initial, deviation_control, disturbance.clone())?;
    Ok(PreparedAircraft {
        name: spec.name.clone(),
        model_kind,
        model,
        initial_set,
        control_set,
        disturbance,
        problem,
        directions: Vec::new(),
    })
}

fn shifted(set: &Ellipsoid, by: &Vector) -> Ellipsoid {
    Ellipsoid::from_parts_unchecked(set.center() - by, set.shape().clone())
}

fn build_model(spec: &ModelSpec) -> Result<(&'static str, LinearizedModel)> {
    match spec {
        ModelSpec::Quadrotor { mass, jxx, jyy } => {
            for (name, value) in [("mass", mass), ("jxx", jxx), ("jyy", jyy)] {
                finite(value.unwrap_or(1.0), name)?;
            }
            let d = QuadrotorParams::default();
            let params = QuadrotorParams {
                mass: mass.unwrap_or(d.mass),
                jxx: jxx.unwrap_or(d.jxx),
                jyy: jyy.unwrap_or(d.jyy),
            };
            Ok(("quadrotor", hover_model(&params)?))
        }
        ModelSpec::FixedWing { airspeed, heading, start } => {
            finite(*airspeed, "airspeed")?;
            finite(*heading, "heading")?;
            finite(start[0], "start[0]")?;
            finite(start[1], "start[1]")?;
            let model = cruise_model(&AerosondeParams::default(), *airspeed, *heading, start[0], start[1])?;
            Ok(("fixedWing", model))
        }
        ModelSpec::Linear { a, b, state_names, position_axes } => {
            let a = to_matrix(a, limits::MAX_STATE_DIM, limits::MAX_STATE_DIM).map_err(|e| e.at("a"))?;
            let n = a.nrows();
            check_model_matrix(&a, n, Some(n)).map_err(|e| e.at("a"))?;
            let b = to_matrix(b, limits::MAX_STATE_DIM, limits::MAX_INPUT_DIM).map_err(|e| e.at("b"))?;
            check_model_matrix(&b, n, None).map_err(|e| e.at("b"))?;
            let state_names = match state_names {
                Some(names) if names.len() != n => {
                    return Err(Error::new(
                        ErrorCode::DimensionMismatch,
                        format!("{} state names for {n} states", names.len()),
                    )
                    .at("stateNames"))
                }
                Some(names) => names.clone(),
                None => numbered_names("x", n),
            };
            let position_axes = match position_axes {
                Some(axes) => {
                    check_axes(axes, n).map_err(|e| e.at("positionAxes"))?;
                    axes.clone()
                }
                None => (0..n.min(3)).collect(),
            };
            let m = b.ncols();
            Ok((
                "linear",
                LinearizedModel {
                    a,
                    b,
                    g: None,
                    trim_state: Vector::zeros(n),
                    trim_rate: Vector::zeros(n),
                    trim_input: Vector::zeros(m),
                    state_names,
                    input_names: numbered_names("u", m),
                    position_axes,
                },
            ))
        }
    }
}

fn finite(value: f64, path: &str) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::new(ErrorCode::NonFinite, format!("must be finite, got {value}")).at(path))
    }
}

fn check_axes(axes: &[usize], n: usize) -> Result<()> {
    if axes.is_empty() || axes.len() > 3 {
        return Err(Error::new(ErrorCode::OutOfRange, "give one to three position axes"));
    }
    for (i, &axis) in axes.iter().enumerate() {
        if axis >= n || axes[..i].contains(&axis) {
            return Err(Error::new(
                ErrorCode::OutOfRange,
                format!("axis {axis} is out of range or repeated"),
            )
            .at(&format!("[{i}]")));
        }
    }
    Ok(())
}

/// Rows `n` (and columns if given), non-empty, entries within the documented bound.
fn check_model_matrix(m: &Mat, rows: usize, cols: Option<usize>) -> Result<()> {
    if m.nrows() != rows || cols.is_some_and(|c| m.ncols() != c) || m.ncols() == 0 {
        let expected = match cols {
            Some(c) => format!("{rows}x{c}"),
            None => format!("{rows} rows"),
        };
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("expected {expected}, got {}x{}", m.nrows(), m.ncols()),
        ));
    }
    if let Some(big) = m.iter().find(|v| v.abs() > limits::MAX_MATRIX_ENTRY) {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("entry {big:e} exceeds the documented bound {:e}", limits::MAX_MATRIX_ENTRY),
        ));
    }
    Ok(())
}

fn build_set(spec: &SetSpec, default_center: &Vector) -> Result<Ellipsoid> {
    let dim = default_center.len();
    let center = match &spec.center {
        Some(c) => {
            if c.len() != dim {
                return Err(Error::new(
                    ErrorCode::DimensionMismatch,
                    format!("expected {dim} entries for this model, got {}", c.len()),
                )
                .at("center"));
            }
            check_finite(c).map_err(|e| e.at("center"))?;
            Vector::from_column_slice(c)
        }
        None => default_center.clone(),
    };
    let shape =
        to_matrix(&spec.shape, limits::MAX_STATE_DIM, limits::MAX_STATE_DIM).map_err(|e| e.at("shape"))?;
    if shape.nrows() != dim || shape.ncols() != dim {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("expected a {dim}x{dim} matrix for this model, got {}x{}", shape.nrows(), shape.ncols()),
        )
        .at("shape"));
    }
    Ellipsoid::new(center, shape)
}

/// Converts a matrix spec, refusing sizes beyond `max_rows x max_cols` before allocating.
fn to_matrix(spec: &MatrixSpec, max_rows: usize, max_cols: usize) -> Result<Mat> {
    let too_big = |r: usize, c: usize| {
        Error::new(
            ErrorCode::LimitExceeded,
            format!("a {r}x{c} matrix exceeds the limit of {max_rows}x{max_cols}"),
        )
    };
    match spec {
        MatrixSpec::Diagonal { diagonal } => {
            if diagonal.len() > max_rows.min(max_cols) {
                return Err(too_big(diagonal.len(), diagonal.len()).at("diagonal"));
            }
            check_finite(diagonal).map_err(|e| e.at("diagonal"))?;
            Ok(Mat::from_diagonal(&Vector::from_column_slice(diagonal)))
        }
        MatrixSpec::Rows(rows) => {
            let cols = rows.first().map_or(0, Vec::len);
            if rows.len() > max_rows || cols > max_cols {
                return Err(too_big(rows.len(), cols));
            }
            for (i, row) in rows.iter().enumerate() {
                if row.len() != cols {
                    return Err(Error::new(
                        ErrorCode::DimensionMismatch,
                        format!("row {i} has {} entries, row 0 has {cols}", row.len()),
                    )
                    .at(&format!("[{i}]")));
                }
                if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                    return Err(
                        Error::new(ErrorCode::NonFinite, "numbers must be finite").at(&format!("[{i}][{j}]"))
                    );
                }
            }
            Ok(Mat::from_fn(rows.len(), cols, |i, j| rows[i][j]))
        }
    }
}

fn build_directions(spec: &DirectionSpec, n: usize) -> Result<Vec<Vector>> {
    match &spec.vectors {
        Some(vectors) => {
            if vectors.is_empty() || vectors.len() > limits::MAX_DIRECTIONS {
                return Err(Error::new(
                    if vectors.is_empty() { ErrorCode::OutOfRange } else { ErrorCode::LimitExceeded },
                    format!("give 1..={} directions, got {}", limits::MAX_DIRECTIONS, vectors.len()),
                )
                .at("vectors"));
            }
            vectors
                .iter()
                .enumerate()
                .map(|(i, v)| checked_direction(v, n).map_err(|e| e.at(&format!("vectors[{i}]"))))
                .collect()
        }
        None => {
            let count = spec.count.unwrap_or(DEFAULT_DIRECTIONS);
            if count == 0 || count > limits::MAX_DIRECTIONS {
                return Err(Error::new(
                    if count == 0 { ErrorCode::OutOfRange } else { ErrorCode::LimitExceeded },
                    format!("count must be in 1..={}, got {count}", limits::MAX_DIRECTIONS),
                )
                .at("count"));
            }
            Ok(default_directions(n, count))
        }
    }
}

/// The initial directions `l0 = e^{A' T} l` of directions `l` given at the end `T` of the grid.
/// Carrying them back costs `samples n^2` per direction, 40% of a quadrotor `reach` (0.75 ms
/// natively), so the results are kept like the default draws ([`kept_directions`]).
fn directions_at_start(at_end: Vec<Vector>, a: &Mat, grid: &TimeGrid) -> Result<Vec<Vector>> {
    let mut key = vec![1, grid.samples as u64, grid.sample_step().to_bits(), a.nrows() as u64];
    key.extend(a.iter().chain(at_end.iter().flat_map(|l| l.iter())).map(|x| x.to_bits()));
    kept_directions(key, || carried_to_start(at_end, a, grid))
}

/// [`directions_at_start`] computed: normalised after every sample step so that no growth of
/// `e^{A' T}` can overflow.
fn carried_to_start(at_end: Vec<Vector>, a: &Mat, grid: &TimeGrid) -> Result<Vec<Vector>> {
    let step_transpose = expm(a, grid.sample_step())?.transpose();
    let mut next = Vector::zeros(a.nrows());
    at_end
        .into_iter()
        .map(|mut l| {
            // One buffer for all the steps: an allocation per step was most of this loop.
            for _ in 0..grid.samples {
                step_transpose.mul_to(&l, &mut next);
                std::mem::swap(&mut l, &mut next);
                let norm = l.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(Error::new(
                        ErrorCode::Numerical,
                        "the directions cannot be carried back from the end of the window; use anchor \"start\"",
                    ));
                }
                l /= norm;
            }
            Ok(l)
        })
        .collect()
}

fn checked_direction(v: &[f64], n: usize) -> Result<Vector> {
    if v.len() != n {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            format!("expected {n} entries, got {}", v.len()),
        ));
    }
    check_finite(v)?;
    unit(&Vector::from_column_slice(v))
        .ok_or_else(|| Error::new(ErrorCode::OutOfRange, "a direction must be non-zero"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::quadrotor::{hover_model, QuadrotorParams};

    #[test]
    fn kept_directions_at_start_are_the_computed_ones_for_their_own_key_only() {
        let a = hover_model(&QuadrotorParams::default()).unwrap().a;
        let at_end = default_directions(10, 5);
        let grid = TimeGrid::new(5.0, 200, 1).unwrap();
        let computed = carried_to_start(at_end.clone(), &a, &grid).unwrap();
        assert_eq!(directions_at_start(at_end.clone(), &a, &grid).unwrap(), computed);
        // Asked again (kept) and for another grid or another A (not kept for them).
        assert_eq!(directions_at_start(at_end.clone(), &a, &grid).unwrap(), computed);
        let shorter = TimeGrid::new(2.5, 100, 1).unwrap();
        let other_grid = directions_at_start(at_end.clone(), &a, &shorter).unwrap();
        assert_eq!(other_grid, carried_to_start(at_end.clone(), &a, &shorter).unwrap());
        assert_ne!(other_grid, computed);
        let mut coupled = a.clone();
        coupled[(0, 5)] += 0.3;
        let other_model = directions_at_start(at_end.clone(), &coupled, &grid).unwrap();
        assert_eq!(other_model, carried_to_start(at_end, &coupled, &grid).unwrap());
        assert_ne!(other_model, computed);
    }
}
