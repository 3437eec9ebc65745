//! Fixed-wing aircraft: the nonlinear longitudinal model of the Aerosonde UAV, trimmed for
//! level cruise and linearised numerically about it (paper §4, "Fix-wing Dynamics Model", and
//! §2, last part: a model linearised about a steady trajectory `x*(t)`).
//!
//! States `(x, z, u, w, q, theta)`: world position along the flight line and altitude (z up),
//! body-frame velocities, pitch rate and pitch angle. Inputs `(delta_e, delta_t)`: elevator (rad)
//! and throttle (0..1). There is no wind, so the airspeed is `Va = sqrt(u^2 + w^2)` and the angle
//! of attack is `alpha = atan2(w, u)`.
//!
//! The force and moment model is that of Beard & McLain, *Small Unmanned Aircraft: Theory and
//! Practice* (Princeton, 2012, first edition), chapter 4, as in the book's companion code
//! `forces_moments.m`: a linear lift curve blended by the sigmoid `sigma` into flat-plate lift
//! past stall, a quadratic (polar) drag, the body-axis coefficients `C_X`, `C_Z` and their `q` and
//! `delta_e` derivatives, and the propeller model `1/2 rho S_prop C_prop ((k_motor delta_t)^2 -
//! Va^2)`. The position rows are those of the paper's `A` matrix: `z' = u sin(theta) - w
//! cos(theta)` and `x' = heading (u cos(theta) + w sin(theta))`, with `heading = +1` or `-1`
//! because the paper's two aircraft fly towards each other along the x axis.
//!
//! Parameters ([`AerosondeParams::default`]) are the Aerosonde values of the book's Appendix E
//! (first edition), as transcribed in the companion code (for example
//! `shalabymhd/uav-simulator/aerosonde.m` and
//! `b4sgren/MAV_Autopilot/parameters/aerosonde_parameters.py`). Gravity, 9.81 m/s^2
//! ([`GRAVITY`]), is our choice, shared with the quadrotor.
//!
//! The trim is found by damped Newton with a finite-difference Jacobian and the linearisation by
//! Richardson-extrapolated central differences, so that the model stays the single source of
//! truth: no hand-derived stability derivatives to drift out of step with it.

use nalgebra::{Matrix3, Vector3};

use super::math;
use super::quadrotor::GRAVITY;
use super::LinearizedModel;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::{Mat, Vector};

/// Physical and aerodynamic parameters of the longitudinal model (SI units, angles in rad).
///
/// The defaults are the Aerosonde of Beard & McLain (2012), Appendix E.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AerosondeParams {
    /// Mass `m` (kg). Appendix E: 13.5.
    pub mass: f64,
    /// Pitch moment of inertia `Jy` (kg m^2). Appendix E: 1.135.
    pub jy: f64,
    /// Wing area `S` (m^2). Appendix E: 0.55.
    pub s: f64,
    /// Wing span `b` (m), used only through the aspect ratio `b^2 / S`. Appendix E: 2.8956.
    pub b: f64,
    /// Mean aerodynamic chord `c` (m). Appendix E: 0.18994.
    pub c: f64,
    /// Propeller disc area `S_prop` (m^2). Appendix E: 0.2027.
    pub s_prop: f64,
    /// Air density `rho` (kg/m^3). Appendix E: 1.2682.
    pub rho: f64,
    /// Motor constant `k_motor` (m/s per unit throttle). Appendix E: 80.
    pub k_motor: f64,
    /// Oswald efficiency factor `e`. Appendix E: 0.9.
    pub e: f64,
    /// Lift coefficient at zero angle of attack `C_L0`. Appendix E: 0.28.
    pub c_l0: f64,
    /// Lift-curve slope `C_L_alpha` (1/rad). Appendix E: 3.45.
    pub c_l_alpha: f64,
    /// Lift due to pitch rate `C_L_q`. Appendix E: 0.
    pub c_l_q: f64,
    /// Lift due to elevator `C_L_delta_e` (1/rad). Appendix E: -0.36.
    pub c_l_delta_e: f64,
    /// Parasitic drag coefficient `C_D_p`. Appendix E: 0.0437.
    pub c_d_p: f64,
    /// Drag due to pitch rate `C_D_q`. Appendix E: 0.
    pub c_d_q: f64,
    /// Drag due to elevator `C_D_delta_e` (1/rad). Appendix E: 0.
    pub c_d_delta_e: f64,
    /// Pitching moment at zero angle of attack `C_m0`. Appendix E: -0.02338.
    pub c_m0: f64,
    /// Pitching-moment slope `C_m_alpha` (1/rad). Appendix E: -0.38.
    pub c_m_alpha: f64,
    /// Pitch damping `C_m_q`. Appendix E: -3.6.
    pub c_m_q: f64,
    /// Elevator effectiveness `C_m_delta_e` (1/rad). Appendix E: -0.5.
    pub c_m_delta_e: f64,
    /// Propeller coefficient `C_prop`. Appendix E: 1.0.
    pub c_prop: f64,
    /// Steepness `M` of the stall blending sigmoid. Appendix E: 50.
    pub stall_steepness: f64,
    /// Stall angle of attack `alpha0` (rad), centre of the blending sigmoid. Appendix E: 0.4712.
    pub alpha0: f64,
    /// Gravity `g` (m/s^2): our choice, [`GRAVITY`].
    pub gravity: f64,
}

