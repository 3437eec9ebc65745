//! The JS API: thin translators between JavaScript values and the core (`wasm-bindgen`).
//!
//! Scenarios come in as a JS object or a JSON string; results go out as plain JS objects (no
//! wasm-owned handles to free), with every bulk array as a `Float64Array` whose layout the
//! TypeScript declarations below document. Malformed input throws a JS `Error` carrying `code`,
//! `message` and `path`, made in one place ([`into_error`]); solver outcomes are data.

use js_sys::{Array, Float64Array, Object, Reflect};
use serde::Serialize;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use crate::drawing::{draw, draw_tubes, AircraftDrawing, DrawingOptions, ShapeLayout, TubeArrays};
use crate::error::{Error, ErrorCode};
use crate::reach::parallel::guarded_feed;
use crate::reach::tube::ShapeKind;
use crate::reach::ReachTube;
use crate::report::{aircraft_summary, report_of, AircraftReach};
use crate::scenario::{parse_json, parse_scenario, prepare, PreparedAircraft, PreparedScenario, Scenario};
use crate::solve::{
    certify, compute_outer_tubes, compute_tubes, compute_tubes_with_shapes, solve_with as solve_core,
    Certificate, InitialTubes,
};

#[wasm_bindgen(typescript_custom_section)]
const TYPES: &'static str = include_str!("wasm_types.d.ts");

/// The one conversion of an engine error into a thrown JS value: an `Error` with `code`,
/// `message` and `path` properties.
fn into_error(e: Error) -> JsValue {
    let error = js_sys::Error::new(&e.message);
    // Setting a property on a fresh Error cannot fail.
    let _ = Reflect::set(&error, &"code".into(), &e.code.as_str().into());
    let _ = Reflect::set(&error, &"path".into(), &e.path.as_str().into());
    error.into()
}

/// A failure to build a call's JS result, with the code `numerical` (`ErrorCode::Internal` is
/// for a stopped pool thread alone, [`on_pool`]).
fn result_error(message: impl std::fmt::Display) -> Error {
    Error::new(ErrorCode::Numerical, format!("cannot build the result: {message}"))
}

/// `compute(send)` where a stopped pool thread of the threaded build cannot leave the call
/// waiting, with `take` of every array it sends, here, as they come ([`guarded_feed`]): every
/// computation that may use the pool goes through here, the conversions to JS values (which
/// cannot cross threads) stay on the calling thread.
fn on_pool<T: Send + 'static>(
    compute: impl FnOnce(&dyn Fn(Vec<f64>)) -> Result<T, Error> + Send + 'static,
    take: impl FnMut(Vec<f64>),
) -> Result<T, Error> {
    guarded_feed(compute, take).map_err(|_| {
        Error::new(
            ErrorCode::Internal,
            "a thread of the engine's pool stopped (an engine bug, please report it): load the module again",
        )
    })?
}

/// Every shape of `tubes` as full matrices ([`crate::report::LAYOUT`]), to `send`: each tube's
/// external, then its internal ones. Unpacked in wasm memory and copied into JS in one piece
/// ([`shapes_to_js`]), which JS does without zeroing the new array first. Against unpacking
/// runs into a small buffer and copying each into a zeroed array: the quadrotor `reach` 1.4-2.2
/// ms faster in the plain build, 1.7-8 ms in the threaded one (two builds called in turn in one
/// Node process, 60-80 calls each, 2026-12-21), and 251 bytes less gzipped module. In the
/// threaded build one pool thread unpacks the next array while the caller copies this one:
/// unpacking on both pool threads was about 0.6 ms slower (means of three runs of 300
/// alternating calls), probably because three threads then compete for two cores. The cost is
/// up to two arrays' worth (a tube's shapes) more wasm memory for the call.
fn send_full_shapes(tubes: &[ReachTube], send: &dyn Fn(Vec<f64>)) {
    for tube in tubes {
        for kind in [ShapeKind::External, ShapeKind::Internal] {
            send(tube.full_shapes(kind, 1));
        }
    }
}

/// The arrays [`send_full_shapes`] sent, as `Float64Array`s (pushed onto `arrays`).
fn shapes_to_js(arrays: &mut Vec<Float64Array>) -> impl FnMut(Vec<f64>) + '_ {
    |shapes| arrays.push(Float64Array::from(shapes.as_slice()))
}

