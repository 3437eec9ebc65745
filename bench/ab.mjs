// Two (or more) builds of the package called in turn in one Node process, for A/B comparisons
// of a change: on this VM the host's speed drifts by up to half within minutes (bench/probe.mjs),
// which separate runs would mistake for the change; calls in turn share the drift.
//   node bench/ab.mjs [--threads] CALL CALLS PKG_DIR...
// CALL is one of bench/calls.mjs's (solve, reach, reach-arrays, page, certify); PKG_DIR a built
// package (pkg/, or a copy with another build's module in it); --threads loads each one's
// threaded build (`threads/node.mjs`). The scenario is the paper's quadrotor one unless
// SCENARIO names another file. Prints one line per build: median, quartiles and range of the
// calls after five untimed ones.
import { readFileSync } from "node:fs";
import { resolve } from "node:path";
import { pathToFileURL } from "node:url";
import { packageCalls } from "./calls.mjs";
import { stats } from "./stats.mjs";

const args = process.argv.slice(2);
const threaded = args[0] === "--threads";
const [name, calls, ...dirs] = threaded ? args.slice(1) : args;
const scenarioFile = process.env.SCENARIO ?? new URL("../scenarios/quadrotor-pair.json", import.meta.url);
const scenario = readFileSync(scenarioFile, "utf8");
const names = Object.keys(packageCalls(null, scenario));
if (!names.includes(name) || !(Number(calls) > 0) || dirs.length === 0) {
  console.error(`usage: node bench/ab.mjs [--threads] ${names.join("|")} CALLS PKG_DIR...`);
  process.exit(2);
}
const entry = threaded ? "threads/node.mjs" : "node.mjs";
const builds = [];
for (const dir of dirs) {
  const engine = await import(pathToFileURL(resolve(dir, entry)).href);
  builds.push({ label: threaded ? `${dir} (threads)` : dir, call: packageCalls(engine, scenario)[name], times: [] });
}

for (let i = 0; i < 5; i++) builds.forEach((build) => build.call());
for (let i = 0; i < Number(calls); i++) {
  for (const build of builds) {
    const start = performance.now();
    build.call();
    build.times.push(performance.now() - start);
  }
}
const ms = (x) => x.toFixed(2);
for (const { label, times } of builds) {
  const s = stats(times);
  console.log(`${label} ${name}: median ${ms(s.median)} ms, quartiles ${ms(s.q1)}-${ms(s.q3)}, range ${ms(s.min)}-${ms(s.max)} (${s.runs} calls)`);
}
