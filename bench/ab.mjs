// Two (or more) builds of the package called in turn in one Node process, for A/B comparisons
// of a change: on this VM the host's speed drifts by up to half within minutes (bench/probe.mjs),
// which separate runs would mistake for the change; calls in turn share the drift.
//   node bench/ab.mjs [--threads] MODE CALLS PKG_DIR...
// MODE is one of solve, reach (`tubes: false`), arrays (the default `reach`, every shape a
// Float64Array), certify; PKG_DIR a built package (pkg/, or a copy with another build's
// module in it); --threads loads each one's threaded build (`threads/node.mjs`). The scenario is
// the paper's quadrotor one unless SCENARIO names another file. Prints one line per build:
// median, quartiles and range of the calls after five untimed ones.
import { readFileSync } from "node:fs";
import { resolve } from "node:path";
import { pathToFileURL } from "node:url";

const args = process.argv.slice(2);
const threaded = args[0] === "--threads";
const [mode, calls, ...dirs] = threaded ? args.slice(1) : args;
const scenarioFile = process.env.SCENARIO ?? new URL("../scenarios/quadrotor-pair.json", import.meta.url);
const scenario = readFileSync(scenarioFile, "utf8");
const modes = {
  solve: (engine) => engine.solve(scenario),
  reach: (engine) => engine.reach(scenario, { tubes: false }),
  arrays: (engine) => engine.reach(scenario),
  certify: (engine) => engine.reach(scenario, { tubes: false, certificate: true }),
};
const call = modes[mode];
if (!call || !(Number(calls) > 0) || dirs.length === 0) {
  console.error("usage: node bench/ab.mjs [--threads] solve|reach|arrays|certify CALLS PKG_DIR...");
  process.exit(2);
}
const entry = threaded ? "threads/node.mjs" : "node.mjs";
const engines = [];
for (const dir of dirs) engines.push(await import(pathToFileURL(resolve(dir, entry)).href));

const times = engines.map(() => []);
for (let i = 0; i < 5; i++) engines.forEach((engine) => call(engine));
for (let i = 0; i < Number(calls); i++) {
  engines.forEach((engine, j) => {
    const start = performance.now();
    call(engine);
    times[j].push(performance.now() - start);
  });
}
times.forEach((t, j) => {
  t.sort((a, b) => a - b);
  const at = (q) => t[Math.round(q * (t.length - 1))].toFixed(2);
  const build = threaded ? `${dirs[j]} (threads)` : dirs[j];
  console.log(`${build} ${mode}: median ${at(0.5)} ms, quartiles ${at(0.25)}-${at(0.75)}, range ${at(0)}-${at(1)} (${t.length} calls)`);
});
