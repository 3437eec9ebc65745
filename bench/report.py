"""Writes BENCHMARKS.md and the scaling plots from one run of `scripts/bench.sh` (issue 7).

    python bench/report.py --in DIR --md OUT.md --plots PLOTDIR

DIR holds what the run measured: machine.json, probe.json (bench/probe.mjs, the host's speed at
the start and end of the run), native.json (examples/bench_suite.rs),
wasm-fixed.json (bench/node-bench.mjs), wasm-scaling.jsonl (bench/wasm-point.mjs, one line per
scenario), page.json (bench/page-bench.mjs), counts.json (bench/count.mjs: instructions per
call under cachegrind), peers-et.json and peers-cvxpy.json (python/peers/).
A missing file becomes "not measured" in the report, never a made-up number.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# Targets of issues 2-5 (ms, bytes).
TARGETS = {
    "reach_native": 2.0,
    "reach_wasm": 5.0,
    "solve_native": 20.0,
    "solve_wasm": 40.0,
    "part_one": 2.0,
    "page": 50.0,
    "wasm_bytes": 1_000_000,
    "wasm_gzip_bytes": 350 * 1024,
}
PAPER_SECONDS = 430.0  # the paper's MATLAB time for the quadrotor reach sets, 30 ellipsoids
SWEEP_AXIS = {"stateDim": "state dimension n", "directions": "directions", "samples": "samples", "aircraft": "aircraft"}


def load(directory: Path, name: str):
    path = directory / name
    if not path.exists():
        return None
    if name.endswith(".jsonl"):
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return json.loads(path.read_text())


def ms(stat) -> str:
    """`median (min-max)` of a timing in ms."""
    if not stat:
        return "not measured"
    return f"{stat['median']:.3g} ms ({stat['min']:.3g}-{stat['max']:.3g}, {stat.get('runs', '?')} runs)"


def verdict(value, target) -> str:
    if value is None:
        return "not measured"
    return "met" if value < target else f"missed ({value / target:.1f}x)"


def probe_section(probes) -> list[str]:
    if not probes:
        return ["Host speed probe: not measured."]
    times = "; ".join(
        f"{p['medianMs']:.1f} ms at the {p['label']} ({p['minMs']:.1f}-{p['maxMs']:.1f}, {p['runs']} runs)"
        for p in probes
    )
    return [
        f"Host speed probe (`bench/probe.mjs`, {probes[0]['multiplyAdds'] / 1e6:.2f} M multiply-adds "
        f"in plain JS, not the engine): {times}. The host of this VM has at times run the same "
        "code at half its usual speed for hours: compare the probe before comparing two runs' figures.",
    ]


def counts_section(counts) -> list[str]:
    if not counts:
        return ["Instruction counts: not measured."]
    if not counts.get("counts"):
        return ["Instruction counts: none (valgrind is not installed)."]
    rows = [f"| {c['label']} | {c['instructionsPerCall'] / 1e6:,.1f} M | {c['calls']} |" for c in counts["counts"]]
    return [
        f"Instructions per call on the quadrotor scenario, counted by cachegrind ({counts['tool']}; "
        "`bench/count.mjs`: the count of one call subtracted from that of one plus the calls stated). "
        "Unlike the timings they repeat whatever the host is doing (natively to the instruction for "
        "the same build; in wasm to about 0.3% for one call counted, less for more), so they compare "
        "two runs' builds where the timings may only compare their hosts. "
        "Natively `examples/call_loop.rs` on one thread (`reach`: the tubes with their internal "
        "approximations); in wasm the package under Node with TurboFan alone (`--no-liftoff "
        "--predictable --single-threaded`; `reach` with `tubes: false` includes its summary; with the "
        "shape arrays, the default, every shape goes into a `Float64Array`; the page's call is what "
        "its worker asks for on an edit: `tubes: false` with the position-plane drawing). Natively "
        "a copy by glibc's `rep movsb` would count one instruction per byte, which the kernels "
        "avoid (`reachguard_kernels::batch::ShapeSink`).",
        "",
        "| what | instructions per call | calls counted |",
        "|---|---|---|",
        *rows,
    ]


def machine_section(m, native=None, probes=None) -> list[str]:
    if not m:
        return ["Machine: not recorded.", "", *probe_section(probes)]
    peak = m.get("peakGflops", {})
    isa = (native or {}).get("kernelIsa")
    kernels = [
        "",
        f"The native tube kernels ran with `{isa}` (chosen at run time, `reachguard_kernels::batch::Isa`; "
        "every choice gives the same bits); the wasm module uses `simd128`.",
    ] if isa else []
    return [
        f"Machine: {m.get('cpu', '?')}, {m.get('cores', '?')} cores, {m.get('memoryGiB', '?')} GiB; "
        f"{m.get('rustc', '?')}; Node {m.get('node', '?')}; {m.get('chromium', '?')}; "
        f"measured {m.get('date', '?')}.",
        "",
        f"Per-core ceilings used for the achieved rates: scalar code, one multiply and one add per "
        f"cycle at {m.get('ghz', '?')} GHz: **{peak.get('scalar', float('nan')):.1f} GFlop/s**; "
        f"the vector units ({m.get('vector', '?')}): {peak.get('vector', float('nan')):.0f} GFlop/s.",
        *kernels,
        "",
        *probe_section(probes),
    ]


def targets_section(native, wasm, page, m=None) -> list[str]:
    f = (native or {}).get("fixed", {})
    threads = (wasm or {}).get("threads", {})
    rows = [
        ("reach, quadrotor scenario, native (2 aircraft, 30 directions, 200 samples)", f.get("reach"), TARGETS["reach_native"]),
        ("reach, same, native, one thread (`REACHGUARD_THREADS=1`)", f.get("reachOneThread"), TARGETS["reach_native"]),
        ("reach, same, wasm in Node (result into typed arrays included)", (wasm or {}).get("reach"), TARGETS["reach_wasm"]),
        ("reach, same, wasm in Node, `tubes: false` (computed and summarised, no shapes into JS arrays)", (wasm or {}).get("reachWithoutTubes"), None),
        ("solve, whole pipeline, native", f.get("solve"), TARGETS["solve_native"]),
        ("solve, whole pipeline, wasm in Node", (wasm or {}).get("solve"), TARGETS["solve_wasm"]),
        (f"reach, threaded wasm in Node (`reachguard/threads`, {threads.get('threads', '?')} threads; typed arrays included)", threads.get("reach"), TARGETS["reach_wasm"]),
        ("reach, threaded wasm in Node, `tubes: false`", threads.get("reachWithoutTubes"), TARGETS["reach_wasm"]),
        (f"the typed arrays' floor: plain JS allocating and filling `Float64Array`s of the same {((wasm or {}).get('arrayFloor') or {}).get('bytes', 0) / 1e6:.1f} MB from a wasm memory, no engine (`bench/node-bench.mjs`)", (wasm or {}).get("arrayFloor"), None),
        ("solve, threaded wasm in Node", threads.get("solve"), TARGETS["solve_wasm"]),
        ("Part I at (tau, l*), native (Clarabel)", f.get("partOne"), TARGETS["part_one"]),
        ("certificate of the initial tubes, native", f.get("certify"), None),
        ("page: edit to finished redraw, Chromium", (page or {}).get("total"), TARGETS["page"]),
    ]
    out = ["| what | median (min-max) | target | |", "|---|---|---|---|"]
    for what, stat, target in rows:
        value = stat["median"] if stat else None
        out.append(f"| {what} | {ms(stat)} | {f'< {target:g} ms' if target else ''} | {verdict(value, target) if target else ''} |")
    modules = [("`reachguard_bg.wasm`", wasm), ("`threads/reachguard_bg.wasm`", threads)] if wasm else []
    for name, sizes in modules:
        if "wasmBytes" not in sizes:
            continue
        for key, what in (("wasmBytes", name), ("wasmGzipBytes", f"{name} gzipped (level 9)")):
            target = TARGETS["wasm_bytes" if key == "wasmBytes" else "wasm_gzip_bytes"]
            out.append(f"| {what} | {sizes[key]:,} bytes | < {target:,} bytes | {verdict(sizes[key], target)} |")
    if f.get("reachGflops"):
        out += ["", f"The reach recursion of the quadrotor scenario does {f['reachFlops'] / 1e6:.1f} Mflop "
                f"(counted per kernel in `examples/bench_suite.rs`) at **{f['reachGflops']:.2f} GFlop/s** "
                f"on {(m or {}).get('cores', '?')} cores (natively the two aircraft's tubes run on a thread "
                "each; the plain wasm build has one thread, the threaded one a worker per core)."]
    if f.get("reach"):
        out += [f"The paper's MATLAB run of the same reach sets took {PAPER_SECONDS:.0f} s (3.4 GHz): "
                f"{PAPER_SECONDS * 1e3 / f['reach']['median']:,.0f}x the native median here."]
    return out


def fit_slope(xs, ys) -> float | None:
    pairs = [(x, y) for x, y in zip(xs, ys) if x > 0 and y and y > 0]
    if len(pairs) < 2:
        return None
    lx, ly = np.log([p[0] for p in pairs]), np.log([p[1] for p in pairs])
    return float(np.polyfit(lx, ly, 1)[0])


def scaling_section(native, wasm_points, plots: Path, link_prefix: str) -> list[str]:
    if not native or not native.get("scaling"):
        return ["Scaling: not measured."]
    wasm_by_name = {p["scenario"]: p for p in (wasm_points or [])}
    points = native["scaling"]
    out = [
        f"Random systems (`random_system` in `examples/bench_suite.rs`, seed {native['seed']}): "
        "*stable* `A = Q D Q' + K` with `D` uniform in [-2, -0.1] and a skew `K`; *marginal* chains "
        "of double integrators with a skew velocity coupling; *stiff* like stable with `D` "
        "log-spaced from -0.1 to -1000. Each sweep varies one size from n = 10, 30 directions, 200 "
        "samples, 2 aircraft. Reach and verification (the certificate of all pairs) are timed "
        "natively and in wasm (Node, one process per scenario; in wasm reach and verification are "
        "one call); synthesis (the whole `solve`, two aircraft, up to n = 32, 64 directions, 1000 "
        "samples) natively and in wasm. Peak memory: native "
        "peak resident set during reach (process baseline included); wasm linear memory at the end "
        "(it only grows).",
        "",
    ]
    plots.mkdir(parents=True, exist_ok=True)
    for sweep, axis in SWEEP_AXIS.items():
        rows = [p for p in points if p["sweep"] == sweep]
        if not rows:
            continue
        key = {"stateDim": "stateDim", "directions": "directions", "samples": "samples", "aircraft": "aircraft"}[sweep]
        out += [f"### {axis}", "", "| family | " + axis + " | reach native | reach wasm | verify native | reach + verify wasm | synthesis native | synthesis wasm | peak RSS | wasm memory | GFlop/s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        slopes = []
        for family in sorted({p["family"] for p in rows}):
            fam = [p for p in rows if p["family"] == family]
            xs = [p[key] for p in fam]
            series = {
                "reach native": [p["reach"]["median"] for p in fam],
                "reach wasm": [wasm_by_name.get(p["scenario"], {}).get("reach", {}).get("median") for p in fam],
                "verify native": [p["verify"]["median"] for p in fam],
                "synthesis native": [(p.get("synthesis") or {}).get("median") for p in fam],
                "synthesis wasm": [wasm_by_name.get(p["scenario"], {}).get("synthesis", {}).get("median") for p in fam],
                "reach + verify wasm": [wasm_by_name.get(p["scenario"], {}).get("reachAndVerify", {}).get("median") for p in fam],
            }
            style = {"stable": "-", "marginal": "--", "stiff": ":"}.get(family, "-")
            for colour, (label, ys) in enumerate(series.items()):
                if any(y for y in ys):
                    ax.loglog([x for x, y in zip(xs, ys) if y], [y for y in ys if y], marker="o", linestyle=style,
                              color=f"C{colour}", label=f"{family}: {label}")
                    slope = fit_slope(xs, ys)
                    if slope is not None:
                        slopes.append(f"{family} {label} {slope:.2f}")
            for p in fam:
                w = wasm_by_name.get(p["scenario"], {})
                synth = p.get("synthesis")
                synth_text = f"{synth['median']:.3g} ms ({synth.get('outcome')})" if synth else "-"
                rss = f"{p['reachPeakBytes'] / 2**20:.0f} MiB" if p.get("reachPeakBytes") else "-"
                mem = f"{w['memoryBytes'] / 2**20:.0f} MiB" if w.get("memoryBytes") else "-"
                wasm_reach = f"{w['reach']['median']:.3g} ms" if w.get("reach") else "-"
                # The wasm API certifies what it computed, so reach and verification are timed together.
                wasm_verify = f"{w['reachAndVerify']['median']:.3g} ms" if w.get("reachAndVerify") else "-"
                wasm_synth = f"{w['synthesis']['median']:.3g} ms" if w.get("synthesis") else "-"
                out.append(f"| {family} | {p[key]} | {p['reach']['median']:.3g} ms | {wasm_reach} | {p['verify']['median']:.3g} ms | {wasm_verify} | {synth_text} | {wasm_synth} | {rss} | {mem} | {p['reachGflops']:.2f} |")
        ax.set_xlabel(axis)
        ax.set_ylabel("time (ms), median")
        ax.set_title(f"scaling in {axis}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
        fig.tight_layout()
        name = f"scaling-{sweep}.png"
        fig.savefig(plots / name, dpi=110)
        plt.close(fig)
        out += ["", f"Fitted log-log slopes: {'; '.join(slopes)}.", "", f"![scaling in {axis}]({link_prefix}{name})", ""]
    return out


def stat_s(stat) -> str:
    return f"{stat['median']:.3g} s ({stat['min']:.3g}-{stat['max']:.3g}, {stat.get('runs', '?')} runs)"


def et_section(et, native) -> list[str]:
    if not et:
        return ["The Ellipsoidal Toolbox port: not measured."]
    ours = (native or {}).get("peerComparable", {})
    out = [
        f"`reach_ea` / `reach_ia` of `ellipsoidal-toolbox` {et['versions'].get('ellipsoidal-toolbox')} "
        f"(Python {et['versions'].get('python')}, scipy {et['versions'].get('scipy')}; its ODEs by scipy's "
        "`solve_ivp` at the package's tolerances) on aircraft A of each paper scenario: the same "
        "`A`, `B`, initial and control sets, the engine's 30 initial directions (`goodCurves` at "
        "sample 0) and its sample times (`python/peers/ellipsoidal_toolbox_bench.py`, data from "
        "`reachguard reach`). Ours: the same aircraft's tube natively (`examples/bench_suite.rs`), with "
        "the engine's default threads (a tube is split over the cores from a work of 150,000, its "
        "stored numbers, times 3 with internals: these outer tubes, 331,650 and 189,630 numbers, and "
        "the full ones run on both) and forced to one thread (`REACHGUARD_THREADS=1`); "
        "the peer runs on one.",
        "",
        "| scenario | peer `reach_ea` (external, all directions) | ours, external only (default threads) | ratio | ours, external only, one thread | ratio | ours, external + internal | peer `reach_ia` per direction | peer `reach_ia`, all directions |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, sc in et["scenarios"].items():
        t = sc["timing"]
        peer = t["peer_reach_ea_s"]
        mine = ours.get(key, {})
        outer = mine.get("outer")
        ratio = f"**{peer['median'] * 1e3 / outer['median']:,.0f}x**" if outer else "-"
        single = mine.get("outerOneThread")
        single_ratio = f"**{peer['median'] * 1e3 / single['median']:,.0f}x**" if single else "-"
        ia = t.get("peer_reach_ia_s_per_direction")
        timed = len(t.get("peer_reach_ia_directions_timed", []))
        ia_text = f"{stat_s(ia)} ({timed} of {sc['directions']} directions timed)" if ia else "-"
        measured = t.get("peer_reach_ia_measured_all_directions_s")
        extrapolated = t.get("peer_reach_ia_extrapolated_all_directions_s")
        total = f"{measured:,.0f} s (all timed)" if measured else f"{extrapolated:,.0f} s (extrapolated)" if extrapolated else "-"
        out.append(
            f"| {sc['scenario']} (n = {sc['n']}, {sc['samples'] + 1} samples) | {stat_s(peer)} | {ms(outer)} | {ratio} | {ms(single)} | {single_ratio} | {ms(mine.get('full'))} | {ia_text} | {total} |"
        )
    out += [
        "",
        "Accuracy against the exact support (an independent quadrature in `python/peers/reference.py`), "
        "along each approximation's own direction `l(t)` at every sample, relative to the exact "
        "half-width; and Monte Carlo trajectories (random and extremal, the same for both tools) "
        "against every external ellipsoid:",
        "",
        "| scenario | external excess, median / max: ours | peer | external below the exact support (not outer; > 1e-9 / 1e-6 / 1e-3 rel.): ours | peer | Monte Carlo points outside an external: ours | peer | internal deficit, median: ours | peer | internal above the exact support (not inner): ours | peer |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    def get(d, *keys):
        for k in keys:
            if not isinstance(d, dict) or k not in d:
                return None
            d = d[k]
        return d

    def counts(d) -> str:
        return "/".join(str(v) for v in d.values()) if d else "-"

    def num(v) -> str:
        return f"{v:.2e}" if v is not None else "-"

    for sc in et["scenarios"].values():
        ext, inn, mc = sc["accuracy"]["external"], sc["accuracy"]["internal"], sc.get("monte_carlo", {})
        mc_text = lambda who: f"{counts(get(mc, who, 'violations'))} of {get(mc, who, 'checked') or 0:,}"  # noqa: E731
        out.append(
            f"| {sc['scenario']} | {num(get(ext, 'ours', 'excess_rel_median'))} / {num(get(ext, 'ours', 'excess_rel_max'))} | "
            f"{num(get(ext, 'peer', 'excess_rel_median'))} / {num(get(ext, 'peer', 'excess_rel_max'))} | {counts(get(ext, 'ours', 'below_exact'))} | "
            f"{counts(get(ext, 'peer', 'below_exact'))} | {mc_text('ours')} | {mc_text('peer')} | {num(get(inn, 'ours', 'deficit_rel_median'))} | "
            f"{num(get(inn, 'peer', 'deficit_rel_median'))} | {counts(get(inn, 'ours', 'above_exact'))} | {counts(get(inn, 'peer', 'above_exact'))} |"
        )
    for sc in et["scenarios"].values():
        c = sc["accuracy"]["external"]["comparison"]
        out.append(
            f"\n{sc['scenario']}: the peer's external support is smaller than ours at {c['peer_tighter']} of "
            f"{c['peer_tighter'] + c['ours_tighter'] + c['tie']} (direction, sample) pairs, {c['peer_tighter_by_leaving_the_set']} of them "
            f"by cutting into the reach set; where it is smaller and still outer, by at most {c['peer_sound_gain_rel_max']:.1e} of the half-width."
        )
    return out


def cvxpy_section(cv, native) -> list[str]:
    if not cv:
        return ["cvxpy: not measured."]
    ours = (native or {}).get("peerComparable", {})
    out = [
        "The final stage programs of each method, exported by `reachguard solve --export-problems` and "
        "rebuilt in cvxpy as the paper writes them (`python/peers/cvxpy_bench.py`); cvxpy's time is "
        "the whole call, canonicalisation shown apart. Ours: the same exported programs solved by "
        "the engine's conic builder and Clarabel (`examples/bench_suite.rs`).",
        "",
        "| scenario | method | stage | ours | cvxpy + Clarabel (canonicalisation) | ratio | cvxpy + SCS | objective vs ours (rel.) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, methods in cv["results"].items():
        for method, r in methods.items():
            mine = {(s["stage"], s["aircraft"]): s["solve"] for s in ours.get(key, {}).get("stages", {}).get(method, [])}
            for st in r.get("stages", []):
                cl, scs = st["solvers"].get("clarabel", {}), st["solvers"].get("scs", {})
                own = mine.get((st["stage"], st["aircraft"]))
                total = cl.get("total_ms")
                ratio = f"{total['median'] / own['median']:.1f}x" if total and own else "-"
                agree = cl.get("agreement", {}).get("objective_rel_diff")
                scs_text = f"{scs['total_ms']['median']:.3g} ms ({scs.get('status')})" if scs.get("total_ms") else "-"
                out.append(
                    f"| {key} | {method} | {st['stage']} ({st['aircraft']}, {st['rows']} rows) | {ms(own)} | "
                    f"{total['median']:.3g} ms ({cl['canon_ms']['median']:.3g}) | {ratio} | {scs_text} | {agree:.1e} |"
                    if total else f"| {key} | {method} | {st['stage']} | {ms(own)} | - | - | {scs_text} | - |"
                )
    return out


NOTES = """## Notes (where the time goes: `perf` profiles of the native code, 2026-12-16 and -17)

