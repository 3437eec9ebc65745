#!/usr/bin/env python3
"""reachguard's Python host demo: the reach tubes of a scenario in an interactive viser scene.

    python demo/viser_host.py scenarios/quadrotor-pair.json [--port 8080] [--host 127.0.0.1]
        [--stride 10]

The engine runs as the native CLI (``reachguard draw FILE|- --solve``): the binary comes from
$REACHGUARD_BIN, else <repo>/target/release/reachguard. Python never re-implements engine maths;
it only turns the projected shape matrices and outlines the engine prints into meshes (an
eigen-decomposition scales a unit icosphere) and lays them out in world coordinates.

Scenes with three drawing axes (the quadrotors: x, y, z) show ellipsoids; scenes with two (the
fixed-wing pair's longitudinal x-z plane) use time as the third, labelled axis: the outer outlines
are lofted along time into a tube and the inner ellipses are thin discs at their times.

The module is importable: ``Demo(path).start()``, ``Demo.update(separation=..., k=...,
method=...)``, ``Demo.count_meshes()`` and ``Demo.stop()`` are what the tests use.
"""

from __future__ import annotations

import argparse
import collections
import copy
import importlib.util
import json
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

REQUIREMENTS_HINT = (
    "run it with the venv's Python after `bash scripts/python-env.sh` (.venv/bin/python), or"
    " `pip install -r demo/requirements.txt`"
)
try:
    import numpy as np
except ModuleNotFoundError as missing:  # run with a Python that lacks the demo's packages
    if __name__ == "__main__":
        print(
            f"reachguard demo: Python package {missing.name!r} is missing: {REQUIREMENTS_HINT}",
            file=sys.stderr,
        )
        sys.exit(1)
    raise

REPO = Path(__file__).resolve().parent.parent
METHODS = ("scaledInitialSet", "matrixNorm", "exactSupport")
VIEWS = ("before", "after")
MESH_KINDS = ("outer", "inner")
# Colour per aircraft in scenario order (A red, B blue, then matplotlib's next tab10 colours).
PALETTE = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
CERTIFIED_COLOUR = "#2ca02c"
VIOLATED_COLOUR = "#ff7f0e"
OUTER_OPACITY = 0.16
INNER_OPACITY = None  # opaque: drawn before the transparent outer sets, so it shows through them
ENGINE_TIMEOUT_S = 300.0


# ----------------------------------------------------------------------------------------------
# The engine


class EngineMissing(Exception):
    """The reachguard binary is not where the demo looks for it."""


class EngineError(Exception):
    """The engine refused the input or failed (exit 2, 3 or 4 with a JSON ``{code, message,
    path}`` on stderr), or printed no JSON."""

    def __init__(self, code: str, message: str, path: str = "") -> None:
        super().__init__(f"{code}: {message}")
        self.code, self.message, self.path = code, message, path

    def describe(self) -> str:
        """One line naming the engine's error code and the field path, for people."""
        where = f" at '{self.path}'" if self.path else ""
        return f"[{self.code}]{where}: {self.message}"


def engine_binary() -> Path:
    """The CLI to run: $REACHGUARD_BIN, else the release build in this repository."""
    configured = os.environ.get("REACHGUARD_BIN")
    binary = Path(configured) if configured else REPO / "target" / "release" / "reachguard"
    if not (binary.is_file() and os.access(binary, os.X_OK)):
        raise EngineMissing(
            f"reachguard binary not found at {binary}: run `cargo build --release --bin reachguard`"
            " (or set REACHGUARD_BIN)"
        )
    return binary


def run_draw(source: str | Path, *, stride: int, stdin_json: str | None = None) -> dict[str, Any]:
    """Run ``reachguard draw`` with the synthesis and return its JSON.

    ``source`` is a file path, or ``"-"`` with ``stdin_json`` piped in (the GUI's edited
    scenario). The engine's own validation errors come back as :class:`EngineError`.
    """
    command = [str(engine_binary()), "draw", str(source), "--solve", "--stride", str(stride)]
    done = subprocess.run(
        command, input=stdin_json, capture_output=True, text=True, timeout=ENGINE_TIMEOUT_S
    )
    if done.returncode != 0:
        raise _engine_failure(done.returncode, done.stderr)
    try:
        return json.loads(done.stdout)
    except json.JSONDecodeError as e:
        raise EngineError("engine_output", f"the engine printed no JSON ({e})") from None