impl Default for AerosondeParams {
    fn default() -> Self {
        AerosondeParams {
            mass: 13.5,
            jy: 1.135,
            s: 0.55,
            b: 2.8956,
            c: 0.18994,
            s_prop: 0.2027,
            rho: 1.2682,
            k_motor: 80.0,
            e: 0.9,
            c_l0: 0.28,
            c_l_alpha: 3.45,
            c_l_q: 0.0,
            c_l_delta_e: -0.36,
            c_d_p: 0.0437,
            c_d_q: 0.0,
            c_d_delta_e: 0.0,
            c_m0: -0.02338,
            c_m_alpha: -0.38,
            c_m_q: -3.6,
            c_m_delta_e: -0.5,
            c_prop: 1.0,
            stall_steepness: 50.0,
            alpha0: 0.4712,
            gravity: GRAVITY,
        }
    }
}

/// Names of the six states.
pub const STATE_NAMES: [&str; 6] = ["x", "z", "u", "w", "q", "theta"];
/// Names of the two inputs.
pub const INPUT_NAMES: [&str; 2] = ["delta_e", "delta_t"];

/// Iteration cap of the trim Newton solver; it converges in well under 20 from its start.
const TRIM_MAX_ITER: usize = 100;
/// Largest accepted trim residual, as scaled by `trim_residual`.
const TRIM_TOL: f64 = 1e-9;
/// Residual at which Newton stops early: near machine precision, well inside `TRIM_TOL`.
const TRIM_STOP: f64 = 1e-14;
/// Relative step of the Richardson-extrapolated linearisation: large enough that rounding
/// (~eps / h) stays near 1e-12 and small enough that the O(h^4) truncation does too.
const LINEARISATION_STEP: f64 = 1e-3;

/// Logistic function `1 / (1 + exp(-t))`, written so that no branch overflows.
fn logistic(t: f64) -> f64 {
    if t >= 0.0 {
        1.0 / (1.0 + math::exp(-t))
    } else {
        let e = math::exp(t);
        e / (1.0 + e)
    }
}

/// The stall blending function `sigma(alpha)` of Beard & McLain (4.10).
///
/// The book's form `(1 + e1 + e2) / ((1 + e1)(1 + e2))`, with `e1 = exp(-M(a - a0))` and
/// `e2 = exp(M(a + a0))`, is `inf / inf` far from the linear range. Algebraically it equals
/// `1 - s1 s2` with `s1 = e1/(1+e1)`, `s2 = e2/(1+e2)`, which we evaluate as
/// `(1 - s1) + s1 (1 - s2)` so that the small values inside the linear range keep their digits.
fn stall_blend(p: &AerosondeParams, alpha: f64) -> f64 {
    let m = p.stall_steepness;
    let one_minus_s1 = logistic(m * (alpha - p.alpha0));
    let s1 = logistic(-m * (alpha - p.alpha0));
    let one_minus_s2 = logistic(-m * (alpha + p.alpha0));
    one_minus_s1 + s1 * one_minus_s2
}

