// The page: keeps the scenario JSON (the one source of truth; the controls edit it), asks the
// workers for tubes ("reach") or a synthesis ("solve"), and draws the chosen view. No engine logic
// here: the sets come from the package's project(), the certificate from the engine.
import { drawPlane, draw3d, drawControlSets } from "./render.js";
import { SvgContext } from "./svg.js";
import { encodeState, decodeState } from "./share.js";

const $ = (id) => document.getElementById(id);
const BUILT_IN = ["quadrotor-pair", "fixedwing-pair"];
const HIT_RADIUS = 12; // px around a start point that starts a drag
const KEY_STEP = 0.02; // of the plot's width, per arrow key
const TURN_STEP = 0.1; // rad per arrow key in 3-D
const EDIT_DEBOUNCE_MS = 150;

const state = {
  mode: "reach", // what edits recompute: the original tubes, or the synthesis
  view: "plane",
  show: "after",
  camera: { yaw: -0.6, pitch: 0.9 },
  reply: null,
  selected: 0, // the aircraft the arrow keys move
  drag: null,
  bounds: null, // the plane view's world bounds, kept after a drag so the view does not jump
  frames: [],
};
const api = { computations: 0, timings: [], state };
window.__reachguard = api;

// ---- The workers: one computation at a time; while it runs, only the newest request waits.
// An edit of the original tubes ("reach") is split in two: the tubes and their drawings in the
// first worker, the certificate (which needs only the outer tubes) in the second, at the same
// time on another core; the reply is drawn once both are in.

// With the threaded build (a cross-origin isolated page) the first worker's pool takes every core
// and the certificate worker's one thread (`?workers=1`), since the two mostly run together.
const newWorker = (query = "") => new Worker(new URL(`./worker.js${query}`, import.meta.url), { type: "module" });
const worker = newWorker();
const verifier = newWorker("?workers=1");
let lastId = 0;
let busy = false;
let queued = null;
let parts = null; // the replies to the running computation: { id, split, main, certificate }
const exports = new Map(); // id -> resolve, for downloads

function post(message) {
  busy = true;
  const split = message.kind === "reach";
  parts = { id: message.id, split, main: null, certificate: null };
  if (split) {
    worker.postMessage({ ...message, certificate: false });
    verifier.postMessage({ id: message.id, kind: "certify", scenario: message.scenario });
  } else {
    worker.postMessage(message);
  }
}

function send(message) {
  message.id = ++lastId;
  performance.mark(`edit-${message.id}`);
  document.body.dataset.state = "computing";
  if (busy) queued = message;
  else post(message);
}

function compute() {
  send({ kind: state.mode, scenario: $("scenario-json").value, views: [state.view] });
}

function reproject() {
  send({ kind: "project", views: [state.view] });
}

function exportResult() {
  const id = ++lastId;
  return new Promise((resolve, reject) => {
    exports.set(id, { resolve, reject });
    worker.postMessage({ id, kind: "export" });
  });
}

/** The reply of a split computation: the first worker's, with the second's certificate. */
function joined({ main, certificate }) {
  if (!main.ok) return main;
  if (!certificate.ok) return certificate;
  const reply = main.reply;
  reply.before.certificate = certificate.reply.certificate;
  reply.computeMs = Math.max(reply.computeMs, certificate.reply.computeMs);
  return main;
}

function arrived(data, part) {
  if (!parts || data.id !== parts.id) return;
  parts[part] = data;
  if (!parts.main || (parts.split && !parts.certificate)) return;
  const reply = parts.split ? joined(parts) : parts.main;
  parts = null;
  busy = false;
  const newer = queued;
  queued = null;
  if (newer) post(newer);
  // A reply overtaken by a newer request is still drawn (a drag shows progress), but the page
  // stays "computing" until the newest one is in.
  received(reply, !newer);
}

worker.onmessage = ({ data }) => {
  if (exports.has(data.id)) {
    const { resolve, reject } = exports.get(data.id);
    exports.delete(data.id);
    data.ok ? resolve(data.reply.text) : reject(new Error(data.error.message));
    return;
  }
  arrived(data, "main");
};
verifier.onmessage = ({ data }) => arrived(data, "certificate");

