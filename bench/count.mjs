// Instructions per call of `solve` and `reach` on the quadrotor scenario, natively and in wasm
// (there also `reach` with its shape arrays and the page's call; bench/wasm-call-loop.mjs),
// counted by valgrind's cachegrind: unlike timings they repeat on this VM whatever its host is
// doing (natively the same count to the instruction for the same build; in wasm within about
// 0.3% for one call counted, the runs' totals varying by some hundred thousand), so two runs'
// counts compare two builds even when their timings only compare two hosts.
//   node bench/count.mjs OUT.json [--quick]
// Natively `examples/call_loop.rs` on one thread; in wasm the package under Node with
// TurboFan only (`--no-liftoff`), no background threads and predictable GC, so that no tier-up
// or collection depends on time. Each count is `(count(1 + N calls) - count(1 call)) / N`:
// the process, the module's compilation and the first call's warm-up taken out.
import { spawnSync } from "node:child_process";
import { existsSync, writeFileSync } from "node:fs";
import { fileURLToPath } from "node:url";

const root = fileURLToPath(new URL("..", import.meta.url));
const out = process.argv[2];
const quick = process.argv.includes("--quick");
const scenario = `${root}scenarios/quadrotor-pair.json`;
const native = `${root}target/release/examples/call_loop`;
const wasmLoop = `${root}bench/wasm-call-loop.mjs`;
const nodeFlags = ["--no-liftoff", "--predictable", "--single-threaded"];

function instructions(command, args) {
  const run = spawnSync(
    "valgrind",
    ["--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null", command, ...args],
    { encoding: "utf8", env: { ...process.env, REACHGUARD_THREADS: "1" } },
  );
  const refs = /I\s+refs:\s+([\d,]+)/.exec(run.stderr ?? "");
  if (run.status !== 0 || !refs) {
    throw new Error(`count: ${command} ${args.join(" ")} failed (${run.status}): ${(run.stderr ?? "").slice(-400)}`);
  }
  return Number(refs[1].replaceAll(",", ""));
}

function perCall(label, command, args, calls) {
  const one = instructions(command, [...args, "1"]);
  const many = instructions(command, [...args, String(1 + calls)]);
  const value = (many - one) / calls;
  console.log(`count: ${label}: ${(value / 1e6).toFixed(1)} M instructions per call (${calls} calls)`);
  return { label, instructionsPerCall: value, calls };
}

const available = spawnSync("valgrind", ["--version"], { encoding: "utf8" });
const result = { tool: (available.stdout ?? "").trim() || null, counts: [] };
if (available.status !== 0) {
  console.log("count: valgrind is not installed: no instruction counts");
} else {
  if (!existsSync(native)) throw new Error(`count: build ${native} first (cargo build --release --example call_loop)`);
  const [fewCalls, manyCalls] = quick ? [1, 1] : [3, 10];
  const cases = [
    ["reach, native, one thread", native, ["reach", scenario], manyCalls],
    ["solve, native, one thread", native, ["solve", scenario], fewCalls],
    ["reach, wasm in Node (`tubes: false`)", "node", [...nodeFlags, wasmLoop, "reach", scenario], manyCalls],
    ["solve, wasm in Node", "node", [...nodeFlags, wasmLoop, "solve", scenario], fewCalls],
    ["reach, wasm in Node, with the shape arrays", "node", [...nodeFlags, wasmLoop, "reach-arrays", scenario], fewCalls],
    ["the page's call in wasm (`tubes: false`, position-plane drawing)", "node", [...nodeFlags, wasmLoop, "page", scenario], fewCalls],
  ];
  // The quick run counts the cheapest of each kind and the page's call, so that the paths stay
  // exercised.
  for (const [label, command, args, calls] of quick ? [cases[0], cases[2], cases[5]] : cases) {
    result.counts.push(perCall(label, command, args, calls));
  }
}
writeFileSync(out, JSON.stringify(result, null, 2));