/// The nonlinear longitudinal dynamics `f(x, u)` for state `(x, z, u, w, q, theta)` and input
/// `(delta_e, delta_t)`; `heading` (`+1` or `-1`) is the direction of flight along the world x
/// axis.
///
/// The pitch-rate terms are written as `Va * c q / 2` rather than `Va^2 * c q / (2 Va)`, so the
/// function stays finite (pure gravity and propeller) at zero airspeed.
pub fn longitudinal_derivative(p: &AerosondeParams, heading: f64, x: &[f64; 6], u: &[f64; 2]) -> [f64; 6] {
    derivative_with_prop(p, heading, x, u[0], (p.k_motor * u[1]).powi(2))
}

/// [`longitudinal_derivative`] with the propeller exit-speed square `(k_motor delta_t)^2` given
/// directly: the trim solves for it, since the forces are linear in it.
fn derivative_with_prop(
    p: &AerosondeParams,
    heading: f64,
    x: &[f64; 6],
    delta_e: f64,
    prop_speed2: f64,
) -> [f64; 6] {
    let [_, _, vu, vw, q, theta] = *x;
    let va2 = vu * vu + vw * vw;
    let va = va2.sqrt();
    let alpha = math::atan2(vw, vu);
    let (sa, ca) = (math::sin(alpha), math::cos(alpha));
    let (st, ct) = (math::sin(theta), math::cos(theta));

    let sigma = stall_blend(p, alpha);
    let linear_lift = p.c_l0 + p.c_l_alpha * alpha;
    let flat_plate = 2.0 * alpha.signum() * sa * sa * ca;
    let c_l = (1.0 - sigma) * linear_lift + sigma * flat_plate;
    let aspect_ratio = p.b * p.b / p.s;
    let c_d = p.c_d_p + linear_lift * linear_lift / (std::f64::consts::PI * p.e * aspect_ratio);

    let c_x = -c_d * ca + c_l * sa;
    let c_x_q = -p.c_d_q * ca + p.c_l_q * sa;
    let c_x_de = -p.c_d_delta_e * ca + p.c_l_delta_e * sa;
    let c_z = -c_d * sa - c_l * ca;
    let c_z_q = -p.c_d_q * sa - p.c_l_q * ca;
    let c_z_de = -p.c_d_delta_e * sa - p.c_l_delta_e * ca;

    let half_rho_s = 0.5 * p.rho * p.s;
    let rate_term = va * p.c * q / 2.0; // Va^2 * (c q / (2 Va))
    let weight = p.mass * p.gravity;
    let prop = 0.5 * p.rho * p.s_prop * p.c_prop * (prop_speed2 - va2);

    let fx = -weight * st + half_rho_s * (va2 * c_x + c_x_q * rate_term + va2 * c_x_de * delta_e) + prop;
    let fz = weight * ct + half_rho_s * (va2 * c_z + c_z_q * rate_term + va2 * c_z_de * delta_e);
    let my = half_rho_s
        * p.c
        * (va2 * (p.c_m0 + p.c_m_alpha * alpha + p.c_m_delta_e * delta_e) + p.c_m_q * rate_term);

    [
        heading * (vu * ct + vw * st),
        vu * st - vw * ct,
        -q * vw + fx / p.mass,
        q * vu + fz / p.mass,
        my / p.jy,
        q,
    ]
}

/// A level-flight trim: `gamma = 0`, `theta = alpha`, `q = 0`, constant airspeed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Pitch angle (rad); equal to `alpha` in level flight.
    pub theta: f64,
    /// Elevator deflection (rad).
    pub delta_e: f64,
    /// Throttle, in `[0, 1]`.
    pub delta_t: f64,
    /// Body-axis forward velocity `Va cos(alpha)` (m/s).
    pub u: f64,
    /// Body-axis downward velocity `Va sin(alpha)` (m/s).
    pub w: f64,
}

/// The level-flight state `(0, 0, Va cos(alpha), Va sin(alpha), 0, alpha)`.
fn level_state(airspeed: f64, alpha: f64) -> [f64; 6] {
    [0.0, 0.0, airspeed * math::cos(alpha), airspeed * math::sin(alpha), 0.0, alpha]
}