/// A scenario from a JSON string or a JS object; errors name the field. An object goes through
/// JSON text, so that it is checked exactly like a string (unknown fields included), after a
/// walk that reports a non-finite number (which JSON cannot hold) with its path.
fn scenario_from(value: JsValue) -> Result<Scenario, Error> {
    parse_scenario(&json_text(&value, "a scenario is a JSON string or an object")?)
}

/// The JSON text of a string or an object.
fn json_text(value: &JsValue, what: &str) -> Result<String, Error> {
    if let Some(text) = value.as_string() {
        return Ok(text);
    }
    if !value.is_object() {
        return Err(Error::new(ErrorCode::MalformedJson, what));
    }
    if let Some(path) = non_finite_path(value, "", 0) {
        return Err(Error::new(ErrorCode::NonFinite, "a number is NaN or infinite").at(&path));
    }
    js_sys::JSON::stringify(value).ok().and_then(|t| t.as_string()).ok_or_else(|| {
        Error::new(ErrorCode::MalformedJson, "the object cannot be written as JSON (does it hold a cycle?)")
    })
}

/// Deepest nesting the non-finite walk follows (far beyond any scenario; a cycle stops here and
/// is then reported by `JSON.stringify`).
const MAX_NESTING: usize = 64;

/// The path of the first NaN or infinite number in `value`, in the engine's path syntax.
fn non_finite_path(value: &JsValue, path: &str, depth: usize) -> Option<String> {
    if let Some(x) = value.as_f64() {
        return (!x.is_finite()).then(|| path.to_string());
    }
    if depth >= MAX_NESTING || !value.is_object() {
        return None;
    }
    if Array::is_array(value) {
        return Array::from(value)
            .iter()
            .enumerate()
            .find_map(|(i, v)| non_finite_path(&v, &format!("{path}[{i}]"), depth + 1));
    }
    let object = value.unchecked_ref::<Object>();
    Object::entries(object).iter().find_map(|entry| {
        let pair = Array::from(&entry);
        let key = pair.get(0).as_string().unwrap_or_default();
        let child = if path.is_empty() { key } else { format!("{path}.{key}") };
        non_finite_path(&pair.get(1), &child, depth + 1)
    })
}

fn prepared_from(value: JsValue) -> Result<PreparedScenario, Error> {
    prepare(&scenario_from(value)?)
}

fn to_js<T: Serialize>(value: &T) -> Result<JsValue, Error> {
    value.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).map_err(result_error)
}

fn set(target: &JsValue, key: &str, value: &JsValue) -> Result<(), Error> {
    Reflect::set(target, &key.into(), value)
        .map(|_| ())
        .map_err(|_| result_error(format!("cannot set {key}")))
}

fn get(target: &JsValue, key: &str) -> Result<JsValue, Error> {
    Reflect::get(target, &key.into()).map_err(|_| result_error(format!("cannot read {key}")))
}

/// Aircraft reports as a JS array with their bulk numbers as `Float64Array`s: `centers` from
/// the reports, good curves from `tubes` and shapes from `shapes` (each tube's external and
/// internal ones, [`send_full_shapes`]); empty arrays where they have none.
fn tubes_to_js(
    mut aircraft: Vec<AircraftReach>,
    tubes: &[ReachTube],
    shapes: &mut std::vec::IntoIter<Float64Array>,
) -> Result<JsValue, Error> {
    let centers: Vec<Vec<f64>> = aircraft.iter_mut().map(|a| std::mem::take(&mut a.centers)).collect();
    let js = to_js(&aircraft)?;
    let list = Array::from(&js);
    let mut next_shapes = || shapes.next().unwrap_or_else(|| Float64Array::new_with_length(0));
    for (i, centers) in centers.iter().enumerate() {
        let target = list.get(i as u32);
        let good_curves = tubes.get(i).map_or(&[][..], |t| t.good_curves.as_slice());
        set(&target, "centers", &Float64Array::from(centers.as_slice()).into())?;
        set(&target, "goodCurves", &Float64Array::from(good_curves).into())?;
        set(&target, "external", &next_shapes().into())?;
        set(&target, "internal", &next_shapes().into())?;
    }
    Ok(js)
}

