
/** A matrix: a list of rows, or a diagonal. */
export type MatrixSpec = number[][] | { diagonal: number[] };

/** An ellipsoid `E(center, shape)`; `center` defaults to the model's trim. */
export interface SetSpec {
  center?: number[];
  shape: MatrixSpec;
}

/** The dynamics of one aircraft. */
export type ModelSpec =
  | { kind: "quadrotor"; mass?: number; jxx?: number; jyy?: number }
  | { kind: "fixedWing"; airspeed: number; heading: 1 | -1; start: [number, number] }
  | { kind: "linear"; a: MatrixSpec; b: MatrixSpec; stateNames?: string[]; positionAxes?: number[] };

/** One aircraft of a scenario. */
export interface AircraftSpec {
  name: string;
  model: ModelSpec;
  /** `E(x0, X0)` in world coordinates. */
  initialSet: SetSpec;
  /** `E(p, P)` in absolute input units. */
  controlSet: SetSpec;
  /** Optional disturbance `G v`, `v` in `set` (`G` defaults to the identity). */
  disturbance?: { matrix?: MatrixSpec; set: SetSpec };
}

/** Part I method (DESIGN.md §3). */
export type SynthesisMethod = "scaledInitialSet" | "matrixNorm" | "exactSupport";

/** Options of the synthesis. */
export interface SynthesisOptions {
  method?: SynthesisMethod;
  /** Weight of `log det Q` in Part I, > 0 (default 1). */
  k?: number;
  /** The aircraft that yields first (the paper's B); default the second. */
  yielding?: string;
  /** Closest time (s); default from the nominal centres. */
  tau?: number;
  /** Position-space direction from the yielding aircraft to the other. */
  lStar?: number[];
  /** Values of k for a Pareto sweep. */
  paretoK?: number[];
}

/** A scenario (the JSON Schema is `schema()`). */
export interface Scenario {
  name?: string;
  description?: string;
  /** End of the window (s), in (0, 600]. */
  horizon: number;
  /** Sample intervals; sets are reported at `samples + 1` times. */
  samples: number;
  /** Recursion steps per sample interval (default 1). */
  substeps?: number;
  /** Required distance (m). */
  separation: number;
  /** Default directions (`count`, default 30) or explicit `vectors`, given at the end of the window (`anchor: "end"`, default) or at its start. */
  directions?: { count?: number; vectors?: number[][]; anchor?: "start" | "end" };
  synthesis?: SynthesisOptions;
  aircraft: AircraftSpec[];
}

/** What a thrown engine error carries besides its `message`. */
export interface EngineError extends Error {
  code:
    | "malformed_json"
    | "invalid_field"
    | "dimension_mismatch"
    | "not_symmetric"
    | "not_positive_semidefinite"
    | "non_finite"
    | "out_of_range"
    | "limit_exceeded"
    | "numerical"
    /** The threaded build's pool stopped (an engine bug): load the module again. */
    | "internal"
    /** A file could not be read or written (the command line only). */
    | "io";
  /** The offending field, e.g. `aircraft[1].controlSet.shape`; empty if none. */
  path: string;
}

/** An ellipsoid as centre and shape rows. */
export interface SetReport {
  center: number[];
  shape: number[][];
}

/** The model a tube was computed with. */
export interface ModelReport {
  kind: "quadrotor" | "fixedWing" | "linear";
  a: number[][];
  b: number[][];
  g: number[][] | null;
  stateNames: string[];
  inputNames: string[];
  positionAxes: number[];
  trimState: number[];
  trimRate: number[];
  trimInput: number[];
}

/**
 * One aircraft's tube, world coordinates. With `n = stateDim`, `D = directionCount` and
 * `S = samples + 1`:
 * - `centers`: `[sample][state]`, length `S n`;
 * - `goodCurves`: `[direction][sample][state]`, length `D S n`;
 * - `external`, `internal`: `[direction][sample][n*n]` column-major shape matrices, length
 *   `D S n^2` (the centre of every ellipsoid is the sample's centre).
 */
export interface AircraftTube {
  name: string;
  model: ModelReport;
  initialSet: SetReport;
  controlSet: SetReport;
  disturbance: SetReport | null;
  stateDim: number;
  directionCount: number;
  centers: Float64Array;
  goodCurves: Float64Array;
  external: Float64Array;
  internal: Float64Array;
}

/** Closest approach of the nominal centres of a pair. */
export interface ClosestApproach {
  pair: [string, string];
  sample: number;
  time: number;
  centreDistance: number;
  direction: number[];
  separationMargin: number;
  outerSetsSeparated: boolean;
  innerDistanceUpperBound: number;
  separationViolated: boolean;
}

