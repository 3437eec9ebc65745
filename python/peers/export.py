#!/usr/bin/env python3
"""Problem data for the peers, exported by the engine itself (`reachguard reach`).

    python python/peers/export.py SCENARIO [--aircraft A] [--samples N] [--directions D]
                                  [--out OUT.json]

Runs `reachguard reach -` on the scenario (or on a copy with fewer samples / directions, so the
engine and the peer always work on the identical grid and directions) and extracts, for one
aircraft, everything a peer needs, in the engine's *deviation* coordinates (state minus the
steady trim trajectory x*(t) = trimState + t * trimRate, input minus trimInput):

    a, b            the LTI deviation dynamics  x' = a x + b u   (model.a, model.b)
    x0, X0          initial set E(x0, X0): x0 = initialSet.center - trimState
    p, P            control set E(p, P):     p = controlSet.center - trimInput
    times           the sample times t_k = k * horizon / samples (samples + 1 of them)
    l0              the initial directions (goodCurves at sample 0), one row per direction; with
                    the default `directions.anchor = "end"` these are e^{A'T} l, normalised
    goodCurves      l(t_k) per direction and sample (normalised), [direction][sample][state]
    trimState, trimRate, trimInput, and the engine's version

With --out the data go to a JSON file (the engine's own external/internal shapes are not
included: they are the engine's result, not the problem); without it a one-line summary is
printed. The functions are what the benchmark scripts import: `reach_problem()` returns an
`AircraftProblem` that also holds the engine's centres and external/internal shapes.

Environment: REACHGUARD_BIN (default <repo>/target/release/reachguard).
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

try:
    import numpy as np
except ImportError:  # pragma: no cover - reported as a clear error by the scripts
    np = None  # type: ignore[assignment]

REPO = Path(__file__).resolve().parents[2]


class BenchError(Exception):
    """An error to report in one line (missing binary or package, engine failure)."""


def need_numpy() -> None:
    if np is None:
        raise BenchError(missing_package_message("numpy"))


def missing_package_message(name: str) -> str:
    return (
        f"Python package {name!r} is not installed in {sys.executable}: create the bench venv "
        f"with `python3 -m venv .venv-bench && .venv-bench/bin/pip install -r "
        f"python/requirements-bench.txt` and run the script with .venv-bench/bin/python"
    )


def machine() -> dict:
    """What the timings ran on."""
    import platform

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = round(int(line.split()[1]) / 1024**2, 1)
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gib": mem,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
    }


def engine_bin() -> Path:
    exe = Path(os.environ.get("REACHGUARD_BIN", REPO / "target" / "release" / "reachguard"))
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        raise BenchError(
            f"reachguard binary not found or not executable at {exe}: build it with "
            f"`cargo build --release` or point REACHGUARD_BIN at it"
        )
    return exe


def run_engine(args: list[str], stdin: bytes | None = None, timeout: float = 1200) -> tuple[bytes, float]:
    """Run the CLI; returns (stdout, wall seconds of the process). Raises BenchError on failure."""
    cmd = [str(engine_bin())] + args
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, input=stdin, capture_output=True, timeout=timeout)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise BenchError(
            f"`{' '.join(cmd)}` exited with {proc.returncode}: "
            f"{proc.stderr.decode(errors='replace').strip()[-2000:]}"
        )
    return proc.stdout, wall


def load_scenario(path: str | Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise BenchError(f"scenario {path} not found") from None


def reduced_scenario(
    scenario: dict, samples: int | None = None, directions: int | None = None
) -> dict:
    """A copy with `samples` sample intervals and `directions` default directions (anchor kept).
    The horizon and substeps are kept, so the step grows when the samples shrink."""
    sc = copy.deepcopy(scenario)
    if samples is not None:
        sc["samples"] = int(samples)
    if directions is not None:
        d = dict(sc.get("directions") or {})
        d.pop("vectors", None)
        d["count"] = int(directions)
        sc["directions"] = d
    return sc


def reach(scenario: dict) -> tuple[dict, float]:
    """`reachguard reach -` on the scenario object; returns (result, process wall seconds)."""
    out, wall = run_engine(["reach", "-"], stdin=json.dumps(scenario).encode())
    return json.loads(out), wall


@dataclass
class AircraftProblem:
    """One aircraft's reach problem in deviation coordinates, and the engine's result for it."""

    scenario: str
    name: str
    kind: str
    a: "np.ndarray"  # (n, n)
    b: "np.ndarray"  # (n, m)
    x0: "np.ndarray"  # (n,) deviation centre of the initial set
    X0: "np.ndarray"  # (n, n)
    p: "np.ndarray"  # (m,) deviation centre of the control set
    P: "np.ndarray"  # (m, m)
    times: "np.ndarray"  # (K,)
    horizon: float
    samples: int
    substeps: int
    trim_state: "np.ndarray"
    trim_rate: "np.ndarray"
    trim_input: "np.ndarray"
    good_curves: "np.ndarray"  # (D, K, n), as the engine reports them (unit vectors)
    centers_world: "np.ndarray"  # (K, n)
    external: "np.ndarray"  # (D, K, n, n)
    internal: "np.ndarray"  # (D, K, n, n)
    engine: str = ""
    reach_process_s: float = 0.0
    scenario_json: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return int(self.a.shape[0])

    @property
    def m(self) -> int:
        return int(self.b.shape[1])

    @property
    def directions(self) -> int:
        return int(self.good_curves.shape[0])

    @property
    def l0(self) -> "np.ndarray":
        """(D, n) initial directions: the good curves at sample 0."""
        return self.good_curves[:, 0, :]

    def trim_at(self, t: "np.ndarray") -> "np.ndarray":
        return self.trim_state[None, :] + np.asarray(t)[:, None] * self.trim_rate[None, :]

    @property
    def centers_dev(self) -> "np.ndarray":
        """The engine's centres in deviation coordinates (world minus the trim trajectory)."""
        return self.centers_world - self.trim_at(self.times)

    def problem_json(self) -> dict:
        """What a peer needs (no engine results but the directions), as JSON-ready lists."""
        return {
            "scenario": self.scenario,
            "aircraft": self.name,
            "kind": self.kind,
            "engine": self.engine,
            "coordinates": "deviation from the trim trajectory x*(t) = trimState + t*trimRate; "
            "inputs minus trimInput",
            "a": self.a.tolist(),
            "b": self.b.tolist(),
            "x0": self.x0.tolist(),
            "X0": self.X0.tolist(),
            "p": self.p.tolist(),
            "P": self.P.tolist(),
            "horizon": self.horizon,
            "samples": self.samples,
            "substeps": self.substeps,
            "times": self.times.tolist(),
            "l0": self.l0.tolist(),
            "goodCurves": self.good_curves.tolist(),
            "trimState": self.trim_state.tolist(),
            "trimRate": self.trim_rate.tolist(),
            "trimInput": self.trim_input.tolist(),
        }