/// Trim residual for unknowns `(alpha, delta_e, s)`, `s = delta_t^2`: `(u', w', q' Jy / (m c))`
/// (all specific forces; the moment taken at one chord), divided by the larger of `g` and the
/// aerodynamic scale `1/2 rho Va^2 S / m`, so that one tolerance suits every airspeed.
///
/// Solving for `delta_t^2` rather than `delta_t` makes the residual linear in it (thrust is
/// quadratic in throttle), so Newton cannot wander to the mirror solution `-delta_t`, and a
/// speed that needs negative thrust shows up as a clear `s < 0`.
fn trim_residual(p: &AerosondeParams, airspeed: f64, v: &Vector3<f64>) -> Vector3<f64> {
    let x = level_state(airspeed, v[0]);
    let f = derivative_with_prop(p, 1.0, &x, v[1], p.k_motor * p.k_motor * v[2]);
    let scale = p.gravity.max(0.5 * p.rho * airspeed * airspeed * p.s / p.mass);
    Vector3::new(f[2], f[3], f[4] * p.jy / (p.mass * p.c)) / scale
}

/// Central-difference Jacobian of the trim residual (3x3: cheap, and accurate enough for Newton).
fn trim_jacobian(p: &AerosondeParams, airspeed: f64, v: &Vector3<f64>) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for k in 0..3 {
        let h = 1e-6 * v[k].abs().max(0.1);
        let mut plus = *v;
        let mut minus = *v;
        plus[k] += h;
        minus[k] -= h;
        let col = (trim_residual(p, airspeed, &plus) - trim_residual(p, airspeed, &minus)) / (2.0 * h);
        j.set_column(k, &col);
    }
    j
}

fn max_abs3(v: &Vector3<f64>) -> f64 {
    v.iter().fold(0.0_f64, |acc, x| acc.max(x.abs()))
}

/// Checks that every parameter the model divides by or scales with is finite and positive.
fn validate_params(p: &AerosondeParams) -> Result<()> {
    let positive = [
        ("mass", p.mass),
        ("jy", p.jy),
        ("s", p.s),
        ("b", p.b),
        ("c", p.c),
        ("rho", p.rho),
        ("e", p.e),
        ("gravity", p.gravity),
    ];
    for (name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(
                Error::new(ErrorCode::OutOfRange, format!("{name} must be positive, got {value}")).at(name)
            );
        }
    }
    Ok(())
}

