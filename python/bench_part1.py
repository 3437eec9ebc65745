#!/usr/bin/env python3
"""Time cvxpy + Clarabel (Python) on the part I exactSupport stage of a reachguard export.

    .venv/bin/python python/bench_part1.py OUT.json [RUNS] [--tau-only K] [--tol T]

OUT.json comes from `reachguard solve SCENARIO --method exactSupport --export-problems OUT.json`
(any export with a partI/exactSupport stage works; the first such stage is used, with all its
margin rows). With `--tau-only K` only the stage's first row, the one at (tau, l*), is kept and
k is set to K: that is the program `cargo bench --bench solve` times as "part I solve (Clarabel,
tau only)" with the scenario's k. The problem is the one of python/tests/test_synthesis_crosscheck.py. The Clarabel tolerance (tol_gap_abs =
tol_gap_rel = tol_feas) is the tightest of the test's ladder 1e-10, 1e-9, 1e-8 that reaches
"optimal" in the untimed warm-up solve; all timed runs use it (reported as "tol"); `--tol T`
forces T instead (1e-8 is the Rust engine's).

Prints one JSON object on stdout:
    cvxpy_solve_ms_median           prob.solve() on a freshly built problem (includes cvxpy's
                                    canonicalisation), median over RUNS
    cvxpy_build_and_solve_ms_median building the cp.Problem from the data + prob.solve()
    cvxpy_solve_prebuilt_ms_median  prob.solve() again on one prebuilt problem (cvxpy reuses its
                                    cached canonicalisation; Clarabel starts cold every time)
    clarabel_solve_ms_median        Clarabel's own solve time, prob.solver_stats.solve_time,
                                    over the fresh-problem runs
    runs, tol, iterations, objective, stage, aircraft, m, rust_status, rust_objective,
    rust_iterations
    rows                            number of margin rows of the stage
    steps, steps_per_row            step roots in all, and per row (one Rust SOC each)
    soc_cones, soc_size             second-order cones of the problem cvxpy hands to Clarabel
                                    (one per nonzero step root) and their size(s), m^2 + 1
    cones                           all cones cvxpy hands to Clarabel: counts per kind
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import cvxpy as cp

sys.path.insert(0, str(Path(__file__).resolve().parent / "tests"))
from test_synthesis_crosscheck import (  # noqa: E402
    CLARABEL_OPTS,
    TOL_LADDER,
    Stage,
    build_problem,
    solve,
)

OPTS: dict = {}


def solve_once(prob: cp.Problem) -> tuple[float, float]:
    """(wall ms of prob.solve(), Clarabel's solve ms)."""
    t0 = time.perf_counter()
    prob.solve(solver=cp.CLARABEL, **OPTS)
    wall = (time.perf_counter() - t0) * 1e3
    if prob.status != cp.OPTIMAL:
        raise SystemExit(f"bench_part1: cvxpy/Clarabel status {prob.status!r}")
    return wall, prob.solver_stats.solve_time * 1e3


def main(argv: list[str]) -> int:
    tau_only_k = None
    forced_tol = None
    if "--tol" in argv:
        i = argv.index("--tol")
        forced_tol = float(argv[i + 1])
        argv = argv[:i] + argv[i + 2 :]
    if "--tau-only" in argv:
        i = argv.index("--tau-only")
        tau_only_k = float(argv[i + 1])
        argv = argv[:i] + argv[i + 2 :]
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    runs = int(argv[2]) if len(argv) == 3 else 20
    export = json.loads(Path(argv[1]).read_text())
    data = next(
        (
            d
            for d in export.get("stages", [])
            if d.get("stage") == "partI" and d.get("method") == "exactSupport"
        ),
        None,
    )
    if data is None:
        print(f"bench_part1: no partI/exactSupport stage in {argv[1]}", file=sys.stderr)
        return 1
    if tau_only_k is not None:
        data = dict(data, k=tau_only_k, margins=data["margins"][:1])
        data.pop("solution", None)
    st = Stage.from_json(data)

    # Warm-up (first canonicalisation) and choice of the tolerance, not timed.
    warm = build_problem(st)
    tol = solve(warm)
    if forced_tol is not None:
        tol = forced_tol  # the Rust engine's own tolerance, for a like-for-like timing
    dims = warm.prob.get_problem_data(cp.CLARABEL)[0]["dims"]
    if tol is None:
        print(f"bench_part1: Clarabel reached no tolerance of {TOL_LADDER}", file=sys.stderr)
        return 1
    OPTS.update(CLARABEL_OPTS, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol)

    fresh, fresh_total, clarabel = [], [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        prob = build_problem(st).prob
        build = (time.perf_counter() - t0) * 1e3
        wall, inner = solve_once(prob)
        fresh.append(wall)
        fresh_total.append(build + wall)
        clarabel.append(inner)

    prebuilt_prob = build_problem(st).prob
    solve_once(prebuilt_prob)  # fills cvxpy's canonicalisation cache
    prebuilt = [solve_once(prebuilt_prob)[0] for _ in range(runs)]

    sol = st.solution or {}
    out = {
        "cvxpy_solve_ms_median": statistics.median(fresh),
        "clarabel_solve_ms_median": statistics.median(clarabel),
        "runs": runs,
        "tol": tol,
        "cvxpy_build_and_solve_ms_median": statistics.median(fresh_total),
        "cvxpy_solve_prebuilt_ms_median": statistics.median(prebuilt),
        "iterations": prebuilt_prob.solver_stats.num_iters,
        "objective": float(prebuilt_prob.value),
        "stage": st.stage,
        "aircraft": st.aircraft,
        "m": st.m,
        "rows": len(st.rows),
        "steps": st.n_steps,
        "steps_per_row": [int(r.step_roots.shape[0]) for r in st.rows],
        "soc_cones": len(dims.soc),
        "soc_size": sorted(set(int(n) for n in dims.soc)),
        "cones": {
            "zero": int(dims.zero),
            "nonneg": int(dims.nonneg),
            "soc": len(dims.soc),
            "exp": int(dims.exp),
            "psd": [int(n) for n in dims.psd],
        },
        "rust_status": sol.get("status"),
        "rust_objective": sol.get("objective"),
        "rust_iterations": sol.get("iterations"),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