/// Replaces the per-sample arrays of every certificate pair by `Float64Array`s.
fn certificate_arrays_to_js(
    certificate: &JsValue,
    pairs: &[crate::verify::PairCertificate],
) -> Result<(), Error> {
    if certificate.is_null() || certificate.is_undefined() {
        return Ok(());
    }
    let list = Array::from(&get(certificate, "pairs")?);
    for (i, pair) in pairs.iter().enumerate() {
        let target = list.get(i as u32);
        set(&target, "sampleMargins", &Float64Array::from(pair.sample_margins.as_slice()).into())?;
        set(&target, "intervalMargins", &Float64Array::from(pair.interval_margins.as_slice()).into())?;
        set(&target, "directions", &Float64Array::from(pair.directions.as_slice()).into())?;
    }
    Ok(())
}

/// The engine's name and version, e.g. `"reachguard 0.1.0"`.
#[wasm_bindgen]
pub fn version() -> String {
    format!("reachguard {}", env!("CARGO_PKG_VERSION"))
}

/// The JSON Schema of a scenario, as an object. The checked-in copy (`schema/`, kept equal to
/// the generated one by `tests/schema.rs`, served minified), so the schema generator stays out
/// of the module.
#[wasm_bindgen(unchecked_return_type = "object")]
pub fn schema() -> Result<JsValue, JsValue> {
    let text = std::str::from_utf8(&crate::scenario::SCHEMA_MINIFIED).unwrap_or_default();
    js_sys::JSON::parse(text).map_err(|_| into_error(result_error("the schema is not JSON")))
}

/// Validates a scenario (object or JSON string): `{ valid: true }`, or throws.
#[wasm_bindgen(unchecked_return_type = "{ valid: true }")]
pub fn validate(
    #[wasm_bindgen(unchecked_param_type = "Scenario | string")] scenario: JsValue,
) -> Result<JsValue, JsValue> {
    prepared_from(scenario).map_err(into_error)?;
    let result = Object::new();
    set(&result, "valid", &JsValue::TRUE).map_err(into_error)?;
    Ok(result.into())
}

/// Reach tubes of every aircraft and the closest-approach checks (`ReachResult`). With
/// `options.certificate`, also the verifier's certificate of these tubes (`certificate`).
#[wasm_bindgen(unchecked_return_type = "ReachResult")]
pub fn reach(
    #[wasm_bindgen(unchecked_param_type = "Scenario | string")] scenario: JsValue,
    #[wasm_bindgen(unchecked_optional_param_type = "ReachOptions")] options: JsValue,
) -> Result<JsValue, JsValue> {
    reach_js(scenario, options).map_err(into_error)
}

/// `reach`'s and `solve`'s options as they come from JS.
#[derive(serde::Deserialize, Default)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
struct ComputeOptionsJs {
    #[serde(default)]
    certificate: bool,
    tubes: Option<bool>,
    #[serde(default)]
    draw: Vec<DrawingOptionsJs>,
}

fn compute_options(options: &JsValue) -> Result<ComputeOptionsJs, Error> {
    if options.is_undefined() || options.is_null() {
        return Ok(ComputeOptionsJs::default());
    }
    parse_json(&json_text(options, "the options are an object")?)
}

/// The projections of `tubes` for each of `draws` (`AircraftDrawing[][]` once in JS).
fn drawings_of(
    aircraft: &[PreparedAircraft],
    tubes: &[ReachTube],
    times: &[f64],
    draws: &[DrawingOptionsJs],
) -> Result<Vec<Vec<AircraftDrawing>>, Error> {
    let position = aircraft.first().map(|a| a.model.position_axes.as_slice());
    let draw_one = |d: &DrawingOptionsJs| -> Result<Vec<AircraftDrawing>, Error> {
        let options = DrawingOptions { axes: d.axes.resolve(position)?, points: d.points, stride: d.stride };
        draw_tubes(aircraft, tubes, times, &options)
    };
    draws.iter().enumerate().map(|(i, d)| draw_one(d).map_err(|e| e.at(&format!("draw[{i}]")))).collect()
}

fn drawing_lists_to_js(lists: Vec<Vec<AircraftDrawing>>) -> Result<JsValue, Error> {
    let list = Array::new();
    for drawings in lists {
        list.push(&drawings_to_js(drawings)?);
    }
    Ok(list.into())
}

