#!/usr/bin/env python3
"""The PyPI `ellipsoidal-toolbox` (1.0.0, a Python port of the MATLAB Ellipsoidal Toolbox) on
the engine's own reach problems: time, tightness and outer-ness against the engine.

    .venv-bench/bin/python python/peers/ellipsoidal_toolbox_bench.py [--quick] [--json OUT]
        [--scenarios quadrotor,fixedwing] [--samples N] [--directions D] [--repeats R]
        [--ia-budget S] [--ia-cap S] [--ia-directions N] [--mc N] [--support-directions M]
        [--seed S] [--peer-rtol R --peer-atol A]

For each scenario (aircraft A), `reachguard reach` runs on the scenario (full mode: as shipped;
--quick: 10 samples, 2 directions), and the peer gets exactly the problem the engine solved:
the deviation dynamics model.a / model.b, the initial and control sets minus the trim, the
time grid (the engine's `times`, as `N_steps = samples + 1` points of `linspace(0, horizon)`)
and the initial directions l0 = goodCurves at sample 0 (the engine's directions are anchored at
the end of the window; the peer's good curves l(t) = Phi(t)^{-T} l0 are then the engine's, which
is checked). Then:

  time      `reach_ea(sys, X0, L0, (0, T), N_steps)` for all directions, median and min-max of
            --repeats runs; `reach_ia` one direction at a time until --ia-budget seconds are
            spent (at least one, each capped at --ia-cap seconds: a capped one reports how far it
            got), extrapolated to all directions (labelled as such). The engine's `reachguard
            reach` is timed as a process (whole scenario, both aircraft, JSON output) for
            context only: the engine's own time is criterion's.
  tightness each approximation's support along its own direction l(t_k) at every sample against
            the exact support of the reach set (independent quadrature, reference.py), for the
            peer and for the engine: excess (external) and deficit (internal), absolutely and
            relative to the exact half-width; where the peer is tighter than the engine, and
            whether it is tighter by cutting into the reach set.
  outer     the same Monte Carlo trajectories (random initial points, half on the boundary, and
            piecewise-constant controls on the boundary or inside, plus two extremal ones per
            direction that run along the boundary) are tested for membership in every external
            ellipsoid of both tools; and along --support-directions random unit directions the
            support of every external ellipsoid must be >= the exact support (outer) and of
            every internal one <= it (inner).

Prints a short summary; --json OUT writes everything machine-readable.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from export import REPO, BenchError, machine, missing_package_message  # noqa: E402

SCENARIOS = {
    "quadrotor": REPO / "scenarios" / "quadrotor-pair.json",
    "fixedwing": REPO / "scenarios" / "fixedwing-pair.json",
}
REL_TOLS = (1e-9, 1e-6, 1e-3)


def imports():
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
    except ImportError as e:
        raise BenchError(missing_package_message(e.name or "numpy/scipy")) from None
    try:
        import ellipsoidal_toolbox  # noqa: F401
        import ellipsoidal_toolbox.systems.reach  # noqa: F401
    except ImportError:
        raise BenchError(missing_package_message("ellipsoidal-toolbox")) from None


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for p in ("ellipsoidal-toolbox", "numpy", "scipy"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out


def stats(xs: list[float]) -> dict:
    return {
        "median": statistics.median(xs),
        "min": min(xs),
        "max": max(xs),
        "runs": len(xs),
        "all": xs,
    }


# ------------------------------------------------------------------------------------------
# The peer, instrumented: RHS evaluations counted, an optional deadline per ODE solve.
# ------------------------------------------------------------------------------------------


class Deadline(Exception):
    def __init__(self, t_reached: float):
        self.t_reached = t_reached


class PeerODE:
    """Wraps ellipsoidal_toolbox.systems.reach.ode_solve (which reach_ea / reach_ia call for
    every direction) to count its RHS evaluations and to stop a solve past a deadline."""

    def __init__(self, rtol: float | None = None, atol: float | None = None):
        import ellipsoidal_toolbox.systems.reach as R

        self.R = R
        self.orig = R.ode_solve
        self.deadline: float | None = None
        self.solves: list[dict] = []
        self.options: dict = {}

        def wrapped(fun, t_span, y0, t_eval=None, **kw):
            last = [t_span[0]]

            def f(t, y):
                last[0] = t
                if self.deadline is not None and time.perf_counter() > self.deadline:
                    raise Deadline(t)
                return fun(t, y)

            if rtol is not None:
                kw["rtol"] = rtol
            if atol is not None:
                kw["atol"] = atol
            sol = self.orig(f, t_span, y0, t_eval=t_eval, **kw)
            self.solves.append(
                {"nfev": int(sol.nfev), "status": int(sol.status), "message": str(sol.message)}
            )
            return sol

        R.ode_solve = wrapped
        import inspect

        sig = inspect.signature(self.orig)
        self.options = {
            k: v.default
            for k, v in sig.parameters.items()
            if k in ("method", "rtol", "atol") and v.default is not inspect.Parameter.empty
        }
        self.options["overridden"] = rtol is not None or atol is not None
        if rtol is not None:
            self.options["rtol"] = rtol
        if atol is not None:
            self.options["atol"] = atol


def peer_system(prob):
    from ellipsoidal_toolbox import Ellipsoid, LinSys

    return LinSys(prob.a, prob.b, Ellipsoid(prob.p, prob.P)), Ellipsoid(prob.x0, prob.X0)


# ------------------------------------------------------------------------------------------
# Comparisons
# ------------------------------------------------------------------------------------------


def where(prob, d: int, k: int) -> dict:
    return {"direction": int(d), "sample": int(k), "time": float(prob.times[k])}


def ext_summary(prob, rho, ex) -> dict:
    """Excess of external supports rho (D, K) over the exact ones (skipping sample 0, where
    every tool has the initial set itself)."""
    return _gap_summary(prob, rho - ex.rho[: rho.shape[0]], ex, "excess", "below_exact")


def int_summary(prob, rho, ex) -> dict:
    """Deficit of internal supports rho (D, K) under the exact ones (skipping sample 0)."""
    return _gap_summary(prob, ex.rho[: rho.shape[0]] - rho, ex, "deficit", "above_exact")


def _gap_summary(prob, gap, ex, name: str, wrong_side: str) -> dict:
    """Statistics of `gap` (D, K), positive on the sound side, absolute and relative to the exact
    half-width, from sample 1 on; `wrong_side` counts the relative gaps below each -tolerance."""
    import numpy as np

    e = gap[:, 1:]
    half = ex.half[: gap.shape[0]][:, 1:]
    r = e / half
    out = {
        f"{name}_abs_max": float(e.max()),
        f"{name}_abs_median": float(np.median(e)),
        f"{name}_rel_max": float(r.max()),
        f"{name}_rel_median": float(np.median(r)),
        f"{name}_rel_min": float(r.min()),
        f"{name}_rel_final_median": float(np.median(r[:, -1])),
        wrong_side: {f"{t:g}": int(np.sum(r < -t)) for t in REL_TOLS},
        "checked": int(r.size),
    }
    d, k = np.unravel_index(int(np.argmin(r)), r.shape)
    out["min_at"] = where(prob, d, k + 1)
    return out


def who_is_tighter(prob, ours, peer, ex, external: bool) -> dict:
    """Per (direction, sample): which support is tighter (external: smaller, internal: larger);
    where the peer wins, by how much relative to the exact half-width, and whether it wins by
    leaving the reach set (external below / internal above the exact support)."""
    import numpy as np

    D = peer.shape[0]
    o, p = ours[:D, 1:], peer[:, 1:]
    half = ex.half[:D, 1:]
    exact = ex.rho[:D, 1:]
    gain = (o - p) / half if external else (p - o) / half  # > 0: the peer is tighter
    wrong = (p < exact - 1e-9 * half) if external else (p > exact + 1e-9 * half)
    out = {
        "peer_tighter": int(np.sum(gain > 1e-12)),
        "ours_tighter": int(np.sum(gain < -1e-12)),
        "tie": int(np.sum(np.abs(gain) <= 1e-12)),
        "peer_tighter_and_sound": int(np.sum((gain > 1e-12) & ~wrong)),
        "peer_tighter_by_leaving_the_set": int(np.sum((gain > 1e-12) & wrong)),
        "peer_gain_rel_max": float(gain.max()),
        "ours_gain_rel_median": float(np.median(-gain)),
    }
    d, k = np.unravel_index(int(np.argmax(gain)), gain.shape)
    out["peer_gain_max_at"] = dict(
        where(prob, d, k + 1),
        peer_rel_to_exact=float((p[d, k] - exact[d, k]) / half[d, k]),
        ours_rel_to_exact=float((o[d, k] - exact[d, k]) / half[d, k]),
    )
    sound = np.where(~wrong, gain, -np.inf)
    if np.any(np.isfinite(sound)) and sound.max() > 1e-12:
        d, k = np.unravel_index(int(np.argmax(sound)), sound.shape)
        out["peer_sound_gain_rel_max"] = float(sound[d, k])
        out["peer_sound_gain_max_at"] = where(prob, d, k + 1)
    else:
        out["peer_sound_gain_rel_max"] = 0.0
    return out


def support_check(prob, ex, shapes, centers, V, Vexact, external: bool) -> dict:
    """Along fixed unit directions V: external supports must be >= exact, internal <=."""
    import numpy as np

    from reference import support_fixed

    rho = support_fixed(centers, shapes, V)[:, 1:, :]  # (D, K-1, M)
    exact = Vexact[None, 1:, :]
    half = exact - (ex.centers[1:] @ V.T)[None]
    r = (rho - exact) / half if external else (exact - rho) / half  # >= 0 when sound
    return {
        "violations": {f"{t:g}": int(np.sum(r < -t)) for t in REL_TOLS},
        "worst_rel": float(r.min()),
        "checked": int(r.size),
    }


def containment_json(c) -> dict:
    return {
        "checked": c.checked,
        "worst_value": c.worst,
        "worst_at": c.worst_at,
        "violations": c.violations,
        "trajectories_violating": c.trajectories_violating,
    }


# ------------------------------------------------------------------------------------------
# One scenario
# ------------------------------------------------------------------------------------------


def run_scenario(key: str, args, log) -> dict:
    import numpy as np

    from export import reach_problem, reduced_scenario, load_scenario, reach
    from reference import (
        containment,
        exact_support,
        exact_support_fixed,
        simulate,
        support_of,
        unit,
    )

    path = SCENARIOS[key]
    prob = reach_problem(path, "A", args.samples, args.directions)
    D, K = prob.directions, prob.times.size
    log(
        f"\n== {prob.scenario} aircraft {prob.name} ({prob.kind}): n={prob.n}, m={prob.m}, "
        f"{D} directions, {K} samples over {prob.horizon} s (substeps {prob.substeps})"
    )
    # The engine as a process (context only).
    sc = reduced_scenario(load_scenario(path), args.samples, args.directions)
    proc_times = [prob.reach_process_s] + [reach(sc)[1] for _ in range(max(0, args.repeats - 1))]

    ode = PeerODE(args.peer_rtol, args.peer_atol)
    sysm, X0 = peer_system(prob)
    L0 = prob.l0.T.copy()  # (n, D) columns

    # ---- reach_ea, all directions
    ea_times, rs = [], None
    for _ in range(args.repeats):
        ode.solves.clear()
        t0 = time.perf_counter()
        rs = ode.R.reach_ea(sysm, X0, L0, (0.0, prob.horizon), N_steps=K)
        ea_times.append(time.perf_counter() - t0)
    ea_nfev = [s["nfev"] for s in ode.solves[-D:]]
    assert rs.ea_shapes.shape == (K, D, prob.n, prob.n)
    if not np.allclose(rs.t_eval, prob.times, rtol=0, atol=1e-12):
        raise BenchError(f"{key}: peer time grid differs from the engine's")
    log(
        f"peer reach_ea, {D} directions: median {statistics.median(ea_times):.3f} s "
        f"(min {min(ea_times):.3f}, max {max(ea_times):.3f}, {len(ea_times)} runs); "
        f"RHS evaluations per direction median {int(statistics.median(ea_nfev))}"
    )

    # ---- reach_ia, one direction at a time within the budget
    ia_dirs_done, ia_times, ia_nfev, ia_shapes, ia_capped = [], [], [], [], []
    spent = 0.0
    max_dirs = D if args.ia_directions is None else min(D, args.ia_directions)
    for j in range(max_dirs):
        if j > 0 and spent >= args.ia_budget:
            break
        ode.solves.clear()
        ode.deadline = time.perf_counter() + args.ia_cap
        t0 = time.perf_counter()
        try:
            ri = ode.R.reach_ia(sysm, X0, L0[:, [j]], (0.0, prob.horizon), N_steps=K)
            dt = time.perf_counter() - t0
            ia_dirs_done.append(j)
            ia_times.append(dt)
            ia_nfev.append(ode.solves[-1]["nfev"])
            ia_shapes.append(ri.ia_shapes[:, 0])
        except Deadline as e:
            dt = time.perf_counter() - t0
            ia_capped.append(
                {"direction": j, "seconds": dt, "t_reached": float(e.t_reached),
                 "fraction_of_horizon": float(e.t_reached / prob.horizon)}
            )
        finally:
            ode.deadline = None
        spent += dt
    ia_total = sum(ia_times) if len(ia_times) == D else None
    if ia_times:
        per_dir = statistics.median(ia_times)
        ia_extrap = per_dir * D
        log(
            f"peer reach_ia: {len(ia_times)} of {D} directions timed, median {per_dir:.2f} s per "
            f"direction (min {min(ia_times):.2f}, max {max(ia_times):.2f}; RHS evaluations "
            f"median {int(statistics.median(ia_nfev))}); "
            + (
                f"all {D} directions: {ia_total:.1f} s measured (one call per direction)"
                if ia_total is not None
                else f"extrapolated to {D} directions: {ia_extrap:.1f} s (an extrapolation, "
                "not a measurement)"
            )
        )
    else:
        per_dir, ia_extrap = None, None
    for c in ia_capped:
        log(
            f"peer reach_ia direction {c['direction']}: stopped at the cap after "
            f"{c['seconds']:.1f} s, having integrated {100 * c['fraction_of_horizon']:.1f}% of "
            f"the horizon"
        )

    # ---- accuracy
    t0 = time.perf_counter()
    L = unit(prob.good_curves)
    ex = exact_support(prob, L)
    # The peer's good curves: l(t_k) = Phi(t_k)^{-T} l0 (ode_utils.evolve_directions).
    from ellipsoidal_toolbox.systems.ode_utils import compute_stm, evolve_directions

    Phi = compute_stm(sysm, (0.0, prob.horizon), rs.t_eval)
    Lp = unit(evolve_directions(Phi, L0).transpose(2, 0, 1))  # (D, K, n)
    dir_mismatch = float(np.max(1.0 - np.abs(np.sum(Lp * L, axis=-1))))

    ours_c = prob.centers_dev
    peer_c = rs.centers
    ours_ext = support_of(ours_c, prob.external, L)
    ours_int = support_of(ours_c, prob.internal, L)
    peer_ext = support_of(peer_c, rs.ea_shapes.transpose(1, 0, 2, 3), L)
    res_acc = {
        "exact_reference": {
            "method": "composite Gauss-Legendre, 8 nodes on 2 pieces per sample interval",
            "error_estimate_abs": ex.err,
            "half_width_min": float(ex.half[:, 1:].min()),
            "half_width_max": float(ex.half.max()),
        },
        "direction_mismatch": dir_mismatch,
        "center_error": {
            "ours": float(np.max(np.abs(ours_c - ex.centers))),
            "peer": float(np.max(np.abs(peer_c - ex.centers))),
        },
        "external": {
            "ours": ext_summary(prob, ours_ext, ex),
            "peer": ext_summary(prob, peer_ext, ex),
            "comparison": who_is_tighter(prob, ours_ext, peer_ext, ex, external=True),
        },
        "internal": {"ours": int_summary(prob, ours_int, ex)},
    }
    if ia_shapes:
        idx = np.array(ia_dirs_done)
        peer_ia = np.stack(ia_shapes)  # (Dia, K, n, n)
        peer_int = support_of(peer_c, peer_ia, L[idx])
        sub = type(ex)(ex.centers, ex.curves[idx], ex.rho[idx], ex.half[idx], ex.err, ex.quad)
        res_acc["internal"]["peer"] = dict(int_summary(prob, peer_int, sub), directions=idx.tolist())
        res_acc["internal"]["ours_same_directions"] = int_summary(prob, ours_int[idx], sub)
        res_acc["internal"]["comparison"] = who_is_tighter(
            prob, ours_int[idx], peer_int, sub, external=False
        )

    # ---- outer-ness: Monte Carlo, and supports along random directions
    traj = simulate(prob, n_random=args.mc, seed=args.seed)
    mc = {
        "trajectories": int(traj.x.shape[0]),
        "random": int(args.mc),
        "extremal": int(traj.x.shape[0] - args.mc),
        "seed": args.seed,
        "ours": containment_json(containment(traj, ours_c, prob.external)),
        "peer": containment_json(containment(traj, peer_c, rs.ea_shapes.transpose(1, 0, 2, 3))),
    }
    rng = np.random.default_rng(args.seed + 1)
    V = unit(rng.standard_normal((args.support_directions, prob.n)))
    V = np.vstack([V, np.eye(prob.n), -np.eye(prob.n)])
    Vex = exact_support_fixed(prob, ex, V)
    sup = {
        "directions": int(V.shape[0]),
        "ours_external": support_check(prob, ex, prob.external, ours_c, V, Vex, True),
        "peer_external": support_check(
            prob, ex, rs.ea_shapes.transpose(1, 0, 2, 3), peer_c, V, Vex, True
        ),
        "ours_internal": support_check(prob, ex, prob.internal, ours_c, V, Vex, False),
    }
    if ia_shapes:
        sup["peer_internal"] = support_check(prob, ex, np.stack(ia_shapes), peer_c, V, Vex, False)
    acc_s = time.perf_counter() - t0

    out = {
        "scenario": prob.scenario,
        "scenario_file": str(path.relative_to(REPO)),
        "aircraft": prob.name,
        "model": prob.kind,
        "n": prob.n,
        "m": prob.m,
        "directions": D,
        "samples": prob.samples,
        "times": K,
        "substeps": prob.substeps,
        "horizon": prob.horizon,
        "engine": prob.engine,
        "grid": "the engine's sample times t_k = k T / samples; the peer gets N_steps = samples + 1 "
        "(np.linspace(0, T, N_steps), checked equal) and the engine's l0 = goodCurves[:, 0]",
        "peer_ode": dict(ode.options, note="scipy solve_ivp as called by the peer's ode_solve"),
        "timing": {
            "peer_reach_ea_s": stats(ea_times),
            "peer_reach_ea_what": f"reach_ea(...) for all {D} directions (its STM, centre ODE and "
            "bounds precomputation included), wall clock",
            "peer_reach_ea_nfev_per_direction": ea_nfev,
            "peer_reach_ia_s_per_direction": stats(ia_times) if ia_times else None,
            "peer_reach_ia_directions_timed": ia_dirs_done,
            "peer_reach_ia_nfev": ia_nfev,
            "peer_reach_ia_capped": ia_capped,
            "peer_reach_ia_cap_s": args.ia_cap,
            "peer_reach_ia_extrapolated_all_directions_s": ia_extrap,
            "peer_reach_ia_measured_all_directions_s": ia_total,
            "peer_reach_ia_what": "reach_ia(...) one direction per call, wall clock; the total "
            "for all directions is measured (sum) when every direction ran within the budget, "
            "else only extrapolated (median per direction x directions)",
            "engine_reach_process_s": stats(proc_times),
            "engine_reach_process_what": "`reachguard reach -` as a process on the same scenario "
            "(both aircraft, external + internal, JSON of every shape on stdout): process time, "
            "not the engine's time (criterion measures that)",
        },
        "accuracy": res_acc,
        "monte_carlo": mc,
        "support_check": sup,
        "analysis_s": acc_s,
    }
    summarise(out, log)
    return out


def summarise(o: dict, log) -> None:
    a = o["accuracy"]
    pe, oe = a["external"]["peer"], a["external"]["ours"]
    cmp_ = a["external"]["comparison"]
    log(
        f"external support vs exact (relative to the half-width, samples 1..): ours median "
        f"{oe['excess_rel_median']:.2e}, max {oe['excess_rel_max']:.2e}, min "
        f"{oe['excess_rel_min']:.2e}; peer median {pe['excess_rel_median']:.2e}, max "
        f"{pe['excess_rel_max']:.2e}, min {pe['excess_rel_min']:.2e}"
    )
    log(
        f"  below exact (not outer along l(t), rel tol 1e-9/1e-6/1e-3): ours "
        f"{'/'.join(str(v) for v in oe['below_exact'].values())}, peer "
        f"{'/'.join(str(v) for v in pe['below_exact'].values())} of {pe['checked']}"
    )
    log(
        f"  peer tighter than ours at {cmp_['peer_tighter']} of {pe['checked']} (direction, "
        f"sample) pairs, {cmp_['peer_tighter_by_leaving_the_set']} of them by cutting into the "
        f"reach set; largest sound gain {cmp_['peer_sound_gain_rel_max']:.2e} of the half-width"
    )
    ia = a["internal"]
    log(
        f"internal support vs exact (deficit, rel): ours median "
        f"{ia['ours']['deficit_rel_median']:.2e}, max {ia['ours']['deficit_rel_max']:.2e}, "
        f"above exact {list(ia['ours']['above_exact'].values())}"
        + (
            f"; peer (directions {ia['peer']['directions']}) median "
            f"{ia['peer']['deficit_rel_median']:.2e}, max {ia['peer']['deficit_rel_max']:.2e}, "
            f"min {ia['peer']['deficit_rel_min']:.2e}, above exact "
            f"{list(ia['peer']['above_exact'].values())}"
            if "peer" in ia
            else ""
        )
    )
    mc = o["monte_carlo"]
    log(
        f"Monte Carlo ({mc['trajectories']} trajectories: {mc['random']} random, "
        f"{mc['extremal']} extremal; x {o['times']} samples x {o['directions']} ellipsoids): "
        f"points outside an external ellipsoid (tol 1e-9/1e-6/1e-3): ours "
        f"{'/'.join(str(v) for v in mc['ours']['violations'].values())} (worst "
        f"{mc['ours']['worst_value']:.9f}), peer "
        f"{'/'.join(str(v) for v in mc['peer']['violations'].values())} (worst "
        f"{mc['peer']['worst_value']:.9f})"
    )
    s = o["support_check"]
    log(
        f"support along {s['directions']} fixed directions: external below exact (rel "
        f"1e-9/1e-6/1e-3): ours {'/'.join(str(v) for v in s['ours_external']['violations'].values())}"
        f", peer {'/'.join(str(v) for v in s['peer_external']['violations'].values())}; internal "
        f"above exact: ours {'/'.join(str(v) for v in s['ours_internal']['violations'].values())}"
        + (
            f", peer {'/'.join(str(v) for v in s['peer_internal']['violations'].values())}"
            if "peer_internal" in s
            else ""
        )
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(
        description="ellipsoidal-toolbox reach_ea/reach_ia vs reachguard on identical problems"
    )
    ap.add_argument("--quick", action="store_true", help="smoke mode: 10 samples, 2 directions")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--scenarios", default="quadrotor,fixedwing")
    ap.add_argument("--samples", type=int, help="sample intervals (default: the scenario's)")
    ap.add_argument("--directions", type=int, help="directions (default: the scenario's)")
    ap.add_argument("--repeats", type=int, help="runs of reach_ea (default 3; quick 1)")
    ap.add_argument("--ia-budget", type=float, help="seconds of reach_ia per scenario (default "
                    "120; quick 2): directions are run one by one until it is spent (at least one)")
    ap.add_argument("--ia-cap", type=float, help="seconds at most per reach_ia direction "
                    "(default 900; quick 2)")
    ap.add_argument("--ia-directions", type=int, help="at most this many reach_ia directions")
    ap.add_argument("--mc", type=int, help="random Monte Carlo trajectories (default 2000; "
                    "quick 100), plus 2 extremal ones per direction")
    ap.add_argument("--support-directions", type=int, default=None,
                    help="random directions of the support check (default 256; quick 16)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--peer-rtol", type=float, help="override the peer's ODE rtol (default: its "
                    "own, 1e-6): a diagnostic, not the peer as shipped")
    ap.add_argument("--peer-atol", type=float, help="override the peer's ODE atol (its own: 1e-7)")
    args = ap.parse_args(argv)
    q = args.quick
    if q:
        args.samples = args.samples or 10
        args.directions = args.directions or 2
    args.repeats = args.repeats or (1 if q else 3)
    args.ia_budget = args.ia_budget if args.ia_budget is not None else (2.0 if q else 120.0)
    args.ia_cap = args.ia_cap if args.ia_cap is not None else (2.0 if q else 900.0)
    args.mc = args.mc if args.mc is not None else (100 if q else 2000)
    if args.support_directions is None:
        args.support_directions = 16 if q else 256
    keys = [k.strip() for k in args.scenarios.split(",") if k.strip()]
    for k in keys:
        if k not in SCENARIOS:
            print(f"ellipsoidal_toolbox_bench: unknown scenario {k!r} (have {sorted(SCENARIOS)})",
                  file=sys.stderr)
            return 2

    def log(s: str) -> None:
        print(s, flush=True)

    t_start = time.perf_counter()
    try:
        imports()
        from export import engine_bin

        engine_bin()
        results = {k: run_scenario(k, args, log) for k in keys}
    except BenchError as e:
        print(f"ellipsoidal_toolbox_bench: {e}", file=sys.stderr)
        return 2
    total = time.perf_counter() - t_start
    log(f"\ntotal {total:.1f} s")
    if args.json:
        doc = {
            "bench": "ellipsoidal_toolbox_bench",
            "command": "python python/peers/ellipsoidal_toolbox_bench.py " + " ".join(argv),
            "quick": q,
            "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
            "versions": versions(),
            "machine": machine(),
            "settings": {
                "repeats": args.repeats,
                "ia_budget_s": args.ia_budget,
                "ia_cap_s": args.ia_cap,
                "ia_directions": args.ia_directions,
                "mc_random": args.mc,
                "support_directions": args.support_directions,
                "seed": args.seed,
                "peer_rtol_override": args.peer_rtol,
                "peer_atol_override": args.peer_atol,
            },
            "scenarios": results,
            "total_s": total,
        }
        Path(args.json).write_text(json.dumps(doc, indent=1))
        log(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
