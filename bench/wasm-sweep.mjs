// Runs bench/wasm-point.mjs on every scaling scenario of a native run, one process each (so each
// reports its own memory peak), with the synthesis where the native suite timed it too.
//   node bench/wasm-sweep.mjs DIR RUNS   (DIR from examples/bench_suite.rs; writes DIR/wasm-scaling.jsonl)
import { readFileSync, writeFileSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const [dir, runs = "3"] = process.argv.slice(2);
const native = JSON.parse(readFileSync(join(dir, "native.json"), "utf8"));
const lines = [];
for (const point of native.scaling) {
  const args = [join(here, "wasm-point.mjs"), join(dir, "scenarios", `${point.scenario}.json`), runs];
  if (point.synthesis) args.push("--solve");
  const line = execFileSync(process.execPath, args, { encoding: "utf8" }).trim();
  lines.push(line);
  console.error(`wasm ${point.scenario}: reach ${JSON.parse(line).reach.median.toFixed(2)} ms`);
}
writeFileSync(join(dir, "wasm-scaling.jsonl"), lines.join("\n") + "\n");