// A worker that dies (or a reply that cannot be read) fails the running computation instead of
// leaving the page "computing".
for (const [w, part] of [[worker, "main"], [verifier, "certificate"]]) {
  const fail = (message) => () => parts && arrived({ id: parts.id, ok: false, error: { code: "internal", message, path: "" } }, part);
  w.onerror = fail("the engine's worker stopped");
  w.onmessageerror = fail("the engine's reply could not be read");
}

function received(data, final) {
  if (final) api.computations += 1;
  if (!data.ok) {
    if (!final) return;
    const { code, message, path } = data.error;
    $("error").textContent = `${code}: ${message}${path ? ` (at ${path})` : ""}`;
    document.body.dataset.state = "error";
    return;
  }
  $("error").textContent = "";
  const reply = data.reply;
  state.reply = reply;
  const slider = $("time");
  const max = String(reply.before.plane[0].samples.length - 1);
  // A new grid or the first solve shows the tube up to the closest time (the paper's view of
  // the encounter); an edit keeps the chosen time.
  if (slider.max !== max || (reply.kind === "solve" && state.lastKind !== "solve")) {
    slider.max = max;
    const closest = reply.before.plane[0].samples.indexOf(reply.closest?.[0]?.sample ?? reply.solved?.encounter?.sample);
    slider.value = String(closest >= 0 ? closest : max);
  }
  state.lastKind = reply.kind;
  $("show-choice").disabled = !reply.after;
  render();
  report();
  if (!final) return;
  performance.mark(`drawn-${data.id}`);
  const m = performance.measure(`edit-to-redraw-${data.id}`, `edit-${data.id}`, `drawn-${data.id}`);
  api.timings.push({ kind: reply.kind, view: state.view, totalMs: m.duration, computeMs: reply.computeMs, threads: reply.threads });
  document.body.dataset.state = "ready";
  scheduleUrlUpdate();
}

// ---- Drawing.

function panels(reply) {
  if (!reply.after) return [{ title: reply.kind === "solve" ? "original control sets (synthesis failed)" : "original control sets", side: reply.before }];
  const before = { title: "before: original control sets", side: reply.before };
  const after = { title: "after: synthesised control sets", side: reply.after };
  return { before: [before], after: [after], compare: [before, after] }[state.show];
}

/** Start points of the aircraft (world, plotted axes): sample 0 of the drawn tubes, or the drag. */
function starts(side) {
  return side.plane.map((d, i) => (state.drag?.aircraft === i ? state.drag.pos : [d.centers[0], d.centers[1]]));
}

function scene(reply) {
  const shown = panels(reply);
  const upto = Number($("time").value);
  const samples = reply.before.plane[0].samples;
  return {
    panels: shown,
    upto,
    uptoSample: samples[Math.min(upto, samples.length - 1)],
    closest: reply.closest?.[0]?.sample ?? reply.solved?.encounter?.sample,
    separation: reply.separation,
    starts: starts(shown[0].side),
    selected: state.selected,
    axisNames: reply.axisNames,
    times: reply.times,
    camera: state.camera,
    controlSets: reply.controlSets,
    bounds: state.bounds,
  };
}

/** Draws the current view on `ctx` (the canvas, or an SVG recorder); returns the panel frames. */
function paint(ctx, width, height) {
  const reply = state.reply;
  const s = scene(reply);
  if (state.view === "3d") {
    if (reply.positionAxes.length >= 3 && s.panels.some((p) => !p.side.solid)) {
      reproject(); // the 3-D shapes are projected on demand
      return [];
    }
    return draw3d(ctx, width, height, s);
  }
  if (state.view === "controls") return drawControlSets(ctx, width, height, s);
  return drawPlane(ctx, width, height, s);
}

function render() {
  if (!state.reply) return;
  const canvas = $("plot");
  state.frames = paint(canvas.getContext("2d"), canvas.width, canvas.height);
  const t = state.reply.times[state.reply.before.plane[0].samples[Number($("time").value)]];
  $("time-label").textContent = `t = ${t.toFixed(2)} s`;
  const label = { plane: `Reach tubes projected on the ${state.reply.axisNames.slice(0, 2).join("–")} plane`, "3d": "Reach tubes in 3-D", controls: "Original and synthesised control sets, projected on pairs of inputs" }[state.view];
  canvas.setAttribute("aria-label", label);
}