/// What `reach` computes, before it is converted to JS values.
struct Reached {
    report: crate::report::ReachReport,
    tubes: Vec<ReachTube>,
    certificate: Option<Certificate>,
    drawings: Vec<Vec<AircraftDrawing>>,
}

fn reach_js(scenario: JsValue, options: JsValue) -> Result<JsValue, Error> {
    let options = compute_options(&options)?;
    let prepared = prepared_from(scenario)?;
    let arrays = options.tubes.unwrap_or(true);
    let mut shapes = Vec::new();
    let mut reached =
        on_pool(move |send| reached(&prepared, &options, arrays, send), shapes_to_js(&mut shapes))?;
    let with_tubes = if arrays { reached.tubes.as_slice() } else { &[] };
    let aircraft =
        tubes_to_js(std::mem::take(&mut reached.report.aircraft), with_tubes, &mut shapes.into_iter())?;
    let js = to_js(&reached.report)?;
    set(&js, "aircraft", &aircraft)?;
    if let Some(certificate) = &reached.certificate {
        set(&js, "certificate", &certificate_to_js(certificate)?)?;
    }
    if !reached.drawings.is_empty() {
        set(&js, "drawings", &drawing_lists_to_js(reached.drawings)?)?;
    }
    Ok(js)
}

/// `reach`'s computation; with `arrays`, every shape sent as full matrices as well.
fn reached(
    prepared: &PreparedScenario,
    options: &ComputeOptionsJs,
    arrays: bool,
    send: &dyn Fn(Vec<f64>),
) -> Result<Reached, Error> {
    // Every shape goes out as an array: formed as the tubes are computed, not from factors.
    let tubes = if arrays { compute_tubes_with_shapes } else { compute_tubes }(prepared, &prepared.aircraft)?;
    let report = report_of(prepared, &tubes, false)?;
    let certificate = match options.certificate {
        true => Some(certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[])?),
        false => None,
    };
    let drawings = drawings_of(&prepared.aircraft, &tubes, &report.times, &options.draw)?;
    if arrays {
        send_full_shapes(&tubes, send);
    }
    Ok(Reached { report, tubes, certificate, drawings })
}

/// The certificate of the scenario's original control sets (`Certificate`): the same as
/// `reach(scenario, { certificate: true }).certificate`, from the outer tubes only, which are
/// about half the work of `reach`'s. A page can run it in a second worker beside `reach`
/// without the certificate.
#[wasm_bindgen(js_name = "certify", unchecked_return_type = "Certificate")]
pub fn certify_scenario(
    #[wasm_bindgen(unchecked_param_type = "Scenario | string")] scenario: JsValue,
) -> Result<JsValue, JsValue> {
    certify_js(scenario).map_err(into_error)
}

fn certify_js(scenario: JsValue) -> Result<JsValue, Error> {
    let prepared = prepared_from(scenario)?;
    let certificate = on_pool(
        move |_| {
            let tubes = compute_outer_tubes(&prepared, &prepared.aircraft)?;
            certify(&prepared.aircraft, &tubes, prepared.scenario.separation, &[])
        },
        drop,
    )?;
    certificate_to_js(&certificate)
}

fn certificate_to_js(certificate: &Certificate) -> Result<JsValue, Error> {
    let value = to_js(certificate)?;
    certificate_arrays_to_js(&value, &certificate.pairs)?;
    Ok(value)
}

/// The whole synthesis pipeline (`SolveResult`). With `options.tubes`, the result also holds the
/// initial and final tubes (`tubes.initial`, `tubes.final`, in the layout of `reach`).
#[wasm_bindgen(unchecked_return_type = "SolveResult")]
pub fn solve(
    #[wasm_bindgen(unchecked_param_type = "Scenario | string")] scenario: JsValue,
    #[wasm_bindgen(unchecked_optional_param_type = "SolveOptions")] options: JsValue,
) -> Result<JsValue, JsValue> {
    solve_js(scenario, options).map_err(into_error)
}