- Reach (one thread, quadrotor): the lane kernels are nearly all of it, compiled at run time
  for the widest vector instructions the CPU has (AVX2 when these profiles were taken,
  AVX-512 on the machines since; the same bits as SSE2 and wasm). The internal recursion's step (`Phi M`, `M' l`, the reflections)
  about a third, storing each sample another third, the external step (`Phi X Phi'` on its
  pattern, the weights) 14% (2026-12-17; since 2026-12-18 the internal shapes are kept as their
  factors `M` and `M M'`, 18% of the one-thread instructions, is formed only where read). The shapes are stored lane-interleaved, as the
  kernels hold them (each sample a few whole-lane copies), and a tube run on one thread appends
  its storage block by block instead of zeroing it all first; what remains of the memory's cost
  is its first writes (about 9% of a one-thread full tube, as `memset` of each appended block:
  leaving the storage uninitialised only moved it into the copies). The kernels' multiply and
  add stay separate (no FMA), so that native and wasm agree bit for bit: that halves the
  arithmetic rate the vector units could give. Each lane's sums keep their order too, so the
  only independent add chains are the lanes: natively 16 good curves advance at once (four
  256-bit registers; 10% faster than 8 here), in wasm 8 (16 were no faster in V8). The tubes
  store the external shapes on their pattern and the internal ones as factors (2 aircraft x 32
  lanes x 201 samples x (23 + 100) doubles, 12.7 MB), or packed (55 doubles) for a caller that
  reads them all.
