"""Independent cross-check of the Rust control-set synthesis with cvxpy + Clarabel (Python).

The Rust CLI exports, per synthesis stage, the problem data in the stage aircraft's normalised
control coordinates w (original control set = unit ball, new set E(q, Q^2) = {q + Q v : |v| <= 1})
together with its own optimum:

    reachguard solve SCENARIO --method METHOD --export-problems OUT.json

Each stage is rebuilt here from the data alone and solved with cvxpy's Clarabel interface; the
optimum (objective, q, Q) must agree with the Rust one. A stage has margin rows i = 1..n:

    margin_i(q, Q) = offset_i - <linear_i, q> - bound_i(Q)

    marginWeight != 0:  maximise    marginWeight * s + k * logdet(Q)
                        subject to  margin_i(q, Q) >= s  for every row i,  s >= 0,  containment
    marginWeight == 0:  maximise    k * logdet(Q)
                        subject to  margin_i(q, Q) >= 0  for every row i,  containment

    containment:        [[1 - lam, 0, q'], [0, lam I, Q], [q, Q, I]] >= 0  (PSD), lam >= 0
                        (the LMI is E(q, Q^2) inside the unit ball)

    bound_i(Q):   scaledInitialSet  Q = r I, bound_i = r * absIntegral_i
                  matrixNorm        bound_i = lambda_max(Q) * absIntegral_i        (Q PSD)
                  exactSupport      bound_i = sum_k sqrt(h_i) * ||Q R_{i,k}||_F + stepRemainder_i

The Rust `objective` is marginWeight * min_i margin_i + k * logDet, and `margin` is min_i
margin_i, both evaluated by formula at the Rust (q, Q).

Environment:
    REACHGUARD_BIN       the CLI (default <repo>/target/release/reachguard); missing -> failure
    REACHGUARD_SCENARIO  the scenario (default <repo>/scenarios/quadrotor-pair.json)

Run (from the repo root): bash scripts/python-env.sh && .venv/bin/python -m pytest python/tests -s
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import warnings
from dataclasses import dataclass
from pathlib import Path

import cvxpy as cp
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
METHODS = ("scaledInitialSet", "matrixNorm", "exactSupport")

# Passed verbatim to clarabel.DefaultSettings by cvxpy (setattr per key; an unknown name raises
# TypeError "Clarabel: unrecognized solver setting"). Clarabel stalls now and then a little above
# 1e-10 (status AlmostSolved -> cvxpy "optimal_inaccurate", or InsufficientProgress -> SolverError),
# so solve() walks down this ladder and takes the first tolerance that reaches "Solved".
TOL_LADDER = (1e-10, 1e-9, 1e-8)
CLARABEL_OPTS = {"max_iter": 500}

# Rust stage statuses that carry a solution to compare ("almost_solved": reduced accuracy; the
# agreement tolerances below apply to it all the same). Anything else is a failure.
RUST_OK_STATUSES = ("solved", "almost_solved")

OBJ_RTOL = 1e-5  # |obj_py - obj_rust| <= OBJ_RTOL * max(1, |obj_rust|)
VAR_ATOL = 1e-4  # max abs difference of q and of Q entries
SELF_RTOL = 1e-6  # the Rust margin/logDet/objective vs numpy at the Rust (q, Q), rel. max(1, |obj|)
CONTAIN_TOL = 1e-7  # max_{|v|<=1} |q + Q v| <= 1 + CONTAIN_TOL at the cvxpy optimum


# --------------------------------------------------------------------------------------------
# Stage data and the cvxpy formulation
# --------------------------------------------------------------------------------------------


@dataclass
class MarginRow:
    sample: int
    offset: float
    linear: np.ndarray  # (m,)
    abs_integral: float
    h: float
    step_roots: np.ndarray  # (n, m, m)
    step_remainder: float

    @staticmethod
    def from_json(d: dict, m: int, where: str) -> "MarginRow":
        roots = d.get("stepRoots") or []
        step_roots = np.array(
            [np.asarray(r, dtype=float).reshape((m, m), order="F") for r in roots]
        ).reshape((-1, m, m))
        linear = np.asarray(d["linear"], dtype=float)
        assert linear.shape == (m,), f"{where}: linear has shape {linear.shape}, m={m}"
        return MarginRow(
            sample=int(d.get("sample", -1)),
            offset=float(d["offset"]),
            linear=linear,
            abs_integral=float(d.get("absIntegral", 0.0)),
            h=float(d.get("h", 0.0)),
            step_roots=step_roots,
            step_remainder=float(d.get("stepRemainder", 0.0)),
        )


@dataclass
class Stage:
    stage: str
    aircraft: str
    method: str
    m: int
    k: float
    margin_weight: float
    rows: list[MarginRow]
    solution: dict | None

    @property
    def label(self) -> str:
        return f"{self.stage}/{self.aircraft}/{self.method}"

    @property
    def n_steps(self) -> int:
        return sum(int(r.step_roots.shape[0]) for r in self.rows)

    @staticmethod
    def from_json(d: dict) -> "Stage":
        m = int(d["m"])
        where = f"{d.get('stage')}/{d.get('aircraft')}/{d.get('method')}"
        margins = d.get("margins")
        assert isinstance(margins, list) and margins, (
            f"{where}: no 'margins' list of margin rows in the export "
            f"(keys {sorted(d)}; an export in the old single-margin format?)"
        )
        rows = [MarginRow.from_json(r, m, f"{where}/row {i}") for i, r in enumerate(margins)]
        return Stage(
            stage=d["stage"],
            aircraft=str(d.get("aircraft", "?")),
            method=d["method"],
            m=m,
            k=float(d["k"]),
            margin_weight=float(d["marginWeight"]),
            rows=rows,
            solution=d.get("solution"),
        )


@dataclass
class Built:
    prob: cp.Problem
    q: cp.Variable
    Q: cp.Expression  # a variable, or r * I for scaledInitialSet
    lam: cp.Variable
    s: cp.Variable | None  # the least-margin variable (marginWeight != 0 only)
    margins: cp.Expression  # (rows,) vector of margin_i
    logdet: cp.Expression

    def min_margin(self) -> float:
        return float(np.min(np.asarray(self.margins.value, dtype=float)))


def build_problem(st: Stage) -> Built:
    """The stage problem in cvxpy, from the exported data only."""
    m = st.m
    n_rows = len(st.rows)
    offsets = np.array([r.offset for r in st.rows])
    L = np.vstack([r.linear for r in st.rows])  # (rows, m)
    abs_int = np.array([r.abs_integral for r in st.rows])
    q = cp.Variable(m, name="q")
    lam = cp.Variable(nonneg=True, name="lambda")
    if st.method == "scaledInitialSet":
        r = cp.Variable(nonneg=True, name="r")
        Q = r * np.eye(m)
        bounds = r * abs_int
        logdet = m * cp.log(r)
    elif st.method in ("matrixNorm", "exactSupport"):
        Qv = cp.Variable((m, m), PSD=True, name="Q")
        Q = Qv
        logdet = cp.log_det(Qv)
        if st.method == "matrixNorm":
            bounds = cp.lambda_max(Qv) * abs_int
        else:
            for i, r in enumerate(st.rows):
                assert r.step_roots.shape[0] > 0, (
                    f"{st.label}: exactSupport margin row {i} without stepRoots"
                )
            # sqrt(h_i) ||Q R||_F = w ||Q R^||_F with w = sqrt(h_i) ||R||_F, R^ = R / ||R||_F: the
            # roots' norms span orders of magnitude, and unit roots keep every cone's rows O(1)
            # (with the raw roots Clarabel's equilibration stalls on the real part I data).
            # vec(Q R^) = (R^' kron I) vec(Q) (column-major); one column (one SOC) per step, all
            # rows' steps side by side, then summed per row with the weights w. Zero roots add 0.
            units, row_of_step, weights = [], [], []
            for i, r in enumerate(st.rows):
                for R in r.step_roots:
                    c = float(np.linalg.norm(R, "fro"))
                    if c > 0.0:
                        units.append(R / c)
                        row_of_step.append(i)
                        weights.append(math.sqrt(r.h) * c)
            n_all = len(units)
            remainders = np.array([r.step_remainder for r in st.rows])
            if n_all == 0:
                bounds = remainders
            else:
                A = np.vstack([np.kron(R.T, np.eye(m)) for R in units])
                Y = cp.reshape(A @ cp.vec(Qv, order="F"), (m * m, n_all), order="F")
                W = np.zeros((n_rows, n_all))
                W[row_of_step, np.arange(n_all)] = weights
                bounds = W @ cp.norm(Y, 2, axis=0) + remainders
    else:
        raise ValueError(f"unknown method {st.method!r}")

    margins = offsets - L @ q - bounds
    z1m = np.zeros((1, m))
    lmi = cp.bmat(
        [
            [cp.reshape(1 - lam, (1, 1), order="F"), z1m, cp.reshape(q, (1, m), order="F")],
            [z1m.T, lam * np.eye(m), Q],
            [cp.reshape(q, (m, 1), order="F"), Q, np.eye(m)],
        ]
    )
    if st.margin_weight != 0.0:
        s = cp.Variable(nonneg=True, name="s")
        objective = st.margin_weight * s + st.k * logdet
        constraints = [margins >= s, lmi >> 0]
    else:
        s = None
        objective = st.k * logdet
        constraints = [margins >= 0, lmi >> 0]
    prob = cp.Problem(cp.Maximize(objective), constraints)
    return Built(prob, q, Q, lam, s, margins, logdet)


def solve(built: Built) -> float | None:
    """Solve with Clarabel at the tightest tolerance of TOL_LADDER that gives "Solved"; returns
    that tolerance, or None (prob.status then tells the last outcome)."""
    for tol in TOL_LADDER:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "Solution may be inaccurate"
                built.prob.solve(
                    solver=cp.CLARABEL,
                    tol_gap_abs=tol,
                    tol_gap_rel=tol,
                    tol_feas=tol,
                    **CLARABEL_OPTS,
                )
        except cp.error.SolverError:
            continue
        if built.prob.status == cp.OPTIMAL:
            return tol
    return None


# --------------------------------------------------------------------------------------------
# Independent numpy evaluation
# --------------------------------------------------------------------------------------------


def bound_np(st: Stage, row: MarginRow, Q: np.ndarray) -> float:
    if st.method in ("scaledInitialSet", "matrixNorm"):
        # Q = r I (scaledInitialSet) or PSD: the spectral norm is r, resp. lambda_max(Q).
        return float(np.linalg.norm(Q, 2)) * row.abs_integral
    return (
        float(sum(math.sqrt(row.h) * np.linalg.norm(Q @ R, "fro") for R in row.step_roots))
        + row.step_remainder
    )


def margins_np(st: Stage, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
    return np.array([r.offset - float(r.linear @ q) - bound_np(st, r, Q) for r in st.rows])


def margin_np(st: Stage, q: np.ndarray, Q: np.ndarray) -> float:
    """The least margin over the stage's rows."""
    return float(np.min(margins_np(st, q, Q)))