// ---- The certificate panel.

function shownCertificate(reply) {
  return reply.after && state.show !== "before" ? reply.after.certificate : reply.before.certificate;
}

function report() {
  const reply = state.reply;
  const c = shownCertificate(reply);
  const pair = c?.pairs?.[0];
  const box = $("certificate");
  box.textContent = c?.certified ? "certified" : "not certified";
  box.className = c?.certified ? "yes" : "no";
  const lines = [];
  if (pair) {
    lines.push(`least margin ${pair.minMargin.toFixed(3)} m at t = ${pair.minMarginTime.toFixed(2)} s (${pair.minMarginAt})`);
    lines.push(`${pair.failedSamples} samples and ${pair.failedIntervals} intervals fail`);
  }
  const s = reply.solved;
  if (s) {
    lines.push(`outcome: ${s.outcome.replaceAll("_", " ")}; k = ${s.k.toPrecision(3)}; method ${s.method}; ${s.roles[0]} yields`);
    for (const a of s.attempts) {
      lines.push(`k = ${a.k.toPrecision(3)}: part I ${a.partOne.status}, part II ${a.partTwo.status}${a.certified === null ? "" : a.certified ? ", certified" : ", not certified"}`);
    }
    for (const set of s.controlSets) lines.push(`${set.name}: control set volume x ${Math.exp(set.logVolumeRatio).toPrecision(3)}`);
    if (s.outcome === "part_two_failed") lines.push(`${s.roles[1]} cannot keep the separation inside its control set, even after ${s.roles[0]} gave way (every k tried).`);
    if (s.outcome === "part_one_failed") lines.push(`${s.roles[0]} cannot keep away from ${s.roles[1]}'s nominal path inside its control set (every k tried).`);
    if (s.outcome === "not_certified") lines.push("Control sets were found, but the verifier could not certify the separation over the whole horizon.");
  } else {
    lines.push("Tubes of the original control sets. Press Solve to synthesise smaller ones.");
  }
  lines.push(`computed in ${reply.computeMs.toFixed(0)} ms`);
  $("details").textContent = lines.join("\n");
}

// ---- The scenario JSON and the controls that edit it.

function parsedScenario() {
  try {
    return JSON.parse($("scenario-json").value);
  } catch {
    return null;
  }
}

function syncControls() {
  const s = parsedScenario();
  if (!s) return;
  $("separation").value = String(s.separation ?? "");
  $("k").value = String(s.synthesis?.k ?? 1);
  $("method").value = s.synthesis?.method ?? "exactSupport";
  $("directions").value = String(s.directions?.count ?? 30);
  const names = (s.aircraft ?? []).map((a) => a.name);
  const yielding = $("yielding");
  if ([...yielding.options].map((o) => o.value).join() !== names.join()) {
    yielding.replaceChildren(...names.map((n) => new Option(n, n)));
  }
  yielding.value = s.synthesis?.yielding ?? names[1] ?? "";
}

/** Applies `change` to the scenario JSON and recomputes; the engine reports malformed JSON. */
function editScenario(change) {
  const s = parsedScenario();
  if (s) {
    change(s);
    $("scenario-json").value = JSON.stringify(s, null, 2);
    syncControls();
  }
  compute();
}

const round = (v) => Math.round(v * 1e4) / 1e4;

/** Moves aircraft `i`'s start by `(dx, dy)` metres along the plotted axes. */
function moveStart(i, dx, dy) {
  const axes = state.reply.positionAxes;
  editScenario((s) => {
    const a = s.aircraft?.[i];
    if (!a) return;
    if (Array.isArray(a.model?.start)) {
      a.model.start = [round(a.model.start[0] + dx), round(a.model.start[1] + dy)];
    } else if (Array.isArray(a.initialSet?.center)) {
      a.initialSet.center[axes[0]] = round(a.initialSet.center[axes[0]] + dx);
      a.initialSet.center[axes[1]] = round(a.initialSet.center[axes[1]] + dy);
    }
  });
}

/**
 * A number input that edits the scenario through `apply`; `current` reads the value it shows,
 * so a change event without a new value (a blur after the page set it) recomputes nothing.
 */