/// Level-flight trim at the given airspeed (m/s).
///
/// Solves `u' = w' = q' = 0` with `theta = alpha`, `q = 0` by damped Newton from the
/// small-angle estimate (lift = weight, moment = 0, thrust = drag). Fails with `out_of_range`
/// (path `airspeed`) for a non-finite or non-positive airspeed, or when the trim needs a throttle
/// outside `[0, 1]` or an angle of attack at or past stall (`|alpha| >= alpha0`); with
/// `numerical` (path `airspeed`) when Newton does not converge, which in practice means the speed
/// is far below stall.
pub fn level_trim(p: &AerosondeParams, airspeed: f64) -> Result<Trim> {
    if !(airspeed.is_finite() && airspeed > 0.0) {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("airspeed must be finite and positive, got {airspeed} m/s"),
        )
        .at("airspeed"));
    }
    validate_params(p)?;

    // Start: linear lift carries the weight, the moment balances, thrust equals parasitic drag.
    let dyn_pressure_s = 0.5 * p.rho * airspeed * airspeed * p.s;
    let c_l_needed = p.mass * p.gravity / dyn_pressure_s;
    let alpha_start = ((c_l_needed - p.c_l0) / p.c_l_alpha).clamp(-0.3, 0.3);
    let delta_e_start =
        if p.c_m_delta_e != 0.0 { -(p.c_m0 + p.c_m_alpha * alpha_start) / p.c_m_delta_e } else { 0.0 };
    let thrust_start = dyn_pressure_s * p.c_d_p;
    let prop_gain = 0.5 * p.rho * p.s_prop * p.c_prop * p.k_motor * p.k_motor;
    let s_start = if prop_gain > 0.0 {
        (thrust_start + 0.5 * p.rho * p.s_prop * p.c_prop * airspeed * airspeed) / prop_gain
    } else {
        0.0
    };

    let mut v = Vector3::new(alpha_start, delta_e_start, s_start);
    let mut r = trim_residual(p, airspeed, &v);
    let mut res = max_abs3(&r);
    for _ in 0..TRIM_MAX_ITER {
        if !res.is_finite() || res < TRIM_STOP {
            break;
        }
        let j = trim_jacobian(p, airspeed, &v);
        let Some(step) = j.lu().solve(&(-r)) else {
            break;
        };
        // Backtrack so that a far start (near stall the lift curve bends over) cannot diverge.
        let mut lambda = 1.0;
        let mut accepted = false;
        while lambda > 1e-6 {
            let mut cand = v + step * lambda;
            // Keep alpha where atan2(w, u) returns it unchanged.
            cand[0] = cand[0].clamp(-1.5, 1.5);
            let r_cand = trim_residual(p, airspeed, &cand);
            let res_cand = max_abs3(&r_cand);
            if res_cand.is_finite() && res_cand < (1.0 - 1e-4 * lambda) * res {
                v = cand;
                r = r_cand;
                res = res_cand;
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            break;
        }
    }

    if !(res.is_finite() && res < TRIM_TOL) {
        // Newton stalls at the top of the lift curve when no angle of attack carries the weight.
        let hint = if v[0] > 0.5 * p.alpha0 { " (the speed is probably below stall)" } else { "" };
        return Err(Error::new(
            ErrorCode::Numerical,
            format!(
                "no level trim at {airspeed} m/s: Newton stalled with scaled residual {res:.2e} \
                 near alpha = {:.3} rad{hint}",
                v[0]
            ),
        )
        .at("airspeed"));
    }
    let (alpha, delta_e, s) = (v[0], v[1], v[2]);
    if s < 0.0 {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("no level trim at {airspeed} m/s: it would need negative thrust"),
        )
        .at("airspeed"));
    }
    let delta_t = s.sqrt();
    if delta_t > 1.0 {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("no level trim at {airspeed} m/s: throttle would be {delta_t:.3}"),
        )
        .at("airspeed"));
    }
    if alpha.abs() >= p.alpha0 {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!(
                "no level trim at {airspeed} m/s: angle of attack would be {alpha:.3} rad, at or \
                 past stall ({:.3} rad)",
                p.alpha0
            ),
        )
        .at("airspeed"));
    }
    Ok(Trim {
        alpha,
        theta: alpha,
        delta_e,
        delta_t,
        u: airspeed * math::cos(alpha),
        w: airspeed * math::sin(alpha),
    })
}

/// Jacobians `(A, B)` of `f` at `(x, u)` by central differences with relative step `rel_step`,
/// Richardson-extrapolated (`(4 D(h/2) - D(h)) / 3`, error O(h^4)) when `richardson` is set.
///
/// Each variable's step is scaled by its magnitude or, near zero, by a typical size (airspeed for
/// velocities, 0.1 for angles, rates and inputs), so one `rel_step` suits them all.
fn jacobians(
    p: &AerosondeParams,
    heading: f64,
    x: &[f64; 6],
    u: &[f64; 2],
    rel_step: f64,
    richardson: bool,
) -> (Mat, Mat) {
    let va = (x[2] * x[2] + x[3] * x[3]).sqrt().max(1.0);
    let state_scale = [1.0, 1.0, va, va, 0.1, 0.1];
    let input_scale = [0.1, 0.1];
    // z = (x, u) stacked, so states and inputs share one differencing routine.
    let mut z = [0.0; 8];
    z[..6].copy_from_slice(x);
    z[6..].copy_from_slice(u);
    let eval = |z: &[f64; 8]| {
        let xs = [z[0], z[1], z[2], z[3], z[4], z[5]];
        longitudinal_derivative(p, heading, &xs, &[z[6], z[7]])
    };
    let central = |k: usize, h: f64| {
        let mut plus = z;
        let mut minus = z;
        plus[k] += h;
        minus[k] -= h;
        let (fp, fm) = (eval(&plus), eval(&minus));
        let mut d = [0.0; 6];
        for i in 0..6 {
            d[i] = (fp[i] - fm[i]) / (2.0 * h);
        }
        d
    };
    let mut a = Mat::zeros(6, 6);
    let mut b = Mat::zeros(6, 2);
    for k in 0..8 {
        let typical = if k < 6 { state_scale[k] } else { input_scale[k - 6] };
        let h = rel_step * z[k].abs().max(typical);
        let d_h = central(k, h);
        let d = if richardson {
            let d_half = central(k, h / 2.0);
            let mut d = [0.0; 6];
            for i in 0..6 {
                d[i] = (4.0 * d_half[i] - d_h[i]) / 3.0;
            }
            d
        } else {
            d_h
        };
        for i in 0..6 {
            if k < 6 {
                a[(i, k)] = d[i];
            } else {
                b[(i, k - 6)] = d[i];
            }
        }
    }
    (a, b)
}