/// What `solve` computes, before it is converted to JS values.
struct Solved {
    run: crate::solve::SolveRun,
    prepared: PreparedScenario,
    /// The sample times (`prepared.grid.times()`).
    times: Vec<f64>,
    initial_tubes: Vec<ReachTube>,
    /// The aircraft with their synthesised control sets and their full tubes, if Part II solved
    /// and the tubes or drawings are asked for.
    finals: Option<(Vec<PreparedAircraft>, Vec<ReachTube>)>,
    /// `[initial, final]` drawings, `final` empty without final tubes.
    drawings: [Vec<Vec<AircraftDrawing>>; 2],
}

fn solve_js(scenario: JsValue, options: JsValue) -> Result<JsValue, Error> {
    let options = compute_options(&options)?;
    let prepared = prepared_from(scenario)?;
    let with_tubes = options.tubes.unwrap_or(false);
    let drawn = !options.draw.is_empty();
    // With `tubes`, the initial tubes' shapes and then the final ones'.
    let mut shapes = Vec::new();
    let solved = on_pool(
        move |send| solved(prepared, &options, (with_tubes, drawn), send),
        shapes_to_js(&mut shapes),
    )?;
    let js = to_js(&solved.run.report)?;
    certificate_arrays_to_js(&get(&js, "initial")?, &solved.run.report.initial.pairs)?;
    if let Some(c) = &solved.run.report.final_certificate {
        certificate_arrays_to_js(&get(&js, "finalCertificate")?, &c.pairs)?;
    }
    let times = &solved.times;
    if with_tubes {
        let mut shapes = shapes.into_iter();
        let mut of = |aircraft: &[PreparedAircraft], tubes: &[ReachTube]| {
            let summaries = aircraft.iter().zip(tubes).map(|(a, t)| aircraft_summary(a, t, times)).collect();
            tubes_to_js(summaries, tubes, &mut shapes)
        };
        let tubes = Object::new();
        set(&tubes, "initial", &of(&solved.prepared.aircraft, &solved.initial_tubes)?)?;
        let finals_js = match &solved.finals {
            Some((aircraft, tubes)) => of(aircraft, tubes)?,
            None => JsValue::NULL,
        };
        set(&tubes, "final", &finals_js)?;
        set(&tubes, "times", &Float64Array::from(times.as_slice()).into())?;
        set(&js, "tubes", &tubes)?;
    }
    if drawn {
        let [initial, finals] = solved.drawings;
        let drawings = Object::new();
        set(&drawings, "initial", &drawing_lists_to_js(initial)?)?;
        let finals_js = match solved.finals {
            Some(_) => drawing_lists_to_js(finals)?,
            None => JsValue::NULL,
        };
        set(&drawings, "final", &finals_js)?;
        set(&js, "drawings", &drawings)?;
    }
    Ok(js)
}

/// `solve`'s computation; with `(tubes, drawn)`, the tubes it outputs (and their drawings) as
/// well, their shapes sent with `tubes`: the initial tubes', then the final ones'.
fn solved(
    prepared: PreparedScenario,
    options: &ComputeOptionsJs,
    (tubes, drawn): (bool, bool),
    send: &dyn Fn(Vec<f64>),
) -> Result<Solved, Error> {
    let shown = tubes || drawn;
    let mut run = solve_core(&prepared, if shown { InitialTubes::Full } else { InitialTubes::Outer })?;
    let initial_tubes = std::mem::take(&mut run.initial_tubes);
    // The rounds verify outer-only tubes; what is output gets its internal sets too.
    let finals = match (run.final_tubes.take(), shown) {
        (Some((aircraft, _outer)), true) => {
            let tubes = compute_tubes(&prepared, &aircraft)?;
            Some((aircraft, tubes))
        }
        _ => None,
    };
    if tubes {
        send_full_shapes(&initial_tubes, send);
        if let Some((_, final_tubes)) = &finals {
            send_full_shapes(final_tubes, send);
        }
    }
    let times = prepared.grid.times();
    let draw = |aircraft: &[PreparedAircraft], tubes: &[ReachTube]| {
        drawings_of(aircraft, tubes, &times, &options.draw)
    };
    let drawings = [
        draw(&prepared.aircraft, &initial_tubes)?,
        match &finals {
            Some((aircraft, tubes)) => draw(aircraft, tubes)?,
            None => Vec::new(),
        },
    ];
    Ok(Solved { run, prepared, times, initial_tubes, finals, drawings })
}

