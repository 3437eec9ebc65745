//! Resource limits, checked before any work so that one scenario cannot freeze a caller (a
//! browser tab, a ground station). Each is documented in the README; exceeding one is the error
//! `limit_exceeded` naming the field.

/// Largest state dimension `n`.
pub const MAX_STATE_DIM: usize = 64;
/// Largest number of inputs (controls or disturbances) of one aircraft.
pub const MAX_INPUT_DIM: usize = 64;
/// Largest number of control inputs of an aircraft whose control set `solve` designs (Part I
/// and II; `reach` and `certify` take up to [`MAX_INPUT_DIM`]). A stage's `log det` cone is a
/// `2m x 2m` PSD block, which the interior-point steps factor densely: about `m^6` work per
/// iteration. Natively one trivial `solve` took 0.46 s at 16 inputs, 6.5 s at 24, 66 s at 32,
/// and at 64 ran over 5 minutes in 3 GB (2026-12-24).
pub const MAX_SYNTHESIS_INPUTS: usize = 16;
/// Largest number of aircraft in one scenario.
pub const MAX_AIRCRAFT: usize = 16;
/// Largest number of directions per aircraft.
pub const MAX_DIRECTIONS: usize = 512;
/// Largest number of sample intervals on the time grid.
pub const MAX_SAMPLES: usize = 5_000;
/// Largest number of substeps per sample interval.
pub const MAX_SUBSTEPS: usize = 64;
/// Longest horizon (s).
pub const MAX_HORIZON: f64 = 600.0;
/// Largest absolute entry of a model matrix (`A`, `B`, `G`); larger values are not a UAV model
/// and would make the discretisation meaningless.
pub const MAX_MATRIX_ENTRY: f64 = 1e9;
/// Largest work estimate `aircraft * directions * samples * substeps * n^3` (flops, roughly):
/// about ten seconds natively.
pub const MAX_WORK: f64 = 2e10;
/// Largest number of `f64`s the tubes of a scenario store, summed over aircraft: per aircraft
/// `directions * (samples + 1) * (n (n + 1) / 2 + n^2 + n)` (external shapes, internal factors,
/// good curves); 800 MB. Within [`MAX_WORK`] a scenario could otherwise ask for tens of
/// gigabytes (every aircraft at the direction and sample limits), more than a browser tab or a
/// wasm32 module (4 GiB) can hold. The package's `reach` needs at most two thirds as much again
/// while it hands the shapes to JS: one aircraft's shapes of one kind at a time, unpacked to
/// full `n x n` matrices in wasm memory.
pub const MAX_STORED_NUMBERS: f64 = 1e8;
/// Most numbers a drawing's outlines may hold, `samples drawn * points * axes` summed over the
/// aircraft (CLI `draw`, and `draw` in the package's options): 32 MB of `f64`. The quadrotor
/// pair at 1,000 samples and 5,000 points (2e7 numbers) took 1.4 GB natively and wrote 388 MB
/// of JSON; the page draws about 1e5.
pub const MAX_DRAWN_NUMBERS: f64 = 4e6;
/// Largest scenario text accepted (bytes).
pub const MAX_INPUT_BYTES: usize = 4 << 20;
/// Most values of `k` in one Pareto sweep (`synthesis.paretoK`).
pub const MAX_PARETO_POINTS: usize = 64;
