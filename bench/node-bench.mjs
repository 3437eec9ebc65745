// Node benchmark of the npm package: `reach` and `solve` on the quadrotor scenario in wasm
// (median and min-max after warm-up; the call includes turning the result into JS objects,
// for `reach` 19 MB of shapes into Float64Arrays), and the package's sizes; then the same calls
// with the threaded build (`reachguard/threads`, a worker thread per core) in a child process.
//   bash scripts/build-package.sh && node bench/node-bench.mjs [--quick] [--json OUT]
// `scripts/bench.sh` runs it beside the native suite and puts the ratios in BENCHMARKS.md.
import { execFileSync } from "node:child_process";
import { readFileSync, writeFileSync } from "node:fs";
import { gzipSync } from "node:zlib";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { timeCalls } from "./stats.mjs";

const repo = join(dirname(fileURLToPath(import.meta.url)), "..");
const scenario = readFileSync(join(repo, "scenarios", "quadrotor-pair.json"), "utf8");
const quick = process.argv.includes("--quick");
const jsonAt = process.argv.indexOf("--json");
if (process.argv.includes("--threaded-child")) await threadedChild();
const { reach, solve } = await import(join(repo, "pkg", "node.mjs"));

/** `{ wasmBytes, wasmGzipBytes }` of the module at `parts` under the repository. */
function moduleSizes(...parts) {
  const wasm = readFileSync(join(repo, ...parts));
  return { wasmBytes: wasm.length, wasmGzipBytes: gzipSync(wasm, { level: 9 }).length };
}

/**
 * The threaded build's figures, from a child process of its own (`--threaded-child`): its pool
 * and the plain build's garbage then share nothing. There `solve` is timed first and `reach`
 * with its 20 MB of arrays last, so that the collector's work on those arrays (on helper
 * threads, beside the pool's two) does not fall into the other calls' timings.
 */
function threadedRun() {
  const args = [fileURLToPath(import.meta.url), "--threaded-child", ...(quick ? ["--quick"] : [])];
  return JSON.parse(execFileSync(process.execPath, args, { maxBuffer: 1 << 26 }).toString());
}

async function threadedChild() {
  const threaded = await import(join(repo, "pkg", "threads", "node.mjs"));
  const out = {
    threads: threaded.threads,
    solve: timeCalls(() => threaded.solve(scenario), quick ? 1 : 3, quick ? 1 : 30),
    reachWithoutTubes: timeCalls(() => threaded.reach(scenario, { tubes: false }), 3, quick ? 1 : 30),
    reach: timeCalls(() => threaded.reach(scenario), quick ? 1 : 3, quick ? 1 : 30),
    ...moduleSizes("pkg", "threads", "reachguard_bg.wasm"),
  };
  console.log(JSON.stringify(out));
  process.exit(0);
}

/**
 * The floor of `reach`'s typed arrays, without the engine: plain JS allocating `Float64Array`s
 * of the sizes a `reach` of `result`'s shapes returns and filling each from a WebAssembly
 * memory, as the module's copies do. `{ ...timing, bytes }`.
 */
function arrayFloor(result) {
  const sizes = result.aircraft.flatMap((a) => ["centers", "goodCurves", "external", "internal"].map((k) => a[k].length));
  const total = sizes.reduce((x, y) => x + y, 0);
  const memory = new WebAssembly.Memory({ initial: Math.ceil((total * 8) / 65536) });
  const source = new Float64Array(memory.buffer, 0, total).map((_, i) => i * 1e-3);
  const fill = () => {
    let at = 0;
    return sizes.map((n) => {
      const out = new Float64Array(n);
      out.set(source.subarray(at, (at += n)));
      return out;
    });
  };
  return { ...timeCalls(fill, 3, quick ? 1 : 30), bytes: total * 8 };
}

const result = {
  node: process.version,
  reach: timeCalls(() => reach(scenario), quick ? 1 : 3, quick ? 1 : 30),
  // What the page asks for (its drawings aside): the tubes computed and summarised, not turned
  // into JS arrays; the difference to `reach` is the cost of those 19 MB.
  reachWithoutTubes: timeCalls(() => reach(scenario, { tubes: false }), 3, quick ? 1 : 30),
  reachWithCertificate: timeCalls(() => reach(scenario, { certificate: true }), 1, quick ? 1 : 10),
  solve: timeCalls(() => solve(scenario), quick ? 1 : 3, quick ? 1 : 30),
  ...moduleSizes("pkg", "reachguard_bg.wasm"),
};
result.arrayFloor = arrayFloor(reach(scenario));
result.threads = threadedRun();
if (jsonAt > 0) writeFileSync(process.argv[jsonAt + 1], JSON.stringify(result, null, 2));
const t = result.threads;
console.log(`threaded wasm (${t.threads} threads): reach ${t.reach.median.toFixed(1)} ms (without the tubes as arrays ${t.reachWithoutTubes.median.toFixed(1)} ms), solve ${t.solve.median.toFixed(1)} ms; ${t.wasmBytes} bytes (${t.wasmGzipBytes} gzipped)`);
console.log(`typed-array floor (plain JS, ${(result.arrayFloor.bytes / 1e6).toFixed(1)} MB of Float64Arrays allocated and filled): ${result.arrayFloor.median.toFixed(1)} ms`);
console.log(`wasm (Node ${result.node}): reach ${result.reach.median.toFixed(1)} ms (without the tubes as arrays ${result.reachWithoutTubes.median.toFixed(1)} ms), with certificate ${result.reachWithCertificate.median.toFixed(1)} ms, solve ${result.solve.median.toFixed(1)} ms; ${result.wasmBytes} bytes (${result.wasmGzipBytes} gzipped)`);
