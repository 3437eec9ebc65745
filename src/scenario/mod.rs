//! The scenario format: serde types of the JSON input, parsing with errors that name the field,
//! validation into models and reach problems, and the JSON Schema generated from the types.
//!
//! Conventions: field names are camelCase; every matrix is a list of rows, or
//! `{"diagonal": [...]}`; initial sets are in world coordinates and control sets in absolute
//! input units; a set's `center` defaults to the model's trim (`x*(0)`, `u*`).

mod build;
mod json_path;
mod parse;

pub use build::{prepare, PreparedAircraft, PreparedScenario};
pub use parse::{minified_json, parse_json, parse_scenario, schema_json, SCHEMA_MINIFIED};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A collision-avoidance scenario: aircraft, their sets, the separation and the time grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct Scenario {
    /// A short name, echoed in results.
    #[serde(default)]
    pub name: Option<String>,
    /// Free text for people.
    #[serde(default)]
    pub description: Option<String>,
    /// End of the time window (s), in `(0, 600]`.
    pub horizon: f64,
    /// Number of sample intervals; sets are reported at `samples + 1` times.
    pub samples: usize,
    /// Recursion steps per sample interval (default 1); more substeps, tighter sets.
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Required separation between any two aircraft (m), `>= 0`.
    pub separation: f64,
    /// Directions of the ellipsoidal approximations (default: 30, spread in state space).
    #[serde(default)]
    pub directions: DirectionSpec,
    /// Options of control-set synthesis (used by `solve`).
    #[serde(default)]
    pub synthesis: SynthesisOptions,
    /// The aircraft, at least one.
    pub aircraft: Vec<AircraftSpec>,
}

fn default_substeps() -> usize {
    1
}

/// Which directions to use: a number of default ones, or explicit vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct DirectionSpec {
    /// Number of deterministic, well-spread directions (default 30). Ignored when `vectors` is set.
    #[serde(default)]
    pub count: Option<usize>,
    /// Explicit directions (each of the state dimension, non-zero), used for every aircraft, at
    /// the time `anchor` says.
    #[serde(default)]
    pub vectors: Option<Vec<Vec<f64>>>,
    /// When the directions hold (default `end`).
    #[serde(default)]
    pub anchor: DirectionAnchor,
}

/// The time at which the directions `l` of the approximations are given; each approximation is
/// tight along its direction's good curve `l(t)` at every time, and exactly along `l` at the anchor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "camelCase")]
pub enum DirectionAnchor {
    /// At `t = 0`, as in the Ellipsoidal Toolbox. For stable models every good curve turns
    /// towards the fastest mode, so the outer sets grow loose in position over a long window.
    Start,
    /// At the end of the window: the initial directions are `l0 = e^{A' T} l`. Good curves then
    /// keep their position components, and the outer sets stay tight in position throughout.
    #[default]
    End,
}

/// The synthesis method of Part I (DESIGN.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "camelCase")]
pub enum SynthesisMethod {
    /// `Q = r M^{1/2}`: the paper's method (i).
    ScaledInitialSet,
    /// `int |Q g| <= |Q|_2 int |g|`: the paper's method (ii).
    MatrixNorm,
    /// Per-step second-order-cone bound of the exact support (ours).
    #[default]
    ExactSupport,
}

/// Options of control-set synthesis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct SynthesisOptions {
    /// Part I method.
    #[serde(default)]
    pub method: SynthesisMethod,
    /// Scalarisation weight `k` of `log det Q` (default 1), `> 0`.
    #[serde(default = "default_k")]
    pub k: f64,
    /// Name of the aircraft that yields first (the paper's B); default: the second aircraft.
    #[serde(default)]
    pub yielding: Option<String>,
    /// Closest time `tau` (s); default: from the nominal centre trajectories.
    #[serde(default)]
    pub tau: Option<f64>,
    /// Separating direction `l*` in position space, pointing from the yielding aircraft towards
    /// the other; default: from the nominal centres at `tau`.
    #[serde(default)]
    pub l_star: Option<Vec<f64>>,
    /// Values of `k` for a Pareto sweep (Part I and Part II at each, no certificate); empty for
    /// none. At most `MAX_PARETO_POINTS`.
    #[serde(default, rename = "paretoK")]
    pub pareto_k: Vec<f64>,
}