function numberControl(id, current, apply) {
  $(id).addEventListener("change", () => {
    const text = $(id).value;
    const v = Number(text);
    const s = parsedScenario();
    if (s && text !== "" && v === current(s)) return;
    editScenario((scenario) => apply(scenario, text === "" || !Number.isFinite(v) ? text : v));
  });
}

numberControl("separation", (s) => s.separation, (s, v) => { s.separation = v; });
numberControl("k", (s) => s.synthesis?.k ?? 1, (s, v) => { s.synthesis = { ...s.synthesis, k: v }; });
numberControl("directions", (s) => s.directions?.count ?? 30, (s, v) => { s.directions = { ...s.directions, count: v }; delete s.directions.vectors; });
$("method").addEventListener("change", () => editScenario((s) => { s.synthesis = { ...s.synthesis, method: $("method").value }; }));
$("yielding").addEventListener("change", () => editScenario((s) => { s.synthesis = { ...s.synthesis, yielding: $("yielding").value }; }));

let editTimer = null;
$("scenario-json").addEventListener("input", () => {
  clearTimeout(editTimer);
  editTimer = setTimeout(() => {
    syncControls();
    markCustom();
    compute();
  }, EDIT_DEBOUNCE_MS);
});

function markCustom() {
  const name = parsedScenario()?.name;
  $("scenario-select").value = BUILT_IN.includes(name) ? name : "custom";
}

$("scenario-select").addEventListener("change", () => {
  if ($("scenario-select").value === "custom") return;
  const url = new URL(location.href);
  url.searchParams.set("scenario", $("scenario-select").value);
  url.hash = "";
  history.replaceState(null, "", url);
  loadBuiltIn($("scenario-select").value);
});

$("solve").addEventListener("click", () => { state.mode = "solve"; state.show = "after"; state.bounds = null; checkRadio("show", "after"); compute(); });
$("reach").addEventListener("click", () => { state.mode = "reach"; state.bounds = null; compute(); });
// A double click fits the plane view to the tubes again after a drag.
$("plot").addEventListener("dblclick", () => { state.bounds = null; render(); });

function checkRadio(name, value) {
  document.querySelector(`input[name=${name}][value="${value}"]`).checked = true;
}

for (const input of document.querySelectorAll("input[name=view]")) {
  input.addEventListener("change", () => { state.view = input.value; render(); scheduleUrlUpdate(); });
}
for (const input of document.querySelectorAll("input[name=show]")) {
  input.addEventListener("change", () => { state.show = input.value; render(); report(); });
}

// ---- Time.

$("time").addEventListener("input", render);
let playing = null;
function stopPlaying() {
  clearInterval(playing);
  playing = null;
  $("play").textContent = "Play";
}
$("play").addEventListener("click", () => {
  if (playing) return stopPlaying();
  $("play").textContent = "Pause";
  $("time").value = "0";
  playing = setInterval(() => {
    const t = $("time");
    if (Number(t.value) >= Number(t.max)) return stopPlaying();
    t.value = String(Number(t.value) + 1);
    render();
  }, 40);
});

// ---- Dragging start points, and the keyboard on the plot.

function canvasPoint(event) {
  const canvas = $("plot");
  const r = canvas.getBoundingClientRect();
  return [((event.clientX - r.left) * canvas.width) / r.width, ((event.clientY - r.top) * canvas.height) / r.height];
}

function startAt(px, py) {
  const frame = state.frames[0];
  if (!frame || state.view !== "plane") return -1;
  const points = starts(panels(state.reply)[0].side);
  let best = -1, bestDistance = HIT_RADIUS;
  points.forEach(([x, y], i) => {
    const [sx, sy] = frame.map(x, y);
    const d = Math.hypot(sx - px, sy - py);
    if (d <= bestDistance) [best, bestDistance] = [i, d];
  });
  return best;
}

$("plot").addEventListener("pointerdown", (event) => {
  if (!state.reply) return;
  const [px, py] = canvasPoint(event);
  const i = startAt(px, py);
  if (i < 0) return;
  const frame = state.frames[0];
  // The frame stays put while dragging, so the point follows the pointer.
  state.drag = { aircraft: i, pos: frame.unmap(px, py), last: frame.unmap(px, py), frame };
  state.bounds = frame.fitted;
  state.selected = i;
  $("plot").setPointerCapture(event.pointerId);
  event.preventDefault();
});