/// The Aerosonde linearised about level cruise at `airspeed` (m/s), flying along `+x`
/// (`heading = 1`) or `-x` (`heading = -1`) from `(start_x, start_z)` (altitude up).
///
/// The steady trajectory moves at ground speed `heading * airspeed` along x (no wind, level
/// flight). Fails with `out_of_range` (path `heading`) unless `heading` is exactly `+1` or `-1`,
/// with `non_finite` for a non-finite start, and as [`level_trim`] when there is no trim.
pub fn cruise_model(
    p: &AerosondeParams,
    airspeed: f64,
    heading: f64,
    start_x: f64,
    start_z: f64,
) -> Result<LinearizedModel> {
    if heading != 1.0 && heading != -1.0 {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("heading must be +1 or -1 (direction along the x axis), got {heading}"),
        )
        .at("heading"));
    }
    for (name, value) in [("start_x", start_x), ("start_z", start_z)] {
        if !value.is_finite() {
            return Err(
                Error::new(ErrorCode::NonFinite, format!("{name} must be finite, got {value}")).at(name)
            );
        }
    }
    let trim = level_trim(p, airspeed)?;
    let x_trim = [start_x, start_z, trim.u, trim.w, 0.0, trim.theta];
    let u_trim = [trim.delta_e, trim.delta_t];
    let (a, b) = jacobians(p, heading, &x_trim, &u_trim, LINEARISATION_STEP, true);
    let mut trim_rate = Vector::zeros(6);
    trim_rate[0] = heading * airspeed;
    Ok(LinearizedModel {
        a,
        b,
        g: None,
        trim_state: Vector::from_row_slice(&x_trim),
        trim_rate,
        trim_input: Vector::from_row_slice(&u_trim),
        state_names: STATE_NAMES.iter().map(|s| s.to_string()).collect(),
        input_names: INPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        position_axes: vec![0, 1],
    })
}