fn default_k() -> f64 {
    1.0
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        SynthesisOptions {
            method: SynthesisMethod::default(),
            k: 1.0,
            yielding: None,
            tau: None,
            l_star: None,
            pareto_k: Vec::new(),
        }
    }
}

/// One aircraft: its model and sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct AircraftSpec {
    /// Name, unique in the scenario (e.g. `"A"`).
    pub name: String,
    /// Dynamics.
    pub model: ModelSpec,
    /// Initial set `E(x0, X0)` in world coordinates; `center` is the nominal start state.
    pub initial_set: SetSpec,
    /// Control set `E(p, P)` in absolute input units.
    pub control_set: SetSpec,
    /// Optional bounded disturbance `G v`, `v` in `set`.
    #[serde(default)]
    pub disturbance: Option<DisturbanceSpec>,
}

/// The dynamics of an aircraft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "camelCase", deny_unknown_fields)]
pub enum ModelSpec {
    /// Quadrotor linearised about hover (10 states, inputs `F, u1, u2`).
    #[serde(rename_all = "camelCase")]
    Quadrotor {
        /// Mass (kg), default 0.5.
        #[serde(default)]
        mass: Option<f64>,
        /// Roll inertia (kg m^2), default 3.65e-3.
        #[serde(default)]
        jxx: Option<f64>,
        /// Pitch inertia (kg m^2), default 3.68e-3.
        #[serde(default)]
        jyy: Option<f64>,
    },
    /// Aerosonde longitudinal dynamics linearised about level cruise (6 states, inputs
    /// `delta_e, delta_t`).
    #[serde(rename_all = "camelCase")]
    FixedWing {
        /// Cruise airspeed (m/s).
        airspeed: f64,
        /// Flight direction along world x: `1` (towards +x) or `-1`.
        heading: f64,
        /// Start of the steady trajectory `(x, z)` (m), z up.
        start: [f64; 2],
    },
    /// A custom linear model `x' = A x + B u`.
    #[serde(rename_all = "camelCase")]
    Linear {
        /// `A`, `n x n`.
        a: MatrixSpec,
        /// `B`, `n x m`.
        b: MatrixSpec,
        /// Names of the states (default `x1..xn`).
        #[serde(default)]
        state_names: Option<Vec<String>>,
        /// Indices of the position coordinates (default: the first `min(n, 3)`).
        #[serde(default)]
        position_axes: Option<Vec<usize>>,
    },
}

/// An ellipsoid `E(center, shape)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct SetSpec {
    /// Centre; defaults to the model's trim (`x*(0)` for initial sets, `u*` for control sets).
    #[serde(default)]
    pub center: Option<Vec<f64>>,
    /// Shape matrix, symmetric positive semidefinite (singular allowed).
    pub shape: MatrixSpec,
}

/// A disturbance `G v` with `v` in `set`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// `G`, `n x q` (default: the identity, a disturbance on every state).
    #[serde(default)]
    pub matrix: Option<MatrixSpec>,
    /// The set of `v`; its centre defaults to zero.
    pub set: SetSpec,
}

/// A matrix: a list of rows, or a diagonal.
// Read by `parse::MatrixVisitor`, not serde's untagged enum, which buffers the value and so
// reports its errors without their place.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(untagged, deny_unknown_fields)]
pub enum MatrixSpec {
    /// Rows of equal length.
    Rows(Vec<Vec<f64>>),
    /// A diagonal matrix.
    Diagonal {
        /// The diagonal entries.
        diagonal: Vec<f64>,
    },
}
