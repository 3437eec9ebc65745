// Runs the engine off the main thread: the page posts {id, kind, scenario}, the worker answers
// with the summary and drawable projections (typed arrays, transferred), or the error.
import init, { reach, solve, project } from "../pkg/reachguard.js";

const ready = init();

function positionAxes(tube) {
  return tube.model.positionAxes.slice(0, 2);
}

function drawable(tubes) {
  const axes = positionAxes(tubes[0]);
  return { axes, drawings: project(tubes, { axes, points: 72 }) };
}

self.onmessage = async ({ data }) => {
  await ready;
  const { id, kind, scenario } = data;
  try {
    const start = performance.now();
    let reply;
    if (kind === "reach") {
      const r = reach(scenario, { certificate: true });
      reply = { kind, times: r.times, separation: r.separation, closest: r.closest, certificate: r.certificate, names: r.aircraft.map((a) => a.name), ...drawable(r.aircraft) };
    } else {
      const s = solve(scenario, { tubes: true });
      const tubes = s.tubes.final ?? s.tubes.initial;
      reply = {
        kind, times: Array.from(s.tubes.times), separation: s.separation, certificate: s.finalCertificate ?? s.initial,
        solved: s, names: tubes.map((a) => a.name), ...drawable(tubes),
      };
      delete reply.solved.tubes;
    }
    reply.computeMs = performance.now() - start;
    const transfer = reply.drawings.flatMap((d) => [d.centers.buffer, d.outer.buffer, d.inner.buffer]);
    self.postMessage({ id, ok: true, reply }, transfer);
  } catch (e) {
    self.postMessage({ id, ok: false, error: { code: e.code ?? "internal", message: e.message, path: e.path ?? "" } });
  }
};