$("plot").addEventListener("pointermove", (event) => {
  const drag = state.drag;
  if (!drag) return;
  const pos = drag.frame.unmap(...canvasPoint(event));
  const [dx, dy] = [pos[0] - drag.last[0], pos[1] - drag.last[1]];
  drag.pos = pos;
  drag.last = pos;
  moveStart(drag.aircraft, dx, dy);
  render();
});

function endDrag() {
  if (!state.drag) return;
  state.drag = null;
  render();
}
$("plot").addEventListener("pointerup", endDrag);
$("plot").addEventListener("pointercancel", endDrag);

$("plot").addEventListener("keydown", (event) => {
  if (!state.reply) return;
  if (event.key === "1" || event.key === "2") {
    state.selected = Number(event.key) - 1;
    render();
    return;
  }
  const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
  const step = arrows[event.key];
  if (!step) return;
  event.preventDefault();
  if (state.view === "3d") {
    state.camera = { yaw: state.camera.yaw + TURN_STEP * step[0], pitch: Math.max(-1.5, Math.min(1.5, state.camera.pitch + TURN_STEP * step[1])) };
    render();
  } else if (state.view === "plane" && state.frames[0]) {
    state.bounds ??= state.frames[0].fitted; // steps of one size: the view stays put, as in a drag
    const [x0, x1] = state.frames[0].bounds;
    moveStart(state.selected, KEY_STEP * (x1 - x0) * step[0], KEY_STEP * (x1 - x0) * step[1]);
  }
});

// ---- Downloads and the link.

function download(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

const fileStem = () => `${parsedScenario()?.name ?? "scenario"}-${state.mode}-${state.view}`;

$("download-json").addEventListener("click", async () => {
  try {
    download(new Blob([await exportResult()], { type: "application/json" }), `${fileStem()}.json`);
  } catch (e) {
    $("link-status").textContent = `no result to download: ${e.message}`;
  }
});
$("download-png").addEventListener("click", () => {
  $("plot").toBlob((blob) => download(blob, `${fileStem()}.png`), "image/png");
});
$("download-svg").addEventListener("click", () => {
  if (!state.reply) return;
  const canvas = $("plot");
  const svg = new SvgContext(canvas.width, canvas.height);
  paint(svg, canvas.width, canvas.height);
  download(new Blob([svg.toString()], { type: "image/svg+xml" }), `${fileStem()}.svg`);
});

let urlTimer = null;
function scheduleUrlUpdate() {
  clearTimeout(urlTimer);
  urlTimer = setTimeout(async () => {
    const hash = await encodeState({ scenarioText: $("scenario-json").value, mode: state.mode, view: state.view });
    history.replaceState(null, "", `${location.pathname}${location.search}${hash}`);
  }, 200);
}

$("copy-link").addEventListener("click", async () => {
  const hash = await encodeState({ scenarioText: $("scenario-json").value, mode: state.mode, view: state.view });
  const link = `${location.origin}${location.pathname}${hash}`;
  history.replaceState(null, "", link);
  try {
    await navigator.clipboard.writeText(link);
    $("link-status").textContent = "Link copied: it holds the scenario and the view.";
  } catch {
    $("link-status").textContent = `Link (copy it from the address bar): ${link.length} characters.`;
  }
});

// ---- Start.

async function loadBuiltIn(name) {
  state.bounds = null;
  const text = await (await fetch(new URL(`../scenarios/${name}.json`, import.meta.url))).text();
  $("scenario-json").value = text;
  $("scenario-select").value = name;
  syncControls();
  compute();
}

async function start() {
  const shared = await decodeState(location.hash).catch(() => null);
  if (!shared) return loadBuiltIn(new URLSearchParams(location.search).get("scenario") ?? BUILT_IN[0]);
  $("scenario-json").value = shared.scenarioText;
  state.mode = shared.mode === "solve" ? "solve" : "reach";
  state.view = ["plane", "3d", "controls"].includes(shared.view) ? shared.view : "plane";
  checkRadio("view", state.view);
  syncControls();
  markCustom();
  compute();
}

start();
