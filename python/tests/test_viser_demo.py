"""Tests of the viser host demo (demo/viser_host.py) against the real engine and a real browser.

- the demo serves HTTP on a free localhost port; its scene holds one mesh per drawn set, as many
  as the engine's own ``draw`` output implies (computed here from an independent engine run);
  the meshes are the engine's ellipsoids; a new separation through ``Demo.update`` changes the
  scene; ``stop()`` releases the port and ends the demo's threads;
- headless Chromium (Debian's /usr/bin/chromium, driven by playwright; no browser download)
  renders the page with software WebGL: the pixels the scene adds over an empty scene are many,
  and red (A) and blue (B); after synthesis the separation sphere is green (certified).
  Screenshots land in test-artifacts/viser/;
- a bad scenario file (missing, invalid JSON, invalid field) or a missing binary: a clear
  one-line message with the engine's code and path, non-zero exit, no traceback;
- the fixed-wing scenario (two drawing axes) loads with time as the third axis.

Environment: REACHGUARD_BIN (default <repo>/target/release/reachguard; missing -> failure),
REACHGUARD_CHROMIUM (default /usr/bin/chromium).
Run (from the repo root): bash scripts/python-env.sh && .venv/bin/python -m pytest python/tests -q
"""

from __future__ import annotations

import colorsys
import copy
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "demo"))
import viser_host  # noqa: E402  (the demo is a script, not a package)

