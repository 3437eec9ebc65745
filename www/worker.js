// Runs the engine off the main thread, so the page never freezes. Requests (all carry an `id`):
//   { kind: "reach" | "solve", scenario, views }  compute, with the projections for the views
//     (reach with `certificate: false` leaves the certificate to a "certify" request elsewhere)
//   { kind: "certify", scenario }                 the certificate of the original sets alone
//   { kind: "project", views }                    the last computation for other views
//   { kind: "export" }                            the last result as JSON text (typed arrays as lists)
// Replies: { id, ok: true, reply } with typed arrays transferred, or { id, ok: false, error }.
// `views` lists "plane" (2-D outlines on the first two position axes) and "3d" (3-D shapes on
// three position axes; models with two position axes draw time as the third axis from "plane").
// Reach, the view edits make, asks the module for the drawings only (`tubes: false`, `draw`),
// so no shape matrix crosses into JS; solve keeps its tubes for re-projection and export.
// On a cross-origin isolated page (scripts/serve.mjs sends the headers) the engine is the
// threaded build, its work split over a web worker per core; elsewhere the plain build. Loaded
// without a top-level await, so that `onmessage` below is set before any request can arrive.
let reach, solve, project, certify;
/** The threads the engine's calls use (1: the plain build). */
let threads = 1;
const ready = import(self.crossOriginIsolated ? "../pkg/threads/web.mjs" : "../pkg/reachguard.js").then(async (engine) => {
  ({ reach, solve, project, certify } = engine);
  // `?workers=N` caps the pool (the page's certificate worker takes one: it runs beside this one).
  const workers = Number(new URL(self.location.href).searchParams.get("workers")) || undefined;
  const started = await engine.default(self.crossOriginIsolated ? { workers } : undefined);
  threads = typeof started === "number" ? started : 1;
});

const POINTS = 72; // outline points per sample
const MAX_3D_SAMPLES = 25; // 3-D ellipsoids per aircraft: more only clutter the view

/** The last computation: its kind and scenario, and for a solve the result with its tubes. */
let current = null;

function strideFor(scenario) {
  try {
    return Math.max(1, Math.ceil((JSON.parse(scenario).samples + 1) / MAX_3D_SAMPLES));
  } catch {
    return 1; // the engine reports the malformed JSON
  }
}

/** The module's drawing requests for `views`: always the plane, the 3-D shapes if asked. */
function draws(views, scenario) {
  const out = [{ axes: "positionPlane", points: POINTS }];
  if (views.includes("3d")) out.push({ axes: "position", points: 3, stride: strideFor(scenario) });
  return out;
}

/** `{ plane, solid }` from the module's drawings for `draws` (solid only on three axes). */
function sides(drawings, positionAxes) {
  if (!drawings) return null;
  return { plane: drawings[0], solid: positionAxes.length >= 3 ? drawings[1] : undefined };
}

function controlSets(kind, result, meta) {
  const names = (i) => meta[i].model.inputNames;
  if (kind === "solve" && result.controlSets.length > 0) return result.controlSets.map((c, i) => ({ ...c, inputNames: names(i) }));
  return meta.map((t, i) => ({ name: t.name, original: t.controlSet, synthesised: null, inputNames: names(i) }));
}

/** What the page draws and reports. `meta`: the aircraft entries (model, sets) of the result. */
function summary(kind, result, meta, drawings) {
  const axes = meta[0].model.positionAxes;
  const reply = {
    kind,
    times: kind === "reach" ? result.times : Array.from(result.tubes.times),
    separation: result.separation,
    names: meta.map((t) => t.name),
    positionAxes: axes,
    axisNames: axes.map((a) => meta[0].model.stateNames[a]),
    closest: kind === "reach" ? result.closest : null,
    before: { certificate: kind === "reach" ? result.certificate : result.initial, ...sides(drawings.initial, axes) },
    after: drawings.final ? { certificate: result.finalCertificate, ...sides(drawings.final, axes) } : null,
    controlSets: controlSets(kind, result, meta),
  };
  if (kind === "solve") {
    const { tubes: _bulk, drawings: _drawn, ...solved } = result;
    reply.solved = solved;
  }
  return reply;
}

function computeReach(scenario, views, certificate = true) {
  const result = reach(scenario, { certificate, tubes: false, draw: draws(views, scenario) });
  return summary("reach", result, result.aircraft, { initial: result.drawings, final: null });
}

function computeSolve(scenario, views) {
  const result = solve(scenario, { tubes: true, draw: draws(views, scenario) });
  return [summary("solve", result, result.tubes.initial, result.drawings), result];
}

/** A solve's drawings for other views, projected from its tubes. */
function reprojectSolve(views) {
  const { result, scenario } = current;
  const of = (tubes) => tubes && draws(views, scenario).map((d) => project(tubes, { ...d, axes: d.axes === "position" ? tubes[0].model.positionAxes : tubes[0].model.positionAxes.slice(0, 2) }));
  return summary("solve", result, result.tubes.initial, { initial: of(result.tubes.initial), final: of(result.tubes.final) });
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

/** JSON of the last result, its tubes included: typed arrays become lists. */
function exportText() {
  if (!current) throw Object.assign(new Error("nothing computed yet"), { code: "invalid_field", path: "" });
  const result = current.kind === "solve" ? current.result : reach(current.scenario, { certificate: true });
  const { drawings: _drawn, ...plain } = result;
  const lists = (_key, value) => (ArrayBuffer.isView(value) ? Array.from(value) : value);
  return JSON.stringify({ kind: current.kind, scenario: JSON.parse(current.scenario), result: plain }, lists);
}

function handle({ kind, scenario, views = ["plane"], certificate = true }) {
  if (kind === "export") return { kind, text: exportText() };
  if (kind === "certify") return { kind, certificate: certify(scenario) };
  if (kind === "project") {
    if (!current) throw Object.assign(new Error("nothing computed yet"), { code: "invalid_field", path: "" });
    return current.kind === "solve" ? reprojectSolve(views) : computeReach(current.scenario, views);
  }
  // The last computation is remembered only once it succeeded.
  const [reply, result] = kind === "reach" ? [computeReach(scenario, views, certificate), null] : computeSolve(scenario, views);
  current = { kind, scenario, result };
  return reply;
}

self.onmessage = async ({ data }) => {
  const { id } = data;
  try {
    // A module that failed to load answers every request with that error.
    await ready;
    const start = performance.now();
    const reply = handle(data);
    reply.computeMs = performance.now() - start;
    reply.threads = threads;
    // Drawings are made fresh for every reply, so their buffers can move to the page (an
    // export or a certificate has none).
    self.postMessage({ id, ok: true, reply }, transferables(reply));
  } catch (e) {
    self.postMessage({ id, ok: false, error: { code: e.code ?? "internal", message: e.message ?? String(e), path: e.path ?? "" } });
  }
};