def problem_from_result(result: dict, scenario: dict, aircraft: str) -> AircraftProblem:
    need_numpy()
    names = [a["name"] for a in result["aircraft"]]
    if aircraft not in names:
        raise BenchError(f"no aircraft {aircraft!r} in the result (have {names})")
    a = result["aircraft"][names.index(aircraft)]
    if a.get("disturbance"):
        raise BenchError(f"aircraft {aircraft}: disturbances are not handled by the peer scripts")
    model = a["model"]
    n = int(a["stateDim"])
    d = int(a["directionCount"])
    times = np.asarray(result["times"], dtype=float)
    k = times.size
    A = np.asarray(model["a"], dtype=float)
    B = np.asarray(model["b"], dtype=float)
    trim_state = np.asarray(model["trimState"], dtype=float)
    trim_rate = np.asarray(model["trimRate"], dtype=float)
    trim_input = np.asarray(model["trimInput"], dtype=float)
    layout = result.get("layout", "")
    if "column-major" not in layout or "[direction][sample][n*n]" not in layout:
        raise BenchError(f"unexpected layout of the reach result: {layout!r}")

    def shapes(key: str) -> np.ndarray:
        flat = np.asarray(a[key], dtype=float)
        # [direction][sample][n*n], each column-major: reshape then transpose the last two axes.
        return flat.reshape(d, k, n, n).transpose(0, 1, 3, 2).copy()

    return AircraftProblem(
        scenario=str(result.get("scenario", scenario.get("name", "?"))),
        name=aircraft,
        kind=str(model.get("kind", "?")),
        a=A,
        b=B,
        x0=np.asarray(a["initialSet"]["center"], dtype=float) - trim_state,
        X0=np.asarray(a["initialSet"]["shape"], dtype=float),
        p=np.asarray(a["controlSet"]["center"], dtype=float) - trim_input,
        P=np.asarray(a["controlSet"]["shape"], dtype=float),
        times=times,
        horizon=float(scenario["horizon"]),
        samples=int(scenario["samples"]),
        substeps=int(scenario.get("substeps", 1)),
        trim_state=trim_state,
        trim_rate=trim_rate,
        trim_input=trim_input,
        good_curves=np.asarray(a["goodCurves"], dtype=float).reshape(d, k, n),
        centers_world=np.asarray(a["centers"], dtype=float).reshape(k, n),
        external=shapes("external"),
        internal=shapes("internal"),
        engine=str(result.get("engine", "")),
        scenario_json=scenario,
    )


def reach_problem(
    scenario_path: str | Path,
    aircraft: str = "A",
    samples: int | None = None,
    directions: int | None = None,
) -> AircraftProblem:
    """Run the engine on the (possibly reduced) scenario and return the aircraft's problem."""
    sc = reduced_scenario(load_scenario(scenario_path), samples, directions)
    result, wall = reach(sc)
    prob = problem_from_result(result, sc, aircraft)
    prob.reach_process_s = wall
    return prob


def main(argv: list[str]) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--aircraft", default="A")
    ap.add_argument("--samples", type=int)
    ap.add_argument("--directions", type=int)
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    try:
        prob = reach_problem(args.scenario, args.aircraft, args.samples, args.directions)
    except BenchError as e:
        print(f"export: {e}", file=sys.stderr)
        return 2
    if args.out:
        Path(args.out).write_text(json.dumps(prob.problem_json()))
    print(
        f"{prob.scenario}/{prob.name} ({prob.kind}): n={prob.n} m={prob.m} "
        f"samples={prob.samples} (+1 times) substeps={prob.substeps} directions={prob.directions} "
        f"horizon={prob.horizon} s; engine {prob.engine}"
        + (f"; wrote {args.out}" if args.out else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