def logdet_np(Q: np.ndarray) -> float:
    sign, ld = np.linalg.slogdet(Q)
    return ld if sign > 0 else -math.inf


def objective_np(st: Stage, q: np.ndarray, Q: np.ndarray) -> float:
    return st.margin_weight * margin_np(st, q, Q) + st.k * logdet_np(Q)


def max_norm_on_ellipsoid(q: np.ndarray, Q: np.ndarray) -> float:
    """max_{|v| <= 1} |q + Q v| for symmetric Q, without any solver.

    With Q = U diag(s) U', c = U'q this is the trust-region problem max |c + s*v|^2 over the
    unit ball; by the S-lemma it equals min over mu > max s_i^2 of
        phi(mu) = |c|^2 + mu + sum_i (s_i c_i)^2 / (mu - s_i^2),
    a convex function of mu, so every mu gives an upper bound. It is minimised by golden-section
    search on mu = max s^2 + exp(t) (unimodal in t); the hard case sits at the left end.
    """
    Q = 0.5 * (Q + Q.T)
    s, U = np.linalg.eigh(Q)
    c = U.T @ q
    s2 = s * s
    b2 = (s * c) ** 2
    top = float(np.max(s2))
    c2 = float(c @ c)

    gap = top - s2  # >= 0, exactly 0 at the largest |s_i|

    def phi(t: float) -> float:
        e = math.exp(t)
        return c2 + top + e + float(np.sum(b2 / (gap + e)))

    lo, hi = -60.0, 10.0
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = phi(a), phi(b)
    for _ in range(200):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = phi(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = phi(b)
    upper = min(fa, fb, phi(lo))
    return math.sqrt(max(upper, 0.0))


def sampled_max_norm(q: np.ndarray, Q: np.ndarray, n: int = 200_000, seed: int = 1) -> float:
    """Lower bound of max_{|v|<=1} |q + Q v| by dense sampling of the unit sphere."""
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((n, q.size))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    _, U = np.linalg.eigh(0.5 * (Q + Q.T))
    v = np.vstack([v, U.T, -U.T])
    return float(np.max(np.linalg.norm(q + v @ Q.T, axis=1)))


# --------------------------------------------------------------------------------------------
# Comparison with an exported Rust optimum
# --------------------------------------------------------------------------------------------

TABLE_HEADER = (
    f"{'stage':<7} {'aircraft':<8} {'method':<16} {'rows':>4} {'status_r':<13} "
    f"{'obj_rust':>14} {'obj_py':>14} {'|dobj|':>9} {'max|dq|':>9} {'max|dQ|':>9} "
    f"{'margin_r':>10} {'margin_py':>10} {'it_r':>4} {'it_py':>5} {'tol_py':>6} "
    f"{'maxnorm_r':>12}"
)


def _row_prefix(st: Stage, status: object) -> str:
    return f"{st.stage:<7} {st.aircraft:<8} {st.method:<16} {len(st.rows):>4} {str(status):<13}"


def crosscheck_stage(st: Stage) -> tuple[str, list[str]]:
    """Solve one exported stage in cvxpy and compare with the Rust optimum.

    Returns (table row, list of failure messages)."""
    fails: list[str] = []
    sol = st.solution
    if not isinstance(sol, dict):
        return f"{_row_prefix(st, '-')} (no solution)", [
            f"{st.label}: no 'solution' object in the export"
        ]
    status_r = sol.get("status")

    built = build_problem(st)
    tol = solve(built)
    if status_r not in RUST_OK_STATUSES:
        py = (
            f"cvxpy/Clarabel: optimal, objective {float(built.prob.value):.10g}"
            if tol is not None
            else f"cvxpy/Clarabel: {built.prob.status!r}"
        )
        fails.append(
            f"{st.label}: Rust status is {status_r!r}, expected one of {RUST_OK_STATUSES} "
            f"(Rust objective {sol.get('objective')}, margin {sol.get('margin')}; {py})"
        )
        return f"{_row_prefix(st, status_r)} (no comparison; {py})", fails
    if tol is None:
        fails.append(
            f"{st.label}: cvxpy/Clarabel did not reach status {cp.OPTIMAL!r} at any tolerance "
            f"of {TOL_LADDER} (last status {built.prob.status!r})"
        )
        return f"{_row_prefix(st, status_r)} cvxpy: {built.prob.status}", fails
    stats = built.prob.solver_stats

    obj_py = float(built.prob.value)
    q_py = np.asarray(built.q.value, dtype=float)
    Q_py = np.asarray(built.Q.value, dtype=float)
    margin_py = built.min_margin()

    obj_r = float(sol["objective"]) if sol.get("objective") is not None else math.nan
    q_r = np.asarray(sol["q"], dtype=float)
    Q_r = np.asarray(sol["Q"], dtype=float)
    if q_r.shape != (st.m,) or Q_r.shape != (st.m, st.m):
        fails.append(f"{st.label}: Rust q/Q have shapes {q_r.shape}/{Q_r.shape}, m={st.m}")
        return f"{_row_prefix(st, status_r)} bad shapes", fails

    dobj = abs(obj_py - obj_r)
    dq = float(np.max(np.abs(q_py - q_r)))
    dQ = float(np.max(np.abs(Q_py - Q_r)))
    tol_obj = OBJ_RTOL * max(1.0, abs(obj_r))
    if not dobj <= tol_obj:
        fails.append(
            f"{st.label} (Rust status {status_r}): objective differs: rust {obj_r:.10g}, "
            f"cvxpy {obj_py:.10g}, |diff| {dobj:.3e} > {tol_obj:.3e} (rust margin "
            f"{sol.get('margin')}, logDet {sol.get('logDet')}; cvxpy margin {margin_py:.10g}, "
            f"logDet {float(built.logdet.value):.10g})"
        )
    if not dq <= VAR_ATOL:
        fails.append(
            f"{st.label} (Rust status {status_r}): q differs by {dq:.3e} > {VAR_ATOL:g}: rust "
            f"{q_r.tolist()}, cvxpy {q_py.tolist()}"
        )
    if not dQ <= VAR_ATOL:
        fails.append(
            f"{st.label} (Rust status {status_r}): Q differs by {dQ:.3e} > {VAR_ATOL:g}:\n"
            f"rust\n{Q_r}\ncvxpy\n{Q_py}"
        )

    # The Rust solution itself, evaluated in numpy: its reported numbers must be those of its
    # (q, Q), and E(q, Q^2) must lie in the unit ball.
    Q_rs = 0.5 * (Q_r + Q_r.T)
    self_tol = SELF_RTOL * max(1.0, abs(obj_r))
    for name, reported, value in (
        ("margin", sol.get("margin"), margin_np(st, q_r, Q_rs)),
        ("logDet", sol.get("logDet"), logdet_np(Q_rs)),
        ("objective", sol.get("objective"), objective_np(st, q_r, Q_rs)),
    ):
        if reported is None:
            fails.append(f"{st.label}: Rust solution has no {name}")
            continue
        if not abs(float(reported) - value) <= self_tol:
            fails.append(
                f"{st.label}: Rust reports {name} {float(reported):.10g} but its (q, Q) give "
                f"{value:.10g} (|diff| {abs(float(reported) - value):.3e} > {self_tol:.1e})"
            )
    if not np.allclose(Q_r, Q_r.T, atol=1e-9):
        fails.append(f"{st.label}: Rust Q is not symmetric:\n{Q_r}")
    if st.method == "scaledInitialSet":
        r_r = float(np.mean(np.diag(Q_r)))
        if not np.abs(Q_r - r_r * np.eye(st.m)).max() <= 1e-9:
            fails.append(f"{st.label}: Rust Q is not a multiple of I:\n{Q_r}")
    if np.min(np.linalg.eigvalsh(Q_rs)) < -1e-9:
        fails.append(f"{st.label}: Rust Q is not PSD: eigenvalues {np.linalg.eigvalsh(Q_rs)}")
    maxnorm_r = max_norm_on_ellipsoid(q_r, Q_rs)
    if not maxnorm_r <= 1.0 + 1e-6:
        fails.append(
            f"{st.label}: Rust E(q, Q^2) leaves the unit ball: max |q + Q v| = {maxnorm_r:.10g}"
        )
    margin_r = margin_np(st, q_r, Q_rs)
    if not margin_r >= -1e-6:
        worst = int(np.argmin(margins_np(st, q_r, Q_rs)))
        fails.append(
            f"{st.label} (Rust status {status_r}): Rust least margin {margin_r:.6e} < -1e-6 "
            f"(row {worst}, sample {st.rows[worst].sample}; reported {sol.get('margin')}; "
            f"cvxpy least margin {margin_py:.6e})"
        )

    row = (
        f"{_row_prefix(st, status_r)} {obj_r:>14.8f} {obj_py:>14.8f} "
        f"{dobj:>9.2e} {dq:>9.2e} {dQ:>9.2e} {margin_r:>10.3e} {margin_py:>10.3e} "
        f"{str(sol.get('iterations', '-')):>4} {stats.num_iters:>5} {tol:>6.0e} "
        f"{maxnorm_r:>12.9f}"
    )
    return row, fails


def reachguard_bin() -> Path:
    return Path(os.environ.get("REACHGUARD_BIN", REPO / "target" / "release" / "reachguard"))


def scenario_path() -> Path:
    return Path(
        os.environ.get("REACHGUARD_SCENARIO", REPO / "scenarios" / "quadrotor-pair.json")
    )


@pytest.mark.parametrize("method", METHODS)
def test_rust_export_matches_cvxpy(method: str, tmp_path: Path) -> None:
    exe = reachguard_bin()
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        pytest.fail(
            f"reachguard binary not found or not executable at {exe}: build it with "
            f"`cargo build --release` or point REACHGUARD_BIN at it",
            pytrace=False,
        )
    scenario = scenario_path()
    out = tmp_path / f"problems-{method}.json"
    cmd = [str(exe), "solve", str(scenario), "--method", method, "--export-problems", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.fail(
            f"`{' '.join(cmd)}` exited with {proc.returncode}\n--- stderr ---\n"
            f"{proc.stderr[-4000:]}\n--- stdout ---\n{proc.stdout[-2000:]}",
            pytrace=False,
        )
    if not out.is_file():
        pytest.fail(f"`{' '.join(cmd)}` succeeded but wrote no {out}", pytrace=False)
    export = json.loads(out.read_text())
    stages = [Stage.from_json(d) for d in export.get("stages", [])]
    assert stages, f"{out}: export has no stages"

    fails: list[str] = []
    rows = []
    for st in stages:
        if st.method != method:
            fails.append(f"{st.label}: stage method {st.method!r} but --method {method}")
        row, f = crosscheck_stage(st)
        rows.append(row)
        fails.extend(f)
    print(f"\n[{method}] {scenario.name}: {len(stages)} stage(s)\n{TABLE_HEADER}")
    print("\n".join(rows))
    assert not fails, f"{len(fails)} mismatch(es) for --method {method}:\n" + "\n".join(fails)


# --------------------------------------------------------------------------------------------
# The cvxpy formulation itself, on synthetic data (no binary needed)
# --------------------------------------------------------------------------------------------

# Step counts of the synthetic rows (the real exports have 80..200 steps per row).
SYNTH_STEPS = (160, 107, 81)


def synthetic_export(
    seed: int = 0,
    n_rows: int = 1,
    m: int = 3,
    h: float = 0.025,
    remainder: float = 1e-9,
) -> dict:
    """A hand-made, well-posed export (no Rust solutions): per method one part I stage and two
    part II stages, one whose margin constraints are all slack (optimum: the unit ball itself, a
    degenerate point for an interior-point method) and one where some bind. Each stage has
    n_rows margin rows with their own direction, offset and step roots.

    The step roots of a row are random PSD matrices scaled so that sum_k sqrt(h) ||R_k||_F = 1,
    and absIntegral = 1 + stepRemainder. For every Q with |Q|_2 <= 1 this nests the bounds up to
    (1 - |Q|_2) * stepRemainder: for Q = r I, r absIntegral = lambda_max(Q) absIntegral, and
    lambda_max(Q) absIntegral >= sum_k sqrt(h) ||Q R_k||_F + stepRemainder - (1 - |Q|_2) rem;
    so with a tiny remainder (the default, as in the Rust exports) the optima are nested too."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_rows):
        roots = []
        for _ in range(SYNTH_STEPS[i % len(SYNTH_STEPS)]):
            G = rng.standard_normal((m, m))
            roots.append(G @ G.T + 0.1 * np.eye(m))
        roots = np.array(roots)
        roots /= sum(math.sqrt(h) * np.linalg.norm(R, "fro") for R in roots)
        u = rng.standard_normal(m)
        rows.append(
            {
                "sample": 40 * i + 80,
                "linear": (0.6 * u / np.linalg.norm(u)).tolist(),
                "absIntegral": 1.0 + remainder,
                "h": h,
                "stepRoots": [R.reshape(-1, order="F").tolist() for R in roots],
                "stepRemainder": remainder,
            }
        )

    stages = []
    for name, mw, k, offsets in (
        ("partI", 1.0, 0.2, [2.0, 1.7, 1.9]),
        ("partII", 0.0, 1.0, [2.0, 2.1, 2.2]),  # all slack: Q = I, q = 0
        ("partII", 0.0, 1.0, [0.5, 0.6, 0.8]),  # the ball violates every row: some bind
    ):
        for method in METHODS:
            stages.append(
                {
                    "stage": name,
                    "aircraft": "B",
                    "method": method,
                    "m": m,
                    "k": k,
                    "marginWeight": mw,
                    "margins": [
                        dict(row, offset=offsets[i % len(offsets)]) for i, row in enumerate(rows)
                    ],
                }
            )
    return {"stages": stages}


@pytest.mark.parametrize("seed,n_rows", [(0, 1), (1, 1), (0, 3), (1, 3), (2, 3)])
def test_cvxpy_formulation_on_synthetic_data(seed: int, n_rows: int) -> None:
    export = synthetic_export(seed, n_rows)
    stages = [Stage.from_json(d) for d in export["stages"]]
    fails: list[str] = []
    results: dict[tuple[str, float], dict[str, float]] = {}
    print(
        f"\n[seed {seed}, {n_rows} row(s)]\n{'stage':<7} {'offset0':>7} {'method':<16} "
        f"{'objective':>12} {'margin':>10} {'binding':>7} {'logdet':>10} {'maxnorm':>12} "
        f"{'sampled':>12} {'it':>3} {'tol':>6}"
    )
    for st in stages:
        b = build_problem(st)
        tol = solve(b)
        if tol is None:
            fails.append(f"{st.label}: status {b.prob.status} at every tolerance of {TOL_LADDER}")
            continue
        q = np.asarray(b.q.value, dtype=float)
        Q = np.asarray(b.Q.value, dtype=float)
        obj = float(b.prob.value)
        # Q symmetric PSD (scaledInitialSet: a multiple of I).
        if not np.allclose(Q, Q.T, atol=1e-12):
            fails.append(f"{st.label}: Q not symmetric\n{Q}")
        if np.min(np.linalg.eigvalsh(Q)) <= 0:
            fails.append(f"{st.label}: Q not positive definite\n{Q}")
        # cvxpy's expressions agree with direct numpy evaluation, row by row.
        mgs_cv = np.asarray(b.margins.value, dtype=float)
        mgs_np = margins_np(st, q, Q)
        if not np.max(np.abs(mgs_cv - mgs_np)) <= 1e-8 * max(1.0, float(np.max(np.abs(mgs_np)))):
            fails.append(f"{st.label}: cvxpy margins {mgs_cv} vs numpy {mgs_np}")
        for name, cv, nv in (
            ("logdet", float(b.logdet.value), logdet_np(Q)),
            ("objective", obj, objective_np(st, q, Q)),
        ):
            if not abs(cv - nv) <= 1e-8 * max(1.0, abs(nv)):
                fails.append(f"{st.label}: cvxpy {name} {cv:.12g} vs numpy {nv:.12g}")
        mg = float(np.min(mgs_np))
        if mg < -1e-8:
            fails.append(f"{st.label}: least margin {mg:.3e} < 0 (margins {mgs_np})")
        if b.s is not None and not abs(float(b.s.value) - mg) <= 1e-7:
            fails.append(f"{st.label}: s = {float(b.s.value):.12g} but least margin {mg:.12g}")
        binding = int(np.sum(mgs_np <= 1e-6))
        # Containment, checked without the LMI: the S-lemma bound is an upper bound, dense
        # sampling a lower one; they must bracket the true maximum and it must be <= 1.
        mx = max_norm_on_ellipsoid(q, Q)
        smp = sampled_max_norm(q, Q)
        if not mx <= 1.0 + CONTAIN_TOL:
            fails.append(f"{st.label}: max |q + Q v| = {mx:.12g} > 1 + {CONTAIN_TOL:g}")
        if not smp <= mx + 1e-9 or not mx - smp <= 1e-3:
            fails.append(f"{st.label}: sampled max {smp:.12g} vs S-lemma bound {mx:.12g}")
        # Maximising log det pushes the ellipsoid against the ball: containment is tight.
        if not mx >= 1.0 - 1e-6:
            fails.append(f"{st.label}: containment not tight at the optimum: {mx:.12g}")
        offset0 = st.rows[0].offset
        results.setdefault((st.stage, offset0), {})[st.method] = obj
        print(
            f"{st.stage:<7} {offset0:>7.2f} {st.method:<16} {obj:>12.8f} {mg:>10.6f} "
            f"{binding:>7} {logdet_np(Q):>10.6f} {mx:>12.9f} {smp:>12.9f} "
            f"{b.prob.solver_stats.num_iters:>3} {tol:>6.0e}"
        )
        # Part II with slack margin constraints: the largest ellipsoid in the ball is the ball.
        if st.stage == "partII" and mg > 1e-3:
            if not (np.abs(q).max() <= 1e-6 and np.abs(Q - np.eye(st.m)).max() <= 1e-6):
                fails.append(f"{st.label}: slack part II optimum is not the ball: q={q}, Q={Q}")
        if st.stage == "partII" and offset0 < 1.0 and not abs(mg) <= 1e-7:
            fails.append(f"{st.label}: binding part II has least margin {mg:.3e}, expected 0")

    # Nested bounds (see synthetic_export) give nested optima.
    for key, objs in results.items():
        if len(objs) == 3:
            a, b_, c = objs["scaledInitialSet"], objs["matrixNorm"], objs["exactSupport"]
            if not (a <= b_ + 1e-7 and b_ <= c + 1e-7):
                fails.append(f"{key}: optima not nested: scaled {a}, matrixNorm {b_}, exact {c}")
    assert not fails, "\n".join(fails)


def test_step_remainder_enters_exact_support_bound() -> None:
    """stepRemainder is part of the exactSupport bound: with a remainder of 0.1 on one of three
    rows of a binding part II stage, the optimum's least margin (numpy, remainder included) is 0,
    and it is tighter than the same stage without the remainder."""
    d = synthetic_export(seed=4, n_rows=3)["stages"][8]  # partII, binding, exactSupport
    assert d["stage"] == "partII" and d["method"] == "exactSupport"
    with_rem = json.loads(json.dumps(d))
    with_rem["margins"][0]["stepRemainder"] = 0.1
    logdets = []
    for data in (d, with_rem):
        st = Stage.from_json(data)
        b = build_problem(st)
        assert solve(b) is not None, b.prob.status
        q = np.asarray(b.q.value, dtype=float)
        Q = np.asarray(b.Q.value, dtype=float)
        mg = margins_np(st, q, Q)
        assert abs(float(np.min(mg))) <= 1e-7, mg
        assert np.max(np.abs(np.asarray(b.margins.value) - mg)) <= 1e-8, (b.margins.value, mg)
        logdets.append(logdet_np(Q))
    assert logdets[1] < logdets[0] - 1e-3, logdets


def _with_solution(d: dict, q: np.ndarray, Q: np.ndarray, status: str = "solved") -> Stage:
    """The stage d with a Rust-like solution at (q, Q), its numbers evaluated from d's data."""
    st = Stage.from_json(d)
    s = dict(d)
    s["solution"] = {
        "status": status,
        "objective": objective_np(st, q, Q),
        "q": q.tolist(),
        "Q": Q.tolist(),
        "logDet": logdet_np(Q),
        "margin": margin_np(st, q, Q),
        "iterations": 0,
    }
    return Stage.from_json(s)


def _cvxpy_optimum(d: dict) -> tuple[np.ndarray, np.ndarray]:
    b = build_problem(Stage.from_json(d))
    assert solve(b) is not None, b.prob.status
    Q = np.asarray(b.Q.value, dtype=float)
    return np.asarray(b.q.value, dtype=float), 0.5 * (Q + Q.T)


def test_crosscheck_detects_mismatch() -> None:
    """The comparison passes on a solution that is the cvxpy optimum (status solved or
    almost_solved) and fails on a perturbed one or on any other Rust status, so the
    binary-driven test cannot pass vacuously."""
    d = synthetic_export(seed=3, n_rows=3)["stages"][2]  # partI exactSupport
    assert d["stage"] == "partI" and d["method"] == "exactSupport"
    q, Q = _cvxpy_optimum(d)

    for status in RUST_OK_STATUSES:
        _, fails = crosscheck_stage(_with_solution(d, q, Q, status))
        assert not fails, "\n".join(fails)
    _, fails = crosscheck_stage(_with_solution(d, q, 0.99 * Q))
    assert any("objective differs" in f for f in fails), fails
    assert any("Q differs" in f for f in fails), fails
    for status in ("infeasible", "max_iterations"):
        _, fails = crosscheck_stage(_with_solution(d, q, Q, status))
        assert len(fails) == 1 and f"Rust status is {status!r}" in fails[0], fails

    # Reported numbers that are not those of the data: the least row's offset moved by 1e-3
    # after the solution was evaluated.
    st = _with_solution(d, q, Q)
    worst = int(np.argmin(margins_np(st, q, Q)))
    st.rows[worst].offset -= 1e-3
    _, fails = crosscheck_stage(st)
    assert any("Rust reports margin" in f for f in fails), fails
    assert any("objective differs" in f for f in fails), fails

    # A Rust (q, Q) that violates a margin row by 1e-5 (its numbers consistent with the data):
    # the binding row of a part II stage tightened by 1e-5 under the same solution.
    d2 = synthetic_export(seed=3, n_rows=3)["stages"][8]  # partII binding exactSupport
    assert d2["stage"] == "partII" and d2["method"] == "exactSupport"
    q2, Q2 = _cvxpy_optimum(d2)
    worst = int(np.argmin(margins_np(Stage.from_json(d2), q2, Q2)))
    d2 = json.loads(json.dumps(d2))
    d2["margins"][worst]["offset"] -= 1e-5
    _, fails = crosscheck_stage(_with_solution(d2, q2, Q2, "almost_solved"))
    assert any("least margin" in f and "< -1e-6" in f for f in fails), fails
