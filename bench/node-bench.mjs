// Node benchmark of the npm package (issue 4): `reach` and `solve` on the quadrotor scenario in
// wasm, median of many calls after warm-up; the package sizes; and the ratio to the native
// build, read from criterion's results of `cargo bench --bench reach` / `--bench solve` when
// they exist (run those first, same machine, same session).
//   bash scripts/build-package.sh && node bench/node-bench.mjs [reachRuns] [solveRuns]
import { readFileSync, existsSync } from "node:fs";
import { gzipSync } from "node:zlib";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";

const repo = join(dirname(fileURLToPath(import.meta.url)), "..");
const { reach, solve } = await import(join(repo, "pkg", "node.mjs"));
const scenario = JSON.parse(readFileSync(join(repo, "scenarios", "quadrotor-pair.json"), "utf8"));
const [reachRuns, solveRuns] = [Number(process.argv[2] ?? 30), Number(process.argv[3] ?? 7)];

function median(fn, warmup, runs) {
  for (let i = 0; i < warmup; i++) fn();
  const times = [];
  for (let i = 0; i < runs; i++) {
    const t = performance.now();
    fn();
    times.push(performance.now() - t);
  }
  times.sort((a, b) => a - b);
  return times[Math.floor(times.length / 2)];
}

function criterionMs(group, bench) {
  const file = join(repo, "target", "criterion", group, bench, "new", "estimates.json");
  if (!existsSync(file)) return null;
  return JSON.parse(readFileSync(file, "utf8")).median.point_estimate / 1e6;
}

const wasm = readFileSync(join(repo, "pkg", "reachguard_bg.wasm"));
const result = {
  reach_ms_median: median(() => reach(scenario), 3, reachRuns),
  solve_ms_median: median(() => solve(scenario), 1, solveRuns),
  reach_runs: reachRuns,
  solve_runs: solveRuns,
  wasm_bytes: wasm.length,
  wasm_gzip_bytes: gzipSync(wasm, { level: 9 }).length,
  node: process.version,
};
const nativeReach = criterionMs("quadrotor-pair reach tubes (2 aircraft, 30 dirs, 200 samples)", "");
const nativeReachAlt = criterionMs("quadrotor-pair reach tubes (2 aircraft, 30 dirs, 200 samples)", ".");
const nativeSolve = criterionMs("quadrotor-pair", "solve (whole pipeline)");
const reachNative = nativeReach ?? nativeReachAlt;
if (reachNative) result.reach_ratio_to_native = result.reach_ms_median / reachNative;
if (nativeSolve) result.solve_ratio_to_native = result.solve_ms_median / nativeSolve;
console.log(JSON.stringify(result));