def _engine_failure(returncode: int, stderr: str) -> EngineError:
    """The engine's JSON error when it printed one, else the tail of what it printed."""
    text = stderr.strip()
    try:
        error = json.loads(text.splitlines()[-1]) if text else None
    except json.JSONDecodeError:
        error = None
    if isinstance(error, dict) and "code" in error:
        return EngineError(
            str(error["code"]), str(error.get("message", "")), str(error.get("path", ""))
        )
    return EngineError("engine_failed", f"exit status {returncode}: {text[-500:] or 'no message'}")


def edited_scenario(scenario: dict[str, Any], settings: Settings) -> dict[str, Any]:
    """A copy of the scenario with the GUI's separation, synthesis.k and synthesis.method."""
    edited = copy.deepcopy(scenario)
    edited["separation"] = settings.separation
    synthesis = dict(edited.get("synthesis") or {})
    synthesis["k"] = settings.k
    synthesis["method"] = settings.method
    edited["synthesis"] = synthesis
    return edited


@dataclass(frozen=True)
class Settings:
    """What the GUI can change about the scenario before re-running the engine."""

    separation: float
    k: float
    method: str

    @staticmethod
    def of(scenario: dict[str, Any]) -> Settings:
        """The scenario's own values, with the engine's documented defaults (k 1, exactSupport)."""
        synthesis = scenario.get("synthesis") or {}
        return Settings(
            float(scenario.get("separation", 0.0)),
            float(synthesis.get("k", 1.0)),
            str(synthesis.get("method", "exactSupport")),
        )


# ----------------------------------------------------------------------------------------------
# Geometry: drawing only (meshes from the engine's shape matrices and outlines)


def hex_rgb(colour: str) -> tuple[int, int, int]:
    """``#rrggbb`` as an (r, g, b) tuple of ints."""
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


def darker(rgb: tuple[int, int, int], factor: float = 0.65) -> tuple[int, int, int]:
    """The same hue, darker: inner sets are drawn darker than the outer ones."""
    return tuple(int(c * factor) for c in rgb)  # type: ignore[return-value]


def _unit_icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a unit icosphere (trimesh comes with viser)."""
    from trimesh.creation import icosphere

    sphere = icosphere(subdivisions=subdivisions, radius=1.0)
    return np.asarray(sphere.vertices, float), np.asarray(sphere.faces, np.uint32)


UNIT_SPHERE = _unit_icosphere(2)  # 162 vertices, 320 faces: smooth enough, small messages


def ellipsoid_mesh(centre: np.ndarray, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The surface {c + x : x' M^-1 x = 1} as (vertices, faces), M symmetric PSD 3x3.

    M = V diag(w) V' gives the semi-axes sqrt(w) along V's columns. Tiny negative eigenvalues
    (rounding in a degenerate set) are clipped to 0, which draws the set flat, as it is.
    """
    w, v = np.linalg.eigh(0.5 * (shape + shape.T))
    radii = np.sqrt(np.clip(w, 0.0, None))
    unit, faces = UNIT_SPHERE
    return centre + (unit * radii) @ v.T, faces


