// Runs the engine off the main thread, so the page never freezes. Requests (all carry an `id`):
//   { kind: "reach" | "solve", scenario, views }  compute, then project for the views asked for
//   { kind: "project", views }                    project the tubes of the last computation again
//   { kind: "export" }                            the last result as JSON text (typed arrays as lists)
// Replies: { id, ok: true, reply } with typed arrays transferred, or { id, ok: false, error }.
// `views` lists "plane" (2-D outlines on the first two position axes) and "3d" (3-D shapes on
// three position axes; models with two position axes draw time as the third axis from "plane").
import init, { reach, solve, project } from "../pkg/reachguard.js";

const ready = init();
const POINTS = 72; // outline points per sample
const MAX_3D_SAMPLES = 25; // 3-D ellipsoids per aircraft: more only clutter the view

/** The last computation: its kind, the engine's result and the tubes behind it. */
let current = null;

function positionAxes(tubes) {
  return tubes[0].model.positionAxes;
}

/** The tube sets of one computation: `before` (original control sets) and `after`. */
function tubeSets(kind, result) {
  if (kind === "reach") return { before: result.aircraft, after: null };
  return { before: result.tubes.initial, after: result.tubes.final };
}

function drawingsOf(tubes, views) {
  const axes = positionAxes(tubes);
  const out = { plane: project(tubes, { axes: axes.slice(0, 2), points: POINTS }) };
  if (views.includes("3d") && axes.length >= 3) {
    const samples = tubes[0].centers.length / tubes[0].stateDim;
    const stride = Math.max(1, Math.ceil(samples / MAX_3D_SAMPLES));
    out.solid = project(tubes, { axes: axes.slice(0, 3), points: 3, stride });
  }
  return out;
}

function controlSetsOf(kind, result, tubes) {
  const names = (t) => t.model.inputNames;
  if (kind === "solve" && result.controlSets.length > 0) {
    return result.controlSets.map((c, i) => ({ ...c, inputNames: names(tubes.before[i]) }));
  }
  return tubes.before.map((t) => ({ name: t.name, original: t.controlSet, synthesised: null, inputNames: names(t) }));
}

/** What the page draws and reports, without the bulk tubes. */
function summary(kind, result, tubes, views) {
  const first = tubes.before[0];
  const axes = positionAxes(tubes.before);
  const reply = {
    kind,
    times: kind === "reach" ? result.times : Array.from(result.tubes.times),
    separation: result.separation,
    names: tubes.before.map((t) => t.name),
    positionAxes: axes,
    axisNames: axes.map((a) => first.model.stateNames[a]),
    closest: kind === "reach" ? result.closest : null,
    before: { certificate: kind === "reach" ? result.certificate : result.initial, ...drawingsOf(tubes.before, views) },
    after: tubes.after ? { certificate: result.finalCertificate, ...drawingsOf(tubes.after, views) } : null,
    controlSets: controlSetsOf(kind, result, tubes),
  };
  if (kind === "solve") {
    const { tubes: _bulk, ...solved } = result;
    reply.solved = solved;
  }
  return reply;
}

function transferables(reply) {
  const out = [];
  for (const side of [reply.before, reply.after]) {
    for (const list of [side?.plane, side?.solid]) {
      for (const d of list ?? []) out.push(d.centers.buffer, d.outer.buffer, d.inner.buffer);
    }
  }
  return out;
}

/** JSON of the last result: typed arrays become lists, so any JSON reader can load it. */
function exportText() {
  if (!current) throw Object.assign(new Error("nothing computed yet"), { code: "invalid_field", path: "" });
  const plain = (_key, value) => (ArrayBuffer.isView(value) ? Array.from(value) : value);
  return JSON.stringify({ kind: current.kind, scenario: JSON.parse(current.scenario), result: current.result }, plain);
}

function handle({ kind, scenario, views = ["plane"] }) {
  if (kind === "export") return { kind, text: exportText() };
  if (kind === "project") {
    if (!current) throw Object.assign(new Error("nothing computed yet"), { code: "invalid_field", path: "" });
    return summary(current.kind, current.result, current.tubes, views);
  }
  const result = kind === "reach" ? reach(scenario, { certificate: true }) : solve(scenario, { tubes: true });
  const tubes = tubeSets(kind, result);
  current = { kind, scenario, result, tubes };
  return summary(kind, result, tubes, views);
}

self.onmessage = async ({ data }) => {
  await ready;
  const { id } = data;
  try {
    const start = performance.now();
    const reply = handle(data);
    reply.computeMs = performance.now() - start;
    // The export keeps its arrays (the tubes stay here for the next projection).
    self.postMessage({ id, ok: true, reply }, data.kind === "export" ? [] : transferables(reply));
  } catch (e) {
    self.postMessage({ id, ok: false, error: { code: e.code ?? "internal", message: e.message ?? String(e), path: e.path ?? "" } });
  }
};