#[cfg(test)]
// A failed unwrap is the clearest test failure; the lint guards the engine, not its tests.
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn trim_point(t: &Trim) -> ([f64; 6], [f64; 2]) {
        ([0.0, 0.0, t.u, t.w, 0.0, t.theta], [t.delta_e, t.delta_t])
    }

    #[test]
    fn sigma_is_finite_and_matches_the_book_form_where_that_is_finite() {
        let p = AerosondeParams::default();
        for i in -300..=300 {
            let a = f64::from(i) * 0.01;
            let s = stall_blend(&p, a);
            assert!(s.is_finite() && (0.0..=1.0 + 1e-15).contains(&s), "sigma({a}) = {s}");
            let m = p.stall_steepness;
            let e1 = (-m * (a - p.alpha0)).exp();
            let e2 = (m * (a + p.alpha0)).exp();
            let book = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2));
            if book.is_finite() {
                assert!((s - book).abs() < 1e-12, "sigma({a}): {s} vs {book}");
            }
        }
        assert!(stall_blend(&p, 0.0) < 1e-9);
        assert!((stall_blend(&p, p.alpha0) - 0.5).abs() < 1e-9);
        assert!(stall_blend(&p, 1.5) > 1.0 - 1e-9);
    }

    #[test]
    fn level_trim_exists_at_16_and_25_m_per_s() {
        let p = AerosondeParams::default();
        for va in [16.0, 25.0] {
            let t = level_trim(&p, va).unwrap();
            let (x, u) = trim_point(&t);
            let f = longitudinal_derivative(&p, 1.0, &x, &u);
            for i in 1..6 {
                assert!(f[i].abs() < 1e-8, "Va = {va}: f[{i}] = {}", f[i]);
            }
            assert!((f[0] - va).abs() < 1e-9, "ground speed {}", f[0]);
            assert!(t.delta_t > 0.0 && t.delta_t < 1.0, "throttle {}", t.delta_t);
            assert!(t.alpha > 0.0 && t.alpha < p.alpha0, "alpha {}", t.alpha);
            assert_eq!(t.theta, t.alpha);
            assert!((t.u.hypot(t.w) - va).abs() < 1e-12);
        }
        // Faster flight needs less angle of attack.
        let slow = level_trim(&p, 16.0).unwrap();
        let fast = level_trim(&p, 25.0).unwrap();
        assert!(fast.alpha < slow.alpha);
    }

    #[test]
    fn linearisation_has_the_paper_structure() {
        let p = AerosondeParams::default();
        let t = level_trim(&p, 16.0).unwrap();
        let m = cruise_model(&p, 16.0, 1.0, 0.0, 0.0).unwrap();
        let (a, b) = (&m.a, &m.b);
        let (st, ct) = t.theta.sin_cos();
        let tol = 1e-9;
        assert!((a[(0, 2)] - ct).abs() < tol);
        assert!((a[(0, 3)] - st).abs() < tol);
        assert!(a[(0, 5)].abs() < tol); // -u sin + w cos = 0 when theta = alpha
        assert!((a[(1, 2)] - st).abs() < tol);
        assert!((a[(1, 3)] + ct).abs() < tol);
        assert!((a[(1, 5)] - (t.u * ct + t.w * st)).abs() < tol);
        assert!((a[(5, 4)] - 1.0).abs() < tol);
        // Gravity column of the paper: X_theta = -g cos(theta*), Z_theta = -g sin(theta*).
        assert!((a[(2, 5)] + GRAVITY * ct).abs() < 1e-8);
        assert!((a[(3, 5)] + GRAVITY * st).abs() < 1e-8);
        // Zeros of the paper's A: position columns, x/z rows off the listed entries, M_theta, row 5.
        for i in 0..6 {
            assert_eq!(a[(i, 0)], 0.0);
            assert_eq!(a[(i, 1)], 0.0);
        }
        assert!(a[(0, 4)].abs() < tol && a[(1, 4)].abs() < tol);
        assert!(a[(4, 5)].abs() < tol);
        for j in [2, 3, 5] {
            assert!(a[(5, j)].abs() < tol);
        }
        for j in 0..2 {
            for i in [0, 1, 5] {
                assert!(b[(i, j)].abs() < tol, "B[{i}][{j}] = {}", b[(i, j)]);
            }
        }
        assert!(b[(3, 1)].abs() < tol && b[(4, 1)].abs() < tol);
        assert!(b[(2, 1)] > 0.0);
        // Elevator: trailing edge down (positive) pitches the nose down.
        assert!(b[(4, 0)] < 0.0);

        assert_eq!(m.trim_state.as_slice(), &[0.0, 0.0, t.u, t.w, 0.0, t.theta]);
        assert_eq!(m.trim_rate.as_slice(), &[16.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(m.trim_input.as_slice(), &[t.delta_e, t.delta_t]);
        assert_eq!(m.position_axes, vec![0, 1]);
        assert_eq!(m.state_names, STATE_NAMES.map(String::from).to_vec());
        assert_eq!(m.input_names, INPUT_NAMES.map(String::from).to_vec());
        assert!(m.g.is_none());
    }

    #[test]
    fn linearisation_agrees_with_plain_differences_of_another_step() {
        let p = AerosondeParams::default();
        for va in [16.0, 25.0] {
            let t = level_trim(&p, va).unwrap();
            let (x, u) = trim_point(&t);
            let (a1, b1) = jacobians(&p, 1.0, &x, &u, LINEARISATION_STEP, true);
            let (a2, b2) = jacobians(&p, 1.0, &x, &u, 1e-6, false);
            let scale_a = crate::linalg::max_abs(&a1).max(1.0);
            let scale_b = crate::linalg::max_abs(&b1).max(1.0);
            for (m1, m2, scale) in [(&a1, &a2, scale_a), (&b1, &b2, scale_b)] {
                for (e1, e2) in m1.iter().zip(m2.iter()) {
                    assert!((e1 - e2).abs() <= 1e-6 * scale, "{e1} vs {e2}");
                }
            }
        }
    }

    #[test]
    fn linear_model_predicts_the_nonlinear_response_to_a_small_perturbation() {
        let p = AerosondeParams::default();
        let t = level_trim(&p, 16.0).unwrap();
        let m = cruise_model(&p, 16.0, 1.0, 0.0, 0.0).unwrap();
        let (x, u) = trim_point(&t);
        let dx = [0.0, 0.0, 1e-4, -2e-4, 3e-4, -1e-4];
        let du = [2e-4, -1e-4];
        let mut xp = x;
        for i in 0..6 {
            xp[i] += dx[i];
        }
        let up = [u[0] + du[0], u[1] + du[1]];
        let f0 = longitudinal_derivative(&p, 1.0, &x, &u);
        let f1 = longitudinal_derivative(&p, 1.0, &xp, &up);
        let lin = &m.a * Vector::from_row_slice(&dx) + &m.b * Vector::from_row_slice(&du);
        for i in 0..6 {
            assert!((f1[i] - f0[i] - lin[i]).abs() < 1e-6, "row {i}");
        }
    }

    #[test]
    fn eigenvalues_at_16_m_per_s_are_not_unstable() {
        let p = AerosondeParams::default();
        let m = cruise_model(&p, 16.0, 1.0, 0.0, 0.0).unwrap();
        let eig = m.a.complex_eigenvalues();
        assert_eq!(eig.len(), 6);
        for l in eig.iter() {
            assert!(l.re <= 0.05, "eigenvalue {l}");
        }
        // Two exact zeros from the position states; the rest are the short-period and phugoid
        // modes, both damped.
        let zeros = eig.iter().filter(|l| l.norm() < 1e-9).count();
        assert_eq!(zeros, 2);
        assert!(eig.iter().filter(|l| l.norm() >= 1e-9).all(|l| l.re < 0.0));
    }

    #[test]
    fn heading_minus_one_flips_row_zero_only() {
        let p = AerosondeParams::default();
        let fwd = cruise_model(&p, 16.0, 1.0, 0.0, 0.0).unwrap();
        let back = cruise_model(&p, 16.0, -1.0, 320.0, 10.0).unwrap();
        for j in 0..6 {
            assert_eq!(back.a[(0, j)], -fwd.a[(0, j)]);
        }
        for i in 1..6 {
            for j in 0..6 {
                assert_eq!(back.a[(i, j)], fwd.a[(i, j)]);
            }
        }
        for j in 0..2 {
            assert_eq!(back.b[(0, j)], -fwd.b[(0, j)]);
            for i in 1..6 {
                assert_eq!(back.b[(i, j)], fwd.b[(i, j)]);
            }
        }
        assert_eq!(back.trim_rate[0], -16.0);
        assert_eq!(back.trim_state[0], 320.0);
        assert_eq!(back.trim_state[1], 10.0);
        assert_eq!(back.trim_input, fwd.trim_input);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let p = AerosondeParams::default();
        for va in [0.0, -3.0, f64::NAN, f64::INFINITY] {
            let e = cruise_model(&p, va, 1.0, 0.0, 0.0).unwrap_err();
            assert_eq!(e.code, ErrorCode::OutOfRange, "{va}");
            assert_eq!(e.path, "airspeed");
        }
        for h in [0.5, 0.0, f64::NAN, 2.0] {
            let e = cruise_model(&p, 16.0, h, 0.0, 0.0).unwrap_err();
            assert_eq!(e.code, ErrorCode::OutOfRange);
            assert_eq!(e.path, "heading");
        }
        let e = cruise_model(&p, 16.0, 1.0, f64::NAN, 0.0).unwrap_err();
        assert_eq!(e.code, ErrorCode::NonFinite);
        for va in [3.0, 10.0, 200.0, 1e6] {
            let e = level_trim(&p, va).unwrap_err();
            assert!(matches!(e.code, ErrorCode::OutOfRange | ErrorCode::Numerical), "{va}: {e}");
            assert!(e.message.contains("no level trim"), "{e}");
        }
        let e = level_trim(&p, 200.0).unwrap_err();
        assert!(e.message.contains("throttle"), "{e}");
        let bad = AerosondeParams { mass: 0.0, ..AerosondeParams::default() };
        assert_eq!(level_trim(&bad, 16.0).unwrap_err().path, "mass");
    }

    #[test]
    fn derivative_is_finite_at_zero_airspeed() {
        let p = AerosondeParams::default();
        let f = longitudinal_derivative(&p, 1.0, &[0.0; 6], &[0.0, 0.5]);
        assert!(f.iter().all(|v| v.is_finite()));
    }
}
