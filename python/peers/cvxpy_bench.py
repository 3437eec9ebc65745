#!/usr/bin/env python3
"""cvxpy (with Clarabel and with SCS) on the engine's synthesis stage programs (paper §3, Part I
and Part II): time, cvxpy's canonicalisation separately, and objective agreement.

    .venv-bench/bin/python python/peers/cvxpy_bench.py [--quick] [--json OUT]
        [--scenarios quadrotor,fixedwing] [--methods scaledInitialSet,matrixNorm,exactSupport]
        [--solvers clarabel,scs] [--repeats R] [--scs-repeats R] [--clarabel-tol T]
        [--scs-eps E] [--scs-max-iters N]

For each scenario and method, `reachguard solve SCENARIO --method M --export-problems OUT.json`
writes the conic programs of the final round (Part I for the yielding aircraft, Part II for the
other) with the engine's own optimum. Each is rebuilt in cvxpy by the cross-check's
`build_problem` (python/tests/test_synthesis_crosscheck.py, imported, not copied) and solved:

  build_ms      building the cp.Problem from the exported data (cvxpy expressions)
  solve_ms      prob.solve() on that fresh problem, wall clock: canonicalisation + solver + unpacking
  canon_ms      cvxpy's canonicalisation inside that solve (prob.compilation_time)
  solver_ms     the solver's own time (solver_stats.solve_time; SCS: + setup_time)
  interface_ms  the rest of the solver call (cvxpy's solver interface: data conversion)
  total_ms      build_ms + solve_ms

Each is the median (and min-max) of --repeats runs (SCS: --scs-repeats) after one untimed
warm-up run (a few iterations only) of the same stage. Agreement:
|obj_py - obj_rust| (absolute and relative to max(1, |obj_rust|)), max |q_py - q_rust|,
max |Q_py - Q_rust|, and the least margin row and containment max |q + Q v| at the cvxpy point
(numpy, the cross-check's evaluators), so a solver that is better only by being infeasible shows.
Methods: scaledInitialSet and matrixNorm are the paper's methods (i) and (ii) of bounding the
support integral in Part I; exactSupport is the engine's own. The engine's stage time is
criterion's (`cargo bench --bench solve`); `reachguard solve` is timed here as a process (the
whole pipeline: rounds, k schedule, certificates) for context only.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))

from export import REPO, BenchError, machine, missing_package_message, run_engine  # noqa: E402

SCENARIOS = {
    "quadrotor": REPO / "scenarios" / "quadrotor-pair.json",
    "fixedwing": REPO / "scenarios" / "fixedwing-pair.json",
}
METHODS = ("scaledInitialSet", "matrixNorm", "exactSupport")
SOLVERS = ("clarabel", "scs")


def imports():
    for name in ("numpy", "cvxpy", "clarabel", "scs", "pytest"):
        try:
            __import__(name)
        except ImportError:
            raise BenchError(missing_package_message(name)) from None
    try:
        import test_synthesis_crosscheck  # noqa: F401
    except ImportError as e:
        raise BenchError(
            f"cannot import python/tests/test_synthesis_crosscheck.py ({e}): it builds the programs"
        ) from None


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for p in ("cvxpy", "clarabel", "scs", "numpy", "scipy"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out


def stats(xs: list[float]) -> dict:
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "runs": len(xs)}


def solver_call(solver: str, args, warm_up: bool = False):
    """The cvxpy solver name and options; a warm-up run stops after a few iterations (it only
    has to exercise cvxpy's canonicalisation of the stage once before the timed runs)."""
    import cvxpy as cp

    if solver == "clarabel":
        t = args.clarabel_tol
        return cp.CLARABEL, {
            "tol_gap_abs": t,
            "tol_gap_rel": t,
            "tol_feas": t,
            "max_iter": 3 if warm_up else 500,
        }
    return cp.SCS, {
        "eps_abs": args.scs_eps,
        "eps_rel": args.scs_eps,
        "max_iters": 10 if warm_up else args.scs_max_iters,
    }


def run_once(st, solver: str, args, warm_up: bool = False) -> dict:
    import cvxpy as cp

    from test_synthesis_crosscheck import build_problem

    name, opts = solver_call(solver, args, warm_up)
    t0 = time.perf_counter()
    b = build_problem(st)
    t1 = time.perf_counter()
    err = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            b.prob.solve(solver=name, **opts)
    except cp.error.SolverError as e:
        err = str(e)
    t2 = time.perf_counter()
    prob = b.prob
    ss = prob.solver_stats
    solver_s = None
    if ss is not None and ss.solve_time is not None:
        solver_s = float(ss.solve_time) + float(ss.setup_time or 0.0)
    call_s = getattr(prob, "_solve_time", None)
    return {
        "built": b,
        "status": prob.status if err is None else f"error: {err}",
        "build_ms": (t1 - t0) * 1e3,
        "solve_ms": (t2 - t1) * 1e3,
        "total_ms": (t2 - t0) * 1e3,
        "canon_ms": (prob.compilation_time or 0.0) * 1e3,
        "solver_ms": None if solver_s is None else solver_s * 1e3,
        "interface_ms": None
        if (solver_s is None or call_s is None)
        else (float(call_s) - solver_s) * 1e3,
        "iterations": None if ss is None else ss.num_iters,
    }


def agreement(st, b) -> dict:
    import numpy as np

    from test_synthesis_crosscheck import (
        logdet_np,
        margin_np,
        max_norm_on_ellipsoid,
        objective_np,
    )

    sol = st.solution or {}
    out: dict = {
        "rust_status": sol.get("status"),
        "rust_objective": sol.get("objective"),
        "rust_iterations": sol.get("iterations"),
    }
    if b.prob.value is None or b.q.value is None:
        return out
    q = np.asarray(b.q.value, dtype=float)
    Q = np.asarray(b.Q.value, dtype=float)
    Qs = 0.5 * (Q + Q.T)
    obj = float(b.prob.value)
    out.update(
        objective=obj,
        objective_at_point=objective_np(st, q, Qs),
        log_det=logdet_np(Qs),
        least_margin=margin_np(st, q, Qs),
        containment_max_norm=max_norm_on_ellipsoid(q, Qs),
    )
    if sol.get("objective") is not None:
        ro = float(sol["objective"])
        out["objective_abs_diff"] = abs(obj - ro)
        out["objective_rel_diff"] = abs(obj - ro) / max(1.0, abs(ro))
        out["objective_at_point_rel_diff"] = abs(out["objective_at_point"] - ro) / max(1.0, abs(ro))
    if sol.get("q") is not None:
        out["q_max_abs_diff"] = float(np.max(np.abs(q - np.asarray(sol["q"], dtype=float))))
    if sol.get("Q") is not None:
        out["Q_max_abs_diff"] = float(
            np.max(np.abs(Qs - np.asarray(sol["Q"], dtype=float).reshape(Qs.shape)))
        )
    return out


def problem_size(b) -> dict:
    import cvxpy as cp

    try:
        data = b.prob.get_problem_data(cp.CLARABEL)[0]
        dims = data["dims"]
        return {
            "variables": int(data["A"].shape[1]),
            "constraint_rows": int(data["A"].shape[0]),
            "zero": int(dims.zero),
            "nonneg": int(dims.nonneg),
            "soc": len(dims.soc),
            "exp": int(dims.exp),
            "psd": [int(n) for n in dims.psd],
        }
    except Exception as e:  # pragma: no cover - informative only
        return {"error": str(e)}


def run(args, log) -> dict:
    from test_synthesis_crosscheck import Stage

    results: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for key in args.scenarios:
            path = SCENARIOS[key]
            for method in args.methods:
                out = Path(tmp) / f"{key}-{method}.json"
                cmd = ["solve", str(path), "--method", method, "--export-problems", str(out)]
                proc = []
                for _ in range(args.engine_repeats):
                    summary, wall = run_engine(cmd + ["--summary"])
                    proc.append(wall)
                export = json.loads(out.read_text())
                stages = [Stage.from_json(d) for d in export.get("stages", [])]
                if not stages:
                    raise BenchError(f"{out}: the export has no stages")
                entry = {
                    "scenario_file": str(path.relative_to(REPO)),
                    "method": method,
                    "engine_solve_process_s": stats(proc),
                    "engine_solve_process_what": "`reachguard solve --method M --export-problems` "
                    "as a process: the whole pipeline (initial tubes, rounds, k schedule, "
                    "certificates), process time, not the stage time",
                    "engine_summary": summary.decode(errors="replace").strip().splitlines(),
                    "stages": [],
                }
                for st in stages:
                    srow = {
                        "stage": st.stage,
                        "aircraft": st.aircraft,
                        "m": st.m,
                        "k": st.k,
                        "margin_weight": st.margin_weight,
                        "rows": len(st.rows),
                        "steps": st.n_steps,
                        "solvers": {},
                    }
                    for solver in args.solvers:
                        warm = run_once(st, solver, args, warm_up=True)  # untimed
                        reps = args.repeats if solver == "clarabel" else args.scs_repeats
                        runs = [run_once(st, solver, args) for _ in range(reps)]
                        last = runs[-1]
                        row = {
                            "status": last["status"],
                            "iterations": last["iterations"],
                            "options": solver_call(solver, args)[1],
                        }
                        for f in ("build_ms", "solve_ms", "total_ms", "canon_ms", "solver_ms",
                                  "interface_ms"):
                            vals = [r[f] for r in runs if r[f] is not None]
                            row[f] = stats(vals) if vals else None
                        row["agreement"] = agreement(st, last["built"])
                        srow["solvers"][solver] = row
                        if "size" not in srow:
                            srow["size"] = problem_size(warm["built"])
                        ag = row["agreement"]
                        log(
                            f"{key:<9} {method:<16} {st.stage:<6} {st.aircraft} {solver:<8} "
                            f"{row['status']:<17} total {row['total_ms']['median']:8.1f} ms "
                            f"(build {row['build_ms']['median']:6.1f}, canon "
                            f"{row['canon_ms']['median']:6.1f}, solver "
                            f"{(row['solver_ms'] or {'median': float('nan')})['median']:8.1f}) "
                            f"it {row['iterations']}  obj {ag.get('objective', float('nan')):.9g} "
                            f"rust {ag.get('rust_objective')} rel.diff "
                            f"{ag.get('objective_rel_diff', float('nan')):.1e} margin "
                            f"{ag.get('least_margin', float('nan')):.1e}"
                        )
                    entry["stages"].append(srow)
                results.setdefault(key, {})[method] = entry
    return results


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description="cvxpy + Clarabel/SCS on the engine's stage programs")
    ap.add_argument("--quick", action="store_true",
                    help="smoke mode: the quadrotor only, 1 repeat, every method and solver, SCS "
                    "stopped at 2000 iterations")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--scenarios", help="default quadrotor,fixedwing (quick: quadrotor)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--repeats", type=int, help="timed runs per stage and solver (default 7; quick 1)")
    ap.add_argument("--engine-repeats", type=int, help="runs of `reachguard solve` (default 3; quick 1)")
    ap.add_argument("--clarabel-tol", type=float, default=1e-8,
                    help="Clarabel tol_gap_abs = tol_gap_rel = tol_feas (default 1e-8, the engine's)")
    ap.add_argument("--scs-eps", type=float, default=1e-6,
                    help="SCS eps_abs = eps_rel (default 1e-6; SCS's own default is 1e-4)")
    ap.add_argument("--scs-max-iters", type=int,
                    help="SCS max_iters (default 100000; quick 2000)")
    ap.add_argument("--scs-repeats", type=int,
                    help="timed SCS runs per stage (default 3: Part II takes SCS seconds; quick 1)")
    args = ap.parse_args(argv)
    args.scenarios = [s.strip() for s in (args.scenarios or ("quadrotor" if args.quick else
                                                             "quadrotor,fixedwing")).split(",")]
    args.methods = [s.strip() for s in args.methods.split(",") if s.strip()]
    args.solvers = [s.strip().lower() for s in args.solvers.split(",") if s.strip()]
    args.repeats = args.repeats or (1 if args.quick else 7)
    args.engine_repeats = args.engine_repeats or (1 if args.quick else 3)
    args.scs_repeats = args.scs_repeats or (1 if args.quick else 3)
    args.scs_max_iters = args.scs_max_iters or (2000 if args.quick else 100000)
    for name, given, allowed in (("scenario", args.scenarios, SCENARIOS),
                                 ("method", args.methods, METHODS),
                                 ("solver", args.solvers, SOLVERS)):
        bad = [g for g in given if g not in allowed]
        if bad:
            print(f"cvxpy_bench: unknown {name} {bad} (have {sorted(allowed)})", file=sys.stderr)
            return 2

    def log(s: str) -> None:
        print(s, flush=True)

    t0 = time.perf_counter()
    try:
        imports()
        from export import engine_bin

        engine_bin()
        results = run(args, log)
    except BenchError as e:
        print(f"cvxpy_bench: {e}", file=sys.stderr)
        return 2
    total = time.perf_counter() - t0
    log(f"total {total:.1f} s")
    if args.json:
        doc = {
            "bench": "cvxpy_bench",
            "command": "python python/peers/cvxpy_bench.py " + " ".join(argv),
            "quick": args.quick,
            "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
            "versions": versions(),
            "machine": machine(),
            "settings": {
                "repeats_clarabel": args.repeats,
                "repeats_scs": args.scs_repeats,
                "engine_repeats": args.engine_repeats,
                "clarabel_tol": args.clarabel_tol,
                "scs_eps": args.scs_eps,
                "scs_max_iters": args.scs_max_iters,
                "timed": "after one untimed warm-up run per stage and solver; every timed run "
                "builds a fresh cp.Problem, so every solve canonicalises",
            },
            "results": results,
            "total_s": total,
        }
        Path(args.json).write_text(json.dumps(doc, indent=1))
        log(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