def ellipse_outline(centre: np.ndarray, shape: np.ndarray, points: int) -> np.ndarray:
    """``points`` points on the boundary of the 2-D ellipse {c + x : x' M^-1 x <= 1}."""
    w, v = np.linalg.eigh(0.5 * (shape + shape.T))
    angles = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return centre + (circle * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def loft(loop_a: np.ndarray, loop_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A band of triangles joining two closed loops of equally many 3-D points."""
    n = len(loop_a)
    i = np.arange(n)
    j = (i + 1) % n
    # Vertex k of loop_a is k, of loop_b is n + k; two triangles per quad.
    faces = np.concatenate(
        [np.stack([i, j, n + i], axis=1), np.stack([j, n + j, n + i], axis=1)]
    ).astype(np.uint32)
    return np.concatenate([loop_a, loop_b]), faces


def disc(loop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A flat fan of triangles filling a closed convex loop of 3-D points (around its mean)."""
    n = len(loop)
    i = np.arange(n)
    faces = np.stack([np.full(n, n), i, (i + 1) % n], axis=1).astype(np.uint32)
    return np.concatenate([loop, loop.mean(axis=0, keepdims=True)]), faces


def interpolate_centre(times: np.ndarray, centres: np.ndarray, t: float) -> np.ndarray:
    """The drawn centre at time t, linear between the drawn samples (for placing the sphere)."""
    return np.array([np.interp(t, times, centres[:, a]) for a in range(centres.shape[1])])


# ----------------------------------------------------------------------------------------------
# The scene: what to draw, as data (built from the engine's output, independent of viser)


@dataclass
class Mesh:
    """One mesh of the scene: an aircraft's set at a time, or a pair's separation sphere."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]
    opacity: float | None  # None: opaque
    kind: str  # "outer", "inner" or "separation"
    time: float | None = None  # None: shown at every time
    aircraft: str | None = None  # None: not one aircraft's (shown whichever are chosen)


@dataclass
class Lines:
    """A polyline as line segments (an aircraft's nominal trajectory)."""

    name: str
    points: np.ndarray  # (N, 2, 3)
    colour: tuple[int, int, int]
    aircraft: str


@dataclass
class Label:
    """A text label at a world position."""

    name: str
    text: str
    position: np.ndarray


@dataclass
class SceneSpec:
    """Everything the scene shows for one engine result, per view ("before"/"after")."""

    meshes: dict[str, list[Mesh]] = field(default_factory=lambda: {v: [] for v in VIEWS})
    lines: dict[str, list[Lines]] = field(default_factory=lambda: {v: [] for v in VIEWS})
    labels: list[Label] = field(default_factory=list)
    low: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the box the camera frames
    high: np.ndarray = field(default_factory=lambda: np.zeros(3))
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    extent: float = 1.0
    time_scale: float | None = None  # world metres per second along the time axis (2 axes)


def slug(name: str) -> str:
    """A scene-tree-safe form of an aircraft name (viser paths use '/')."""
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or "_"


class Layout:
    """Maps the engine's drawing axes to world coordinates.

    Three axes map to world x, y, z. Two axes (a plane such as x-z) map to world x and z, and
    time becomes world y, scaled so the tube is about as long as it is wide.
    """

    def __init__(self, result: dict[str, Any]) -> None:
        self.axes = len(result["axes"])
        self.times = np.asarray(result["times"], float)
        self.time_scale = 1.0
        if self.axes == 2:
            centres = np.concatenate(
                [
                    np.asarray(a["centers"], float).reshape(-1, 2)
                    for a in result["before"]["aircraft"]
                ]
            )
            span = float(np.ptp(centres, axis=0).max()) if len(centres) else 0.0
            horizon = float(self.times[-1]) if len(self.times) else 1.0
            self.time_scale = (span if span > 0 else 1.0) / (horizon if horizon > 0 else 1.0)

    def world(self, points: np.ndarray, t: float | np.ndarray | None = None) -> np.ndarray:
        """Drawing-axis points (..., axes) as world points (..., 3); ``t`` for 2 axes."""
        points = np.asarray(points, float)
        if self.axes == 3:
            return points
        y = np.broadcast_to(np.asarray(t, float) * self.time_scale, points.shape[:-1])
        return np.stack([points[..., 0], y, points[..., 1]], axis=-1)


def build_scene(result: dict[str, Any]) -> SceneSpec:
    """All meshes, lines and labels for an engine ``draw`` result (both views when present)."""
    layout = Layout(result)
    spec = SceneSpec()
    names = [a["name"] for a in result["before"]["aircraft"]]
    for view in VIEWS:
        drawn = result.get(view)
        if not drawn:
            continue
        for index, aircraft in enumerate(drawn["aircraft"]):
            rgb = hex_rgb(PALETTE[index % len(PALETTE)])
            spec.meshes[view] += aircraft_meshes(view, aircraft, layout, result, rgb)
            spec.lines[view].append(trajectory(view, aircraft, layout, result, rgb))
        spec.meshes[view] += separation_meshes(view, drawn, names, layout, result)
    # The box the camera frames and the labels mark: the paths and the sets up to the closest
    # time (the linearised sets grow fast, so the last ones would dwarf the encounter), of both
    # views, so nothing moves when the view is toggled.
    focus_time = max((float(p["time"]) for p in result["closest"]), default=math.inf)
    focus = [
        m.vertices for v in VIEWS for m in spec.meshes[v] if m.time is None or m.time <= focus_time
    ]
    focus += [line.points.reshape(-1, 3) for v in VIEWS for line in spec.lines[v]]
    everything = np.concatenate(focus or [np.zeros((1, 3))])
    low, high = everything.min(axis=0), everything.max(axis=0)
    spec.low, spec.high = low, high
    spec.centre, spec.extent = (low + high) / 2, float(max(np.max(high - low), 1e-6))
    spec.labels = axis_labels(result, layout, low, high)
    spec.time_scale = layout.time_scale if layout.axes == 2 else None
    return spec


def _drawn(aircraft: dict[str, Any], result: dict[str, Any], axes: int):
    """The drawn samples' indices, times and centres of one aircraft's Drawing."""
    samples = np.asarray(aircraft["samples"], int)
    times = np.asarray(result["times"], float)[samples]
    centres = np.asarray(aircraft["centers"], float).reshape(len(samples), axes)
    return samples, times, centres


def aircraft_meshes(
    view: str,
    aircraft: dict[str, Any],
    layout: Layout,
    result: dict[str, Any],
    rgb: tuple[int, int, int],
) -> list[Mesh]:
    """The outer and inner sets of one aircraft at its drawn samples."""
    samples, times, centres = _drawn(aircraft, result, layout.axes)
    name = aircraft["name"]
    base = f"/{view}/{slug(name)}"

    def mesh(kind: str, sample: int, t: float, geometry: tuple[np.ndarray, np.ndarray]) -> Mesh:
        outer = kind == "outer"
        colour, opacity = (rgb, OUTER_OPACITY) if outer else (darker(rgb), INNER_OPACITY)
        return Mesh(f"{base}/{kind}/{sample:04d}", *geometry, colour, opacity, kind, t, name)

    meshes = []
    if layout.axes == 3:
        # Column-major 3x3: reshape gives the transpose, which is the same symmetric matrix.
        outer = np.asarray(aircraft["outer"], float).reshape(len(samples), 3, 3)
        inner = np.asarray(aircraft["inner"], float).reshape(len(samples), 3, 3)
        for s, t, c, mo, mi in zip(samples, times, centres, outer, inner, strict=True):
            meshes.append(mesh("outer", s, t, ellipsoid_mesh(c, mo)))
            meshes.append(mesh("inner", s, t, ellipsoid_mesh(c, mi)))
        return meshes
    outlines = np.asarray(aircraft["outer"], float).reshape(len(samples), -1, 2)
    inner = np.asarray(aircraft["inner"], float).reshape(len(samples), 2, 2)
    loops = [layout.world(o, t) for o, t in zip(outlines, times, strict=True)]
    # The outer tube: one band per drawn interval, named (and shown) by the sample it ends at.
    for k in range(1, len(samples)):
        meshes.append(mesh("outer", samples[k], times[k], loft(loops[k - 1], loops[k])))
    for s, t, c, m in zip(samples, times, centres, inner, strict=True):
        loop = layout.world(ellipse_outline(c, m, outlines.shape[1]), t)  # as many points as outer
        meshes.append(mesh("inner", s, t, disc(loop)))
    return meshes


def trajectory(
    view: str,
    aircraft: dict[str, Any],
    layout: Layout,
    result: dict[str, Any],
    rgb: tuple[int, int, int],
) -> Lines:
    """The nominal trajectory: segments through the drawn centres."""
    _, times, centres = _drawn(aircraft, result, layout.axes)
    world = layout.world(centres, times)
    segments = np.stack([world[:-1], world[1:]], axis=1)
    name = aircraft["name"]
    return Lines(f"/{view}/{slug(name)}/path", segments, darker(rgb, 0.8), name)


def separation_meshes(
    view: str, drawn: dict[str, Any], names: list[str], layout: Layout, result: dict[str, Any]
) -> list[Mesh]:
    """Per pair, the separation sphere (a disc in the plane for 2 axes) around the pair's first
    aircraft at the pair's closest time; green when the view's certificate certifies the pair."""
    certified = {tuple(p["pair"]): bool(p["certified"]) for p in drawn["certificate"]["pairs"]}
    radius = float(result["separation"])
    meshes = []
    for pair in result["closest"]:
        first = names.index(pair["pair"][0])
        _, times, centres = _drawn(drawn["aircraft"][first], result, layout.axes)
        t = float(pair["time"])
        c = interpolate_centre(times, centres, t)
        colour = hex_rgb(
            CERTIFIED_COLOUR if certified.get(tuple(pair["pair"])) else VIOLATED_COLOUR
        )
        if layout.axes == 3:
            unit, faces = UNIT_SPHERE
            vertices = c + radius * unit
        else:
            vertices, faces = disc(layout.world(ellipse_outline(c, radius**2 * np.eye(2), 96), t))
        name = f"/{view}/separation/{slug(pair['pair'][0])}-{slug(pair['pair'][1])}"
        meshes.append(Mesh(name, vertices, faces, colour, 0.25, "separation"))
    return meshes


def axis_labels(
    result: dict[str, Any], layout: Layout, low: np.ndarray, high: np.ndarray
) -> list[Label]:
    """Axis names at the far edges of the drawn box [low, high]; for 2 axes also time marks."""
    names = result["axisNames"]
    if layout.axes == 3:
        labels = []
        for a in range(3):
            p = low.copy()
            p[a] = high[a]
            labels.append(Label(f"/labels/axis{a}", f"{names[a]} (m)", p))
        return labels
    horizon = float(layout.times[-1]) if len(layout.times) else 0.0
    labels = [
        Label("/labels/axis0", f"{names[0]} (m)", np.array([high[0], low[1], low[2]])),
        Label("/labels/axis1", f"{names[1]} (m, up)", np.array([low[0], low[1], high[2]])),
        Label(
            "/labels/time",
            f"time (s) → ({layout.time_scale:.3g} m per s)",
            np.array([low[0], high[1] + 0.08 * (high[1] - low[1]), low[2]]),
        ),
    ]
    for t in np.linspace(0.0, horizon, 4):
        y = float(layout.world(np.zeros(2), t)[1])
        labels.append(Label(f"/labels/t{t:g}", f"t = {t:g} s", np.array([low[0], y, low[2]])))
    return labels


def status_text(result: dict[str, Any], settings: Settings) -> str:
    """The GUI's summary: the settings, both certificates and the synthesis outcome."""
    lines = [
        f"**{result.get('scenario') or 'scenario'}** · separation {settings.separation:g} m · "
        f"k {settings.k:g} · {settings.method}"
    ]
    for view, title in (("before", "Before synthesis"), ("after", "After synthesis")):
        drawn = result.get(view)
        if not drawn:
            lines.append(f"{title}: no synthesised control sets")
            continue
        cert = drawn["certificate"]
        worst = min(cert["pairs"], key=lambda p: p["minMargin"], default=None)
        state = "certified" if cert["certified"] else "NOT certified"
        margin = (
            f" (least margin {worst['minMargin']:.4g} m at t = {worst['minMarginTime']:g} s)"
            if worst
            else ""
        )
        lines.append(f"{title}: {state}{margin}")
    synthesis = result.get("synthesis")
    if synthesis:
        lines.append(
            f"Synthesis: {synthesis['outcome']}, k = {synthesis['k']:g}, {synthesis['method']}"
        )
    return "\n\n".join(lines)


# ----------------------------------------------------------------------------------------------
# The demo: a viser server, the scene and the GUI


class Node(NamedTuple):
    """What decides whether a scene node shows."""

    view: str
    kind: str
    time: float | None
    aircraft: str | None


class Demo:
    """The viser server showing one scenario, re-running the engine when the GUI asks.

    ``Demo(path)`` runs the engine once (so a bad scenario fails here, with the engine's
    code and path, before any server starts); ``start()`` serves the scene; ``update()``
    re-runs the engine with new settings and rebuilds the scene; ``stop()`` ends it all.
    """

    def __init__(
        self,
        scenario_path: str | Path,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        stride: int = 10,
    ) -> None:
        self.scenario_path = Path(scenario_path)
        self.host, self.port, self.stride = host, port, stride
        # The engine validates the file first, so its code and field path name what is wrong.
        self.result = run_draw(self.scenario_path, stride=stride)
        self.scenario = json.loads(self.scenario_path.read_text())
        self.settings = Settings.of(self.scenario)
        self.spec = build_scene(self.result)
        self.error: EngineError | None = None
        self.engine_runs = 1  # completed engine runs (a test checks the GUI starts no extra ones)
        self.server = None
        self._handles: dict[str, Any] = {}  # scene node name -> viser handle
        # Scene node name -> what decides its visibility (view, kind, time, aircraft).
        self._nodes: dict[str, Node] = {}
        self._visible: dict[str, bool] = {}
        self._lock = threading.RLock()  # the engine result, the scene and the GUI's state
        self._stopping = threading.Event()
        # GUI input events for the engine worker: True "an input changed", None "stop".
        self._requests: queue.Queue[bool | None] = queue.Queue()
        self._threads: list[threading.Thread] = []
        self.gui: dict[str, Any] = {}

    # -- lifecycle ---------------------------------------------------------------------------

    def start(self) -> str:
        """Start the server, draw the scene, build the GUI; returns the page's URL."""
        import viser  # imported here so the CLI's error paths do not pay for it

        self.server = viser.ViserServer(host=self.host, port=self.port, verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", show_share_button=False)
        self._build_gui()
        with self._lock:
            self._draw_scene()
            # Once: after an engine re-run the user's camera stays where they put it.
            self._place_camera()
        for target in (self._play_loop, self._update_loop):
            thread = threading.Thread(
                target=target, name=f"reachguard-{target.__name__}", daemon=True
            )
            thread.start()
            self._threads.append(thread)
        return self.url

    @property
    def url(self) -> str:
        """The page's address (the port viser actually bound)."""
        return f"http://{self.host}:{self.server.get_port()}/"

    def stop(self) -> None:
        """Stop the play and engine threads and the server (its port is released on return)."""
        self._stopping.set()
        self._requests.put(None)
        for thread in self._threads:
            thread.join(timeout=ENGINE_TIMEOUT_S)
        self._threads.clear()
        if self.server is not None:
            self.server.stop()
            self.server = None

    # -- the engine --------------------------------------------------------------------------

    def update(
        self, *, separation: float | None = None, k: float | None = None, method: str | None = None
    ) -> dict[str, Any]:
        """Re-run the engine with the given settings (others unchanged) and rebuild the scene.

        Raises :class:`EngineError` when the engine refuses them; the scene then stays as it was
        and the GUI shows the error. Returns the engine's result.
        """
        s = self.settings
        wanted = Settings(
            s.separation if separation is None else float(separation),
            s.k if k is None else float(k),
            s.method if method is None else str(method),
        )
        try:
            result = run_draw(
                "-",
                stride=self.stride,
                stdin_json=json.dumps(edited_scenario(self.scenario, wanted)),
            )
        except EngineError as e:
            with self._lock:
                self.error = e
                self._show_status()
            raise
        spec = build_scene(result)
        with self._lock:
            self.result, self.spec, self.settings, self.error = result, spec, wanted, None
            self.engine_runs += 1
            if self.server is not None:
                self._draw_scene()
                self._sync_inputs()
        return result

    def _update_loop(self) -> None:
        """Runs the GUI's engine requests off the event thread, latest request first."""
        while not self._stopping.is_set():
            event = self._requests.get()
            # Coalesce: while the engine ran, the user may have typed several values.
            while event is not None and not self._requests.empty():
                event = self._requests.get()
            if event is None or self._stopping.is_set():
                return
            # The inputs are read now, under the lock, not when the event was sent: update()
            # sets the settings and the inputs in one locked step, so its own writes to the
            # inputs read back equal to the settings and start no second run.
            with self._lock:
                g = self.gui
                wanted = Settings(
                    float(g["separation"].value), float(g["k"].value), str(g["method"].value)
                )
                if wanted == self.settings:
                    continue
            self._set_busy(True)
            try:
                self.update(separation=wanted.separation, k=wanted.k, method=wanted.method)
            except EngineError:
                pass  # already shown in the status panel
            except Exception as e:  # an unexpected failure must not kill the GUI's worker
                with self._lock:
                    self.error = EngineError("demo_error", f"{type(e).__name__}: {e}")
                    self._show_status()
            finally:
                self._set_busy(False)

    # -- the scene ---------------------------------------------------------------------------

    def _draw_scene(self) -> None:
        """Replace every scene node by those of ``self.spec`` (caller holds the lock)."""
        scene = self.server.scene
        for handle in self._handles.values():
            handle.remove()
        self._handles.clear()
        self._nodes.clear()
        self._visible.clear()
        spec = self.spec
        for view in VIEWS:
            for m in spec.meshes[view]:
                # Placed at its own centre: three.js sorts transparent meshes by position, so
                # the outer sets then blend in a sensible order.
                origin = m.vertices.mean(axis=0)
                self._handles[m.name] = scene.add_mesh_simple(
                    m.name,
                    m.vertices - origin,
                    m.faces,
                    color=m.colour,
                    opacity=m.opacity,
                    side="double",
                    cast_shadow=False,
                    receive_shadow=False,
                    position=origin,
                    visible=False,
                )
                self._nodes[m.name] = Node(view, m.kind, m.time, m.aircraft)
            for line in spec.lines[view]:
                self._handles[line.name] = scene.add_line_segments(
                    line.name,
                    line.points,
                    line.colour,
                    thickness=2.5,
                    thickness_units="screen",
                    visible=False,
                )
                self._nodes[line.name] = Node(view, "path", None, line.aircraft)
        for label in spec.labels:
            self._handles[label.name] = scene.add_label(
                label.name, label.text, position=label.position
            )
        self._handles["/labels/grid"] = self._ground_grid()
        self._apply_visibility()
        self._show_status()

    def _ground_grid(self) -> Any:
        """A grid under the drawn box (world z = its floor), about 10 cells across."""
        spec = self.spec
        width, depth = (spec.high - spec.low)[:2] * 1.1 + 1e-6
        cell = 10.0 ** math.floor(math.log10(max(width, depth) / 10.0))
        return self.server.scene.add_grid(
            "/labels/grid",
            width=float(width),
            height=float(depth),
            plane="xy",
            cell_size=cell,
            section_size=cell * 5,
            cell_color=(232, 232, 232),
            section_color=(200, 200, 200),
            position=(*spec.centre[:2], spec.low[2]),
        )

    def _place_camera(self) -> None:
        """New clients look at the drawn region from a raised diagonal, from far enough."""
        spec = self.spec
        camera = self.server.initial_camera
        camera.far = max(1000.0, 20.0 * spec.extent)
        camera.near = max(1e-3, 1e-3 * spec.extent)
        camera.look_at = spec.centre
        # 3 axes: a raised diagonal. 2 axes (time along world y): from the side, a little ahead in
        # time, so the plane's two axes and the time axis all show.
        offset = [0.35, -0.7, 0.4] if spec.time_scale is None else [1.0, -0.35, 0.45]
        camera.position = spec.centre + spec.extent * np.array(offset)

    def _apply_visibility(self) -> None:
        """Show the chosen view and kinds at the slider's time (or up to it, with 'whole tube')."""
        view = self._view()
        show = {"outer": self._gui_value("outer", True), "inner": self._gui_value("inner", True)}
        t = self._gui_value("time", math.inf) + 1e-9
        trail = self._gui_value("trail", True)
        # Without the trail, the sets of the last drawn sample at or before the slider's time.
        times = [n.time for n in self._nodes.values() if n.time is not None and n.time <= t]
        current = max(times, default=-math.inf) - 1e-9
        for name, node in self._nodes.items():
            visible = (
                node.view == view
                and show.get(node.kind, True)
                and (node.aircraft is None or self._gui_value(f"show {node.aircraft}", True))
                and (node.time is None or node.time <= t and (trail or node.time >= current))
            )
            if self._visible.get(name) != visible:  # send only what changed: the slider is hot
                self._handles[name].visible = visible
                self._visible[name] = visible

    def _view(self) -> str:
        """The view the toggle selects (without synthesised sets "after" is empty; the status
        panel says why)."""
        return "after" if self._gui_value("view", "") == "after synthesis" else "before"

    def count_meshes(self) -> collections.Counter:
        """Meshes in the live viser scene per (view, kind), read from viser's own node registry.

        ``kind`` is ``outer``, ``inner`` (per drawn sample; for two axes the outer tube has one
        band per drawn interval) or ``separation``. Reading viser's registry (a private field of
        the pinned viser) checks what the server holds, not only what the demo meant to add.
        """
        counts: collections.Counter = collections.Counter()
        with self._lock:
            names = list(self.server.scene._handle_from_node_name)
            for name in names:
                parts = name.strip("/").split("/")
                if len(parts) >= 3 and parts[0] in VIEWS and parts[-2] in MESH_KINDS:
                    counts[(parts[0], parts[-2])] += 1
                elif len(parts) == 3 and parts[0] in VIEWS and parts[1] == "separation":
                    counts[(parts[0], "separation")] += 1
        return counts

    def handle(self, name: str) -> Any:
        """The viser handle of a scene node by name (e.g. ``/before/A/outer/0160``)."""
        with self._lock:
            return self._handles[name]

    # -- the GUI -----------------------------------------------------------------------------

    def _build_gui(self) -> None:
        """Time slider and play, before/after, outer/inner, and the engine's inputs."""
        gui = self.server.gui
        times = self.result["times"]
        horizon = float(times[-1])
        g = self.gui
        g["status"] = gui.add_markdown("")
        # One slider step per engine sample; the sets shown are those of the last drawn sample.
        g["time"] = gui.add_slider(
            "time (s)",
            min=0.0,
            max=horizon,
            step=horizon / max(1, len(times) - 1),
            initial_value=self._closest_time(),
        )
        g["play"] = gui.add_checkbox("play", False, hint="Sweep the time slider")
        # Nested 3-D sets hide each other, so ellipsoids default to the slider's time only; a 2-D
        # plane lofted along time does not overlap itself, so it shows its whole tube.
        g["trail"] = gui.add_checkbox("whole tube up to t", self.spec.time_scale is not None)
        g["view"] = gui.add_dropdown(
            "tubes", ("before synthesis", "after synthesis"), initial_value="before synthesis"
        )
        g["outer"] = gui.add_checkbox("outer sets", True)
        g["inner"] = gui.add_checkbox("inner sets", True)
        aircraft = [a["name"] for a in self.result["before"]["aircraft"]]
        for name in aircraft:
            g[f"show {name}"] = gui.add_checkbox(f"aircraft {name}", True)
        with gui.add_folder("Engine (re-runs reachguard draw --solve)"):
            s = self.settings
            g["separation"] = gui.add_number("separation (m)", s.separation, min=0.0, step=0.05)
            g["k"] = gui.add_number("k", s.k, min=1e-6, step=0.05)
            g["method"] = gui.add_dropdown(
                "method", METHODS, initial_value=s.method if s.method in METHODS else METHODS[-1]
            )
        for key in ("time", "trail", "view", "outer", "inner", *(f"show {n}" for n in aircraft)):
            g[key].on_update(lambda _event: self._on_view_change())
        for key in ("separation", "k", "method"):
            g[key].on_update(lambda _event: self._on_engine_input())

    def _closest_time(self) -> float:
        """The first pair's closest time: where the slider starts (the horizon without pairs)."""
        closest = self.result.get("closest") or []
        return float(closest[0]["time"]) if closest else float(self.result["times"][-1])

    def _gui_value(self, key: str, default: Any) -> Any:
        """A GUI element's value, or ``default`` before the GUI exists."""
        element = self.gui.get(key)
        return default if element is None else element.value

    def _on_view_change(self) -> None:
        """Any of the view controls changed: recompute which nodes show."""
        with self._lock:
            if self.server is not None:
                self._apply_visibility()

    def _on_engine_input(self) -> None:
        """Tell the engine worker that an input changed (it reads them and re-runs)."""
        self._requests.put(True)

    def _sync_inputs(self) -> None:
        """Show settings given through ``update()`` in the inputs (no re-run: they are equal)."""
        g, s = self.gui, self.settings
        if not g:
            return
        for key, value in (("separation", s.separation), ("k", s.k), ("method", s.method)):
            if g[key].value != value:
                g[key].value = value

    def _set_busy(self, busy: bool) -> None:
        """Mark the status panel while the engine runs for the GUI."""
        with self._lock:
            if "status" in self.gui:
                self._show_status(busy)

    def _show_status(self, busy: bool = False) -> None:
        """The status panel: certificates, outcome, and the engine's last error if any."""
        if "status" not in self.gui:
            return
        text = status_text(self.result, self.settings)
        if self.spec.time_scale is not None:
            text += f"\n\nPlane {'-'.join(self.result['axisNames'])}; time is the third axis."
        if self.error is not None:
            text = (
                f"**Engine error** {self.error.describe()} (showing the last good result)\n\n"
                + text
            )
        if busy:
            text = "_running the engine…_\n\n" + text
        self.gui["status"].content = text

    def _play_loop(self) -> None:
        """Advance the time slider while 'play' is ticked, wrapping at the horizon."""
        while not self._stopping.wait(0.25):
            slider = self.gui.get("time")
            if slider is None or not self.gui["play"].value:
                continue
            value = slider.value + slider.step * self.stride  # one drawn sample per tick
            slider.value = slider.min if value > slider.max + 1e-9 else min(value, slider.max)


# ----------------------------------------------------------------------------------------------
# Command line


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line: the scenario file and where to serve."""
    parser = argparse.ArgumentParser(
        description="Show a reachguard scenario's reach tubes in viser."
    )
    parser.add_argument("scenario", help="scenario JSON file, e.g. scenarios/quadrotor-pair.json")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)"
    )
    parser.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    parser.add_argument(
        "--stride", type=int, default=10, help="draw every N-th sample (default 10)"
    )
    return parser.parse_args(argv)


def _interrupt(_signum: int, _frame: Any) -> None:
    """SIGTERM handler: stop as cleanly as Ctrl-C does."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run the demo until Ctrl-C or SIGTERM; errors: one clear line and a non-zero exit."""
    args = parse_args(argv)
    if args.stride < 1:
        print("reachguard demo: --stride must be >= 1", file=sys.stderr)
        return 2
    if importlib.util.find_spec("viser") is None:
        print(
            f"reachguard demo: Python package 'viser' is missing: {REQUIREMENTS_HINT}",
            file=sys.stderr,
        )
        return 1
    signal.signal(signal.SIGTERM, _interrupt)
    demo = None
    try:
        demo = Demo(args.scenario, host=args.host, port=args.port, stride=args.stride)
        url = demo.start()
        print(f"reachguard demo: {url} (Ctrl-C stops)", flush=True)
        while True:
            time.sleep(3600)
    except EngineMissing as e:
        print(f"reachguard demo: {e}", file=sys.stderr)
        return 1
    except EngineError as e:
        print(f"reachguard demo: cannot load {args.scenario}: {e.describe()}", file=sys.stderr)
        return 2
    except subprocess.TimeoutExpired:
        print(
            f"reachguard demo: the engine took longer than {ENGINE_TIMEOUT_S:g} s", file=sys.stderr
        )
        return 1
    except OSError as e:  # the engine could not be run, or the address could not be served
        print(f"reachguard demo: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0 if demo is not None and demo.server is not None else 130
    finally:
        if demo is not None:
            demo.stop()


if __name__ == "__main__":
    sys.exit(main())