/// Test hook: traps on a thread of the threaded build's pool, as an engine bug there would end,
/// so tests can show that the call, and every one after it, ends with the error `internal`
/// instead of waiting for ever. Not part of the API.
#[cfg(target_feature = "atomics")]
#[doc(hidden)]
#[wasm_bindgen(js_name = "__trapOnPoolForTests")]
pub fn trap_on_pool_for_tests() -> Result<(), JsValue> {
    on_pool(
        |_| {
            trap_for_tests();
            Ok(())
        },
        drop,
    )
    .map_err(into_error)
}

/// Test hook: traps on the calling thread while it takes the first of two arrays a pool job
/// sends, as a failed allocation of a JS array would end the call, so tests can show that the
/// job does not wait for ever for that caller to take the second (which, after two such calls,
/// would leave no thread for the next call). Not part of the API.
#[cfg(target_feature = "atomics")]
#[doc(hidden)]
#[wasm_bindgen(js_name = "__trapWhileTakingForTests")]
pub fn trap_while_taking_for_tests() -> Result<(), JsValue> {
    let job = |send: &dyn Fn(Vec<f64>)| {
        send(vec![0.0]);
        send(vec![1.0]);
        Ok(())
    };
    on_pool(job, |_| trap_for_tests()).map_err(into_error)
}

/// Test hook: traps inside the module, so tests can show that the module stays usable after a
/// trap (issue 4: were a panic ever to reach JS). It ends as an aborting panic does (the package
/// is built with `panic = "abort"`): memory taken from the allocator, as a panic's message
/// would be, and never given back, then `unreachable`; no `panic!` in the library. Not part of
/// the API.
#[doc(hidden)]
#[wasm_bindgen(js_name = "__trapForTests")]
pub fn trap_for_tests() {
    std::mem::forget(std::hint::black_box(vec![0_u8; 64]));
    core::arch::wasm32::unreachable()
}

/// `project`'s options as they come from JS.
#[derive(serde::Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
struct DrawingOptionsJs {
    axes: AxesJs,
    #[serde(default = "default_points")]
    points: usize,
    #[serde(default = "default_stride")]
    stride: usize,
}

/// Axes to draw: explicit state coordinates, or the first aircraft's position axes, all of them
/// (`"position"`) or the first two (`"positionPlane"`); the names only where the model is known
/// (`reach` and `solve`).
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum AxesJs {
    List(Vec<usize>),
    Named(String),
}

impl AxesJs {
    fn resolve(&self, position_axes: Option<&[usize]>) -> Result<Vec<usize>, Error> {
        match (self, position_axes) {
            (AxesJs::List(axes), _) => Ok(axes.clone()),
            (AxesJs::Named(name), Some(position)) if name == "position" => Ok(position.to_vec()),
            (AxesJs::Named(name), Some(position)) if name == "positionPlane" => {
                Ok(position[..2.min(position.len())].to_vec())
            }
            (AxesJs::Named(name), _) => Err(Error::new(
                ErrorCode::InvalidField,
                format!(
                    "axes must be a list of state coordinates{}, not {name:?}",
                    if position_axes.is_some() { ", \"position\" or \"positionPlane\"" } else { "" }
                ),
            )
            .at("axes")),
        }
    }
}

fn default_points() -> usize {
    64
}

fn default_stride() -> usize {
    1
}

/// A number array of a tube: a `Float64Array` or a plain array.
fn numbers(tube: &JsValue, key: &str) -> Result<Vec<f64>, Error> {
    let value = get(tube, key)?;
    if let Some(typed) = value.dyn_ref::<Float64Array>() {
        return Ok(typed.to_vec());
    }
    serde_wasm_bindgen::from_value(value).map_err(|_| {
        Error::new(ErrorCode::InvalidField, "expected a Float64Array or an array of numbers").at(key)
    })
}

fn count(tube: &JsValue, key: &str) -> Result<usize, Error> {
    get(tube, key)?
        .as_f64()
        .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v <= u32::MAX as f64)
        .map(|v| v as usize)
        .ok_or_else(|| Error::new(ErrorCode::InvalidField, "expected a whole number").at(key))
}