/** Options of `reach`. */
export interface ReachOptions {
  /** Also certify the tubes (the verifier of `solve`, on the tubes as they are). */
  certificate?: boolean;
  /** Include the shapes (default true). With `false`, every aircraft's `goodCurves`, `external`
   * and `internal` are empty: for callers that only draw, it saves copying them. */
  tubes?: boolean;
  /** Projections to draw, computed in the module (as `project` would on the tubes). */
  draw?: DrawingOptions[];
}

/** The result of `reach`. */
export interface ReachResult {
  engine: string;
  scenario: string | null;
  /** The `samples + 1` sample times (s). */
  times: number[];
  step: number;
  separation: number;
  layout: string;
  aircraft: AircraftTube[];
  closest: ClosestApproach[];
  /** Only with `{ certificate: true }`. */
  certificate?: Certificate;
  /** Only with `draw`: per entry of `draw`, the drawings of every aircraft. */
  drawings?: AircraftDrawing[][];
}

/** A solver status. */
export type SolveStatus =
  | "solved"
  | "almost_solved"
  | "infeasible"
  | "almost_infeasible"
  | "unbounded"
  | "max_iterations"
  | "numerical_issue"
  | "not_run";

/** One stage's outcome, normalised control coordinates. */
export interface StageOutcome {
  status: SolveStatus;
  iterations: number;
  objective: number;
  q: number[];
  /** `Q`, column-major `m x m`. */
  shapeRoot: number[];
  logDet: number;
  margin: number;
  rows: number;
}

/** The certificate of one pair; per-sample arrays have `samples + 1` entries (intervals one fewer). */
export interface PairCertificate {
  pair: [string, string];
  certified: boolean;
  minMargin: number;
  minMarginIndex: number;
  minMarginTime: number;
  minMarginAt: "sample" | "interval";
  failedSamples: number;
  failedIntervals: number;
  intervalOrders: [number, number];
  sampleMargins: Float64Array;
  intervalMargins: Float64Array;
  /** `[sample][position axis]`, unit, from the first aircraft towards the second. */
  directions: Float64Array;
}

/** A certificate of a set of tubes. */
export interface Certificate {
  certified: boolean;
  pairs: PairCertificate[];
}

/** The result of `solve`. */
export interface SolveResult {
  engine: string;
  scenario: string | null;
  method: SynthesisMethod;
  separation: number;
  /** `[yielding, other]`. */
  roles: [string, string];
  encounter: {
    yielding: number;
    other: number;
    sample: number;
    tau: number;
    lStar: number[];
    centreDistance: number;
    given: [boolean, boolean];
  };
  constraints: { sample: number; direction: number[]; allowance: number }[];
  initial: Certificate;
  attempts: {
    k: number;
    rounds: number;
    constraints: number;
    partOne: StageOutcome;
    partTwo: StageOutcome;
    certified: boolean | null;
    minMargin: number | null;
  }[];
  outcome: "certified" | "not_certified" | "part_one_failed" | "part_two_failed";
  certified: boolean;
  k: number;
  controlSets: { name: string; original: SetReport; synthesised: SetReport; logVolumeRatio: number }[];
  finalCertificate: Certificate | null;
  pareto: { k: number; partOne: StageOutcome; partTwo: StageOutcome }[];
  /** Only with `{ tubes: true }`: the tubes before and after the synthesis. */
  tubes?: { times: Float64Array; initial: AircraftTube[]; final: AircraftTube[] | null };
  /** Only with `draw`: per entry of `draw`, the drawings of the tubes before and after. */
  drawings?: { initial: AircraftDrawing[][]; final: AircraftDrawing[][] | null };
}

/** Options of `solve`. */
export interface SolveOptions {
  /** Include the initial and final tubes (large). */
  tubes?: boolean;
  /** Projections of the initial and final tubes to draw, computed in the module. */
  draw?: DrawingOptions[];
}

/** Options of `project`. */
export interface DrawingOptions {
  /** Two or three distinct state coordinates, e.g. `[0, 1]` for (x, y). In `reach` and `solve`
   * also `"position"` (the first aircraft's position axes) or `"positionPlane"` (their first two). */
  axes: number[] | "position" | "positionPlane";
  /** Boundary points of each 2-D outline (default 64). */
  points?: number;
  /** Draw every `stride`-th sample and the last (default 1). */
  stride?: number;
}

/**
 * Drawable sets of one aircraft in world coordinates, with `d = axes.length`:
 * - `centers`: `[sample][d]`;
 * - `outer`: 2-D, the outline of the outer set (intersection of the projected externals),
 *   `[sample][point][2]`; 3-D, the least-volume projected external, `[sample][9]` column-major;
 * - `inner`: the projected internal of largest area/volume, `[sample][d*d]` column-major.
 */
export interface AircraftDrawing {
  name: string;
  samples: number[];
  centers: Float64Array;
  outer: Float64Array;
  inner: Float64Array;
}