- wasm: the module is built for size (opt-level "s", the kernels crate at 3, whose steps stay
  separate functions there: inlined they were larger and slower in V8) and with `simd128`. In Node `reach` includes unpacking the shapes to full matrices and copying them
  into `Float64Array`s (19 MB, V8 zero-fills them first): about a third of the call; the
  kernels about 40%. Without the arrays (`tubes: false`, what the page asks for) the kernels
  are about three quarters: the internal step 36%, storing the samples 20%, the external step
  16% (Node's profiler, 2026-12-18).
- Threaded wasm (`reachguard/threads`, 2026-12-18): one thread of wasm runs these kernels
  slower than native SSE2 code (128-bit vectors, like `simd128`) does; natively on one thread
  with the kernels forced to SSE2 the quadrotor tubes took 4.2-4.6 ms and `solve` 28-30 ms, so
  the plain module could not meet 5 ms and 40 ms by tuning. The threaded build splits a call
  over a worker per core exactly as natively: the two aircraft's tubes, the initial
  certificate beside the planning, Part II beside the next round's tubes. Its allocator is the
  standard one behind a per-thread cache of small blocks (`alloc-cache/`): the standard one
  takes a spin lock per call, and two threads spent 8.4 ms of CPU per `solve` in it (0.7 ms on
  one); with the cache `solve` went from 43-45 to 36 ms. The module is rebuilt with std's
  `optimize_for_size` and panics that trap at once (no message to format: wasm32 has nowhere
  to print it), 380,240 -> 333,312 bytes gzipped at the same speed. `reach` with its typed
  arrays stays above 5 ms on either build (the next note).
- Where the threaded `reach` with its typed arrays spends its time (2026-12-21, medians of 300
  alternating calls in one Node process, three runs with the builds in rotated order): 3.8 ms
  computed without the shapes (`tubes: false`); about 4.7 ms computing every shape (the inner
  ones formed as `M M'` at every sample) with the arrays' unpacking and copying taken out of
  the build; about 6.6 ms with the unpacking to full matrices (20.3 MB) but not the copy into
  JS; 9.4-11.2 ms as shipped. The copy into new `Float64Array`s is about 4 ms of it, and even
  views into the module's memory instead (no copy) would leave the call above 5 ms. On the
  Zen 5 machine (2026-12-24, the same method, probe 20 ms): 3.1 ms without the shapes, 3.9-4.3
  ms computing every shape with the unpacking and copying taken out (6.9 in a slow run), 8.0-9.2
  ms as shipped (11.6). The floor row reads about 2 ms on this machine (6.75 ms on the Zen 4
  one), so computing the shapes and then only copying them would still take about 6 ms.
- The host's speed changes for seconds at a time, more than the probe shows: with the probe at
  15 ms (2026-12-21), four Node processes each timed 15 runs of 10 plain-build `reach` calls
  (`tubes: false`) in a row. After each first run (warm-up) the runs' medians ranged 6.0-9.9
  ms, most near 6.2 ms or near 9.4 ms, with up to ten runs in a row near 9.4 ms; in six other
  processes the medians of 25 `solve` calls ranged 39-57 ms. A median within about 1.2x of its
  target (the plain `solve`) is met or missed by the host; the instruction counts above are not.
- The page: the edit-to-redraw time is two web workers at once, one running `reach` with the
  drawings in the module (`tubes: false`, no shape crosses into JS), the other `certify` (outer
  tubes and the certificate); then transfer and drawing (about 10 ms). Timed after 5 untimed
  edits: V8 moves the module's hot functions to its optimising compiler during the first calls.
- Certificate: for the samples the externals alone do not prove, the rigorous per-step bound
  (`O(k)` per direction at sample `k`) and the random search for a separating direction.
- Synthesis: `solve` runs rounds of Part I + Part II, the final tubes (outer only) and their
  certificates; the quadrotor runs six rounds (three at `k = 1`, whose third Part II is
  infeasible, three at `k = 0.25`), ten conic programs (the last round repeats its Part I,
  which is kept). Since every row of the quadrotor's programs is one second-order cone (the
  steps' roots are parallel along its horizontal directions: 80 rows, 24 variables; they were
  700 and 180), Clarabel is about a fifth of a one-thread `solve` (perf, 2026-12-17: about
  1 ms per program, 15-23 iterations; the PSD cones' eigenvalues for the step lengths 5%, the
  KKT factorisations 4%), the certificates 31% (the direction search at failing samples 10%,
  the interval bounds' set-up 6% and their growth 5%, the rigorous 3 x 3 bounds 4%), the
  tubes 20% (zeroing their storage 5%), the support data of the constraints 16%. In wasm (one
  thread, Node's profiler) the certificates are 36% and the initial one 13% more (natively
  it runs beside the planning), Part I and II 24%, the tubes 21%.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--in", dest="directory", required=True, type=Path)
    parser.add_argument("--md", required=True, type=Path)
    parser.add_argument("--plots", required=True, type=Path)
    args = parser.parse_args()
    d = args.directory
    machine, native, wasm = load(d, "machine.json"), load(d, "native.json"), load(d, "wasm-fixed.json")
    probes, counts = load(d, "probe.json"), load(d, "counts.json")
    wasm_points, page = load(d, "wasm-scaling.jsonl"), load(d, "page.json")
    et, cv = load(d, "peers-et.json"), load(d, "peers-cvxpy.json")
    link_prefix = os.path.relpath(args.plots, args.md.parent) + "/"
    lines = [
        "# Benchmarks",
        "",
        "Generated by `bash scripts/bench.sh` from one run on this machine (`--quick` runs tiny "
        "sizes into `target/bench-quick/` and leaves this file alone). Timings are medians with "
        "min-max over the runs stated; ratios to peers come from the same run.",
        "",
        *machine_section(machine, native, probes),
        "",
        "## The targets of issues 2-5 (quadrotor scenario)",
        "",
        *targets_section(native, wasm, page, machine),
        "",
        *counts_section(counts),
        "",
        "## Peers on identical problems",
        "",
        "### The Ellipsoidal Toolbox's Python port (`ellipsoidal-toolbox` 1.0.0)",
        "",
        *et_section(et, native),
        "",
        "### cvxpy on Part I and Part II",
        "",
        *cvxpy_section(cv, native),
        "",
        "## Scaling",
        "",
        *scaling_section(native, wasm_points, args.plots, link_prefix),
        "",
        NOTES,
    ]
    args.md.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.md} and plots in {args.plots}")


if __name__ == "__main__":
    main()