QUADROTOR = REPO / "scenarios" / "quadrotor-pair.json"
FIXEDWING = REPO / "scenarios" / "fixedwing-pair.json"
ARTIFACTS = REPO / "test-artifacts" / "viser"
CHROMIUM = os.environ.get("REACHGUARD_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # With the GPU off, WebGL runs on SwiftShader (software), which Chromium gates behind this.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
STRIDE = 10


# --------------------------------------------------------------------------------------------
# Helpers


@pytest.fixture(scope="module")
def binary() -> Path:
    """The engine CLI; its absence is a failure (the test command builds it), not a skip."""
    path = Path(os.environ.get("REACHGUARD_BIN", REPO / "target" / "release" / "reachguard"))
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.fail(
            f"{path} missing: run `cargo build --release --bin reachguard` (or set REACHGUARD_BIN)"
        )
    return path


def engine_draw(binary: Path, scenario: dict) -> dict:
    """An independent engine run (not through the demo) to derive what the scene must hold."""
    done = subprocess.run(
        [str(binary), "draw", "-", "--solve", "--stride", str(STRIDE)],
        input=json.dumps(scenario),
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(done.stdout)


def expected_meshes(result: dict) -> dict:
    """Meshes per (view, kind) implied by a draw result: one outer and one inner set per drawn
    sample and aircraft (two axes: the outer tube is one band per drawn interval), and one
    separation sphere per pair, for each view the engine drew."""
    counts = {}
    for view in ("before", "after"):
        if not result.get(view):
            continue
        samples = [len(a["samples"]) for a in result[view]["aircraft"]]
        bands = sum(n - 1 for n in samples) if len(result["axes"]) == 2 else sum(samples)
        counts[(view, "outer")] = bands
        counts[(view, "inner")] = sum(samples)
        counts[(view, "separation")] = len(result["closest"])
    return counts


def world_vertices(handle) -> np.ndarray:
    """A mesh handle's vertices in world coordinates (the demo places meshes at their centre)."""
    return np.asarray(handle.vertices, float) + np.asarray(handle.position, float)


def http_ok(url: str, timeout: float = 20.0) -> str:
    """Poll until the server answers HTTP 200; returns the body."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                assert response.status == 200
                return response.read().decode("utf-8", "replace")
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def port_closed(port: int) -> bool:
    """True when nothing accepts connections on 127.0.0.1:port."""
    with socket.socket() as s:
        s.settimeout(1)
        return s.connect_ex(("127.0.0.1", port)) != 0


def wait_for(predicate, timeout: float, what: str):
    """Poll ``predicate`` until it is truthy; fail naming ``what``."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.1)


@pytest.fixture
def quadrotor_demo(binary):
    """The demo on the quadrotor scenario, served on a free port (port 0: the OS picks)."""
    demo = viser_host.Demo(QUADROTOR, port=0, stride=STRIDE)
    demo.start()
    yield demo
    demo.stop()


# --------------------------------------------------------------------------------------------
# 1. The server, the scene, update() and shutdown


def test_scene_update_and_clean_shutdown(binary):
    threads_before = set(threading.enumerate())
    demo = viser_host.Demo(QUADROTOR, port=0, stride=STRIDE)
    url = demo.start()
    port = demo.server.get_port()
    try:
        assert url == f"http://127.0.0.1:{port}/"
        assert "<html" in http_ok(url).lower()

        # The scene holds exactly the meshes the engine's output implies (both views: the
        # shipped scenario synthesises certified control sets).
        scenario = json.loads(QUADROTOR.read_text())
        result = engine_draw(binary, scenario)
        expected = expected_meshes(result)
        assert result["after"] is not None and expected[("after", "inner")] > 0
        assert dict(demo.count_meshes()) == expected

        # The meshes are the engine's ellipsoids: every vertex of an outer set (one late in the
        # tube) lies on {c + x : x' M^-1 x = 1} with the engine's centre and shape matrix.
        a = result["before"]["aircraft"][0]
        centres = np.asarray(a["centers"], float).reshape(-1, 3)
        k = len(a["samples"]) * 3 // 4
        m = np.asarray(a["outer"], float).reshape(-1, 3, 3)[k]
        x = world_vertices(demo.handle(f"/before/{a['name']}/outer/{a['samples'][k]:04d}"))
        x = x - centres[k]
        levels = np.einsum("ij,ij->i", x @ np.linalg.inv(m), x)
        np.testing.assert_allclose(levels, 1.0, rtol=1e-4)

        # The separation sphere: radius = the separation, around A at the closest time (A's
        # drawn centres, linear between drawn samples if that time is not one of them).
        closest = result["closest"][0]
        drawn_times = np.asarray(result["times"], float)[a["samples"]]
        c = np.array([np.interp(closest["time"], drawn_times, centres[:, i]) for i in range(3)])
        sphere = "/before/separation/A-B"
        radius = lambda: np.linalg.norm(world_vertices(demo.handle(sphere)) - c, axis=1)  # noqa: E731
        np.testing.assert_allclose(radius(), scenario["separation"], rtol=1e-4)
        # Its colour tells each view's certificate: green certified, orange not.
        for view in ("before", "after"):
            certified = result[view]["certificate"]["pairs"][0]["certified"]
            colour = viser_host.CERTIFIED_COLOUR if certified else viser_host.VIOLATED_COLOUR
            assert tuple(demo.handle(f"/{view}/separation/A-B").color) == viser_host.hex_rgb(colour)
        status_before = demo.gui["status"].content

        # A new separation through the demo's own update(): the engine re-runs and the scene
        # follows it (sphere radius, the synthesis outcome and so the meshes, the status).
        new_separation = 2.0 * scenario["separation"]
        edited = copy.deepcopy(scenario)
        edited["separation"] = new_separation
        expected_new = expected_meshes(engine_draw(binary, edited))
        returned = demo.update(separation=new_separation)
        assert returned["separation"] == new_separation
        np.testing.assert_allclose(radius(), new_separation, rtol=1e-4)
        assert dict(demo.count_meshes()) == expected_new
        assert demo.gui["separation"].value == new_separation
        assert demo.gui["status"].content != status_before
        assert f"separation {new_separation:g} m" in demo.gui["status"].content

        # The engine's refusal reaches the caller and the panel; the scene stays as it was.
        with pytest.raises(viser_host.EngineError) as refused:
            demo.update(separation=-1.0)
        assert (refused.value.code, refused.value.path) == ("out_of_range", "separation")
        assert "out_of_range" in demo.gui["status"].content
        assert dict(demo.count_meshes()) == expected_new
    finally:
        demo.stop()

    # Clean shutdown: the port is released and the demo's and viser's threads have ended.
    assert port_closed(port)
    wait_for(lambda: set(threading.enumerate()) <= threads_before, 10, "the demo's threads to end")


def test_gui_inputs_rerun_the_engine_off_the_event_thread(quadrotor_demo):
    """The method input queues an engine run in the worker thread; the scene follows it."""
    demo = quadrotor_demo
    assert demo.settings.method != "matrixNorm"
    demo.gui["method"].value = "matrixNorm"  # as if the user picked it: on_update fires

    def done() -> bool:
        """The panel shows the new result's synthesis, and no run is in progress."""
        status = demo.gui["status"].content
        return "running the engine" not in status and bool(
            re.search(r"Synthesis: .*matrixNorm", status)
        )

    wait_for(done, 60, "the engine re-run")
    assert demo.settings.method == "matrixNorm"
    assert demo.result["synthesis"]["method"] == "matrixNorm"
    assert dict(demo.count_meshes()) == expected_meshes(demo.result)

    # update() writes its settings into the inputs; that must not start runs of its own (with
    # two inputs written one after the other, a half-updated pair would be a wrong run).
    runs = demo.engine_runs
    demo.update(k=0.5, method="scaledInitialSet")
    assert (demo.gui["k"].value, demo.gui["method"].value) == (0.5, "scaledInitialSet")
    time.sleep(1.5)  # the input callbacks run on viser's thread pool, then the worker
    assert demo.engine_runs == runs + 1
    assert demo.result["synthesis"]["method"] == "scaledInitialSet"


def test_visibility_controls(quadrotor_demo):
    """Time slider, whole-tube, view and kind toggles decide which meshes are visible."""
    demo = quadrotor_demo
    g = demo.gui
    a = demo.result["before"]["aircraft"][0]["name"]
    first, last = (
        demo.result["before"]["aircraft"][0]["samples"][0],
        demo.result["before"]["aircraft"][0]["samples"][-1],
    )
    visible = lambda name: demo.handle(name).visible  # noqa: E731

    g["view"].value, g["trail"].value = "before synthesis", False
    g["time"].value = g["time"].max
    wait_for(lambda: visible(f"/before/{a}/outer/{last:04d}"), 10, "the last set to show")
    assert not visible(f"/before/{a}/outer/{first:04d}")  # only the slider's time
    g["trail"].value = True
    wait_for(lambda: visible(f"/before/{a}/outer/{first:04d}"), 10, "the whole tube to show")
    g["outer"].value = False
    wait_for(lambda: not visible(f"/before/{a}/outer/{last:04d}"), 10, "outer sets to hide")
    assert visible(f"/before/{a}/inner/{last:04d}")
    g["view"].value = "after synthesis"
    wait_for(lambda: visible(f"/after/{a}/inner/{last:04d}"), 10, "the after view")
    assert not visible(f"/before/{a}/inner/{last:04d}")

    # Play sweeps the slider (wrapping from the horizon back to 0).
    g["play"].value = True
    wait_for(lambda: g["time"].value < g["time"].max, 10, "play to move the slider")
    g["play"].value = False


# --------------------------------------------------------------------------------------------
# 2. A real browser renders it


def pixel_classes(image: np.ndarray, changed: np.ndarray) -> dict:
    """Counts of changed pixels by hue: red (A, #d62728: hue 0), blue (B, #1f77b4: hue 205)."""
    rgb = image[changed][:, :3].astype(float) / 255.0
    hsv = np.array([colorsys.rgb_to_hsv(*p) for p in rgb]) if len(rgb) else np.zeros((0, 3))
    hue, sat = hsv[:, 0] * 360.0, hsv[:, 1]
    coloured = sat > 0.25
    return {
        "red": int(np.sum(coloured & ((hue < 12) | (hue > 348)))),
        "blue": int(np.sum(coloured & (hue > 195) & (hue < 215))),
    }


def stable_screenshot(page, path: Path, timeout: float = 60.0) -> np.ndarray:
    """Screenshot once two in a row are identical (the scene has arrived and been drawn)."""
    from PIL import Image

    deadline = time.monotonic() + timeout
    previous = None
    while True:
        page.screenshot(path=str(path))
        current = np.asarray(Image.open(path).convert("RGB"))
        if previous is not None and np.array_equal(previous, current):
            return current
        if time.monotonic() > deadline:
            pytest.fail(f"the page never settled within {timeout:g} s ({path})")
        previous = current
        time.sleep(0.7)


def test_headless_chromium_renders_the_tubes(quadrotor_demo, tmp_path):
    from playwright.sync_api import sync_playwright

    assert Path(CHROMIUM).is_file(), f"{CHROMIUM} missing (Debian package chromium)"
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    demo = quadrotor_demo
    first, second = (a["name"] for a in demo.result["before"]["aircraft"])
    g = demo.gui
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": 1280, "height": 800},
        )
        try:
            page = context.new_page()
            page.goto(demo.url)
            page.wait_for_selector("canvas", timeout=30_000)
            page.get_by_text("Connected").first.wait_for(timeout=30_000)
            # The client draws once the scene's messages have arrived: each screenshot waits
            # until two in a row are equal. The default view: before synthesis, closest time.
            both = stable_screenshot(page, ARTIFACTS / "quadrotor-before.png")
            g[f"show {second}"].value = False
            only_first = stable_screenshot(page, ARTIFACTS / f"quadrotor-only-{first}.png")
            g[f"show {second}"].value, g[f"show {first}"].value = True, False
            only_second = stable_screenshot(page, ARTIFACTS / f"quadrotor-only-{second}.png")
            g[f"show {first}"].value = True
            demo.server.scene.set_global_visibility(False)
            empty = stable_screenshot(page, ARTIFACTS / "quadrotor-empty.png")
            demo.server.scene.set_global_visibility(True)
            g["view"].value = "after synthesis"
            after = stable_screenshot(page, ARTIFACTS / "quadrotor-after.png")
        finally:
            context.close()

    def scene_pixels(image: np.ndarray) -> np.ndarray:
        """The pixels the scene changes over the empty page (the GUI panel cancels out)."""
        return np.any(np.abs(image.astype(int) - empty.astype(int)) > 12, axis=2)

    # Not blank: the scene covers a good share of the page.
    share = scene_pixels(both).mean()
    assert share > 0.03, f"only {share:.2%} of the pixels show the scene"
    # Each aircraft alone is drawn in its colour (alone, so overlap cannot hide either).
    pixels = both.shape[0] * both.shape[1]
    red = pixel_classes(only_first, scene_pixels(only_first))["red"]
    blue = pixel_classes(only_second, scene_pixels(only_second))["blue"]
    assert red > 0.005 * pixels, f"{first}: {red} red pixels"
    assert blue > 0.005 * pixels, f"{second}: {blue} blue pixels"
    # The before/after toggle redrew the scene with the synthesised tubes.
    assert np.any(np.abs(after.astype(int) - both.astype(int)) > 12, axis=2).mean() > 0.01
    assert scene_pixels(after).mean() > 0.01


# --------------------------------------------------------------------------------------------
# 3. Bad input: clear messages, non-zero exits, no traceback


def run_demo_cli(
    *args: str, env: dict | None = None, timeout: float = 60
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(REPO / "demo" / "viser_host.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
        cwd=REPO,
    )


def _quadrotor_with(edit) -> str:
    scenario = json.loads(QUADROTOR.read_text())
    edit(scenario)
    return json.dumps(scenario)


BAD_FILES = {
    "missing": None,
    "invalid-json": '{"horizon": 5, ',
    "negative-separation": _quadrotor_with(lambda s: s.update(separation=-1)),
    "unknown-field": _quadrotor_with(lambda s: s["aircraft"][0].update(colour="red")),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_scenario_file(binary, tmp_path, case):
    file = tmp_path / f"{case}.json"
    if BAD_FILES[case] is not None:
        file.write_text(BAD_FILES[case])
    # What the engine itself says about the file: the demo must pass on its code and path.
    engine = subprocess.run(
        [str(binary), "validate", str(file)], capture_output=True, text=True, timeout=60
    )
    # 4: the file cannot be read (`io`); 2: it is not a valid scenario.
    assert engine.returncode == (4 if case == "missing" else 2), engine
    error = json.loads(engine.stderr)
    assert error["code"]
    done = run_demo_cli(str(file), "--port", "0")
    assert done.returncode != 0
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout
    message = done.stderr.strip()
    assert len(message.splitlines()) == 1, message
    assert message.startswith(f"reachguard demo: cannot load {file}: [{error['code']}]"), message
    if error["path"]:
        assert f"at '{error['path']}'" in message, message
    assert error["message"] in message


def test_missing_binary_is_a_clear_message(tmp_path):
    done = run_demo_cli(
        str(QUADROTOR), env={"REACHGUARD_BIN": str(tmp_path / "no-such-reachguard")}
    )
    assert done.returncode != 0
    assert "Traceback" not in done.stderr
    assert "cargo build --release --bin reachguard" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_cli_serves_and_stops_on_sigterm(binary):
    """The script itself: prints the URL, serves it, exits 0 on SIGTERM without a traceback."""
    child = subprocess.Popen(
        [sys.executable, str(REPO / "demo" / "viser_host.py"), str(QUADROTOR), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        line = ""
        deadline = time.monotonic() + 60
        while "reachguard demo: http://" not in line:
            assert time.monotonic() < deadline and child.poll() is None, "no URL line"
            line = child.stdout.readline()
        url = line.split("reachguard demo: ", 1)[1].split()[0]
        assert url.startswith("http://127.0.0.1:")
        http_ok(url)
        child.send_signal(signal.SIGTERM)
        out, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 0, err
    assert "Traceback" not in err
    assert port_closed(int(url.rsplit(":", 1)[1].strip("/")))


# --------------------------------------------------------------------------------------------
# 4. The fixed-wing scenario: two drawing axes, time as the third


def test_fixedwing_time_is_the_third_axis(binary):
    result = engine_draw(binary, json.loads(FIXEDWING.read_text()))
    assert result["axisNames"] == ["x", "z"]
    demo = viser_host.Demo(FIXEDWING, port=0, stride=STRIDE)
    demo.start()
    try:
        http_ok(demo.url)
        assert dict(demo.count_meshes()) == expected_meshes(result)
        scale = demo.spec.time_scale
        assert scale and scale > 0
        a = result["before"]["aircraft"][0]
        times = [result["times"][s] for s in a["samples"]]
        # An inner disc lies in the plane world y = t * scale at its time, and its x, z are the
        # engine's plane coordinates (centre inside the disc's outline box).
        k = len(times) // 2
        disc = world_vertices(demo.handle(f"/before/{a['name']}/inner/{a['samples'][k]:04d}"))
        np.testing.assert_allclose(disc[:, 1], times[k] * scale, rtol=1e-9, atol=1e-9)
        centre = np.asarray(a["centers"], float).reshape(-1, 2)[k]
        assert disc[:, 0].min() <= centre[0] <= disc[:, 0].max()
        assert disc[:, 2].min() <= centre[1] <= disc[:, 2].max()
        # An outer band spans the interval between two drawn times along world y.
        band = world_vertices(demo.handle(f"/before/{a['name']}/outer/{a['samples'][k]:04d}"))
        np.testing.assert_allclose(
            sorted({round(y, 6) for y in band[:, 1]}),
            [round(times[k - 1] * scale, 6), round(times[k] * scale, 6)],
        )
        # The time axis is labelled.
        assert any(name.startswith("/labels/time") for name in demo._handles)
        assert "time (s)" in demo.handle("/labels/time").text
    finally:
        demo.stop()