/// Drawable projections of tubes (`reach(...).aircraft`, or `solve(..., { tubes: true }).tubes.final`)
/// onto 2 or 3 state coordinates (`AircraftDrawing[]`).
#[wasm_bindgen(unchecked_return_type = "AircraftDrawing[]")]
pub fn project(
    #[wasm_bindgen(unchecked_param_type = "AircraftTube[]")] tubes: JsValue,
    #[wasm_bindgen(unchecked_param_type = "DrawingOptions")] options: JsValue,
) -> Result<JsValue, JsValue> {
    project_js(tubes, options).map_err(into_error)
}

struct OwnedTube {
    name: String,
    state_dim: usize,
    direction_count: usize,
    arrays: [Vec<f64>; 3],
}

fn project_js(tubes: JsValue, options: JsValue) -> Result<JsValue, Error> {
    let text = json_text(&options, "the options are an object")?;
    let options: DrawingOptionsJs = parse_json(&text)?;
    if !Array::is_array(&tubes) {
        return Err(Error::new(ErrorCode::InvalidField, "tubes must be an array of aircraft tubes"));
    }
    let owned = Array::from(&tubes)
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let read = || -> Result<OwnedTube, Error> {
                Ok(OwnedTube {
                    name: get(&t, "name")?.as_string().unwrap_or_default(),
                    state_dim: count(&t, "stateDim")?,
                    direction_count: count(&t, "directionCount")?,
                    arrays: [numbers(&t, "centers")?, numbers(&t, "external")?, numbers(&t, "internal")?],
                })
            };
            read().map_err(|e| e.at(&format!("[{i}]")))
        })
        .collect::<Result<Vec<_>, Error>>()?;
    let views: Vec<TubeArrays<'_>> = owned
        .iter()
        .map(|t| TubeArrays {
            name: &t.name,
            state_dim: t.state_dim,
            direction_count: t.direction_count,
            centers: &t.arrays[0],
            external: &t.arrays[1],
            internal: &t.arrays[2],
            layout: ShapeLayout::Full,
        })
        .collect();
    let axes = options.axes.resolve(None)?;
    drawings_to_js(draw(&views, &DrawingOptions { axes, points: options.points, stride: options.stride })?)
}

/// Drawings as a JS array, their numbers as `Float64Array`s.
fn drawings_to_js(mut drawings: Vec<AircraftDrawing>) -> Result<JsValue, Error> {
    let bulk: Vec<[Vec<f64>; 3]> = drawings
        .iter_mut()
        .map(|d| [std::mem::take(&mut d.centers), std::mem::take(&mut d.outer), std::mem::take(&mut d.inner)])
        .collect();
    let js = to_js(&drawings)?;
    let list = Array::from(&js);
    for (i, arrays) in bulk.iter().enumerate() {
        let target = list.get(i as u32);
        for (key, values) in ["centers", "outer", "inner"].iter().zip(arrays) {
            set(&target, key, &Float64Array::from(values.as_slice()).into())?;
        }
    }
    Ok(js)
}

/// Starts the pool of the threaded build on `workers` web workers (or Node worker threads), each
/// of which has instantiated this module on the same shared memory and called
/// [`run_pool_thread`]; returns the threads work then uses (the pool's size). Called by the
/// package's threaded entry points, not by users.
#[cfg(target_feature = "atomics")]
#[wasm_bindgen(js_name = "__startThreadPool")]
pub fn start_thread_pool(workers: usize) -> usize {
    crate::reach::parallel::start_wasm_pool(workers)
}

/// Runs one of the pool's threads on the calling worker, for as long as the pool lives.
#[cfg(target_feature = "atomics")]
#[wasm_bindgen(js_name = "__runPoolThread")]
pub fn run_pool_thread() {
    crate::reach::parallel::run_wasm_pool_thread();
}

/// Records that the calling worker's pool thread stopped (it trapped): every call then ends
/// with the error `internal` instead of waiting for work that thread had taken. Called by the
/// package's pool workers, not by users.
#[cfg(target_feature = "atomics")]
#[wasm_bindgen(js_name = "__poolThreadStopped")]
pub fn pool_thread_stopped() {
    crate::reach::parallel::mark_pool_stopped();
}

/// The module's shared memory, for the pool's workers to instantiate the module on.
#[cfg(target_feature = "atomics")]
#[wasm_bindgen(js_name = "__sharedMemory")]
pub fn shared_memory() -> JsValue {
    wasm_bindgen::memory()
}
