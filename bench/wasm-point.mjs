// The wasm half of issue 7's scaling sweep: one scenario per process, so the module's linear
// memory (it only grows) gives the peak of that scenario alone.
//   node bench/wasm-point.mjs SCENARIO.json [runs]  ->  one JSON line
// reach: `reach(scenario)` (tubes into typed arrays included); verify: `reach` with the
// certificate, minus reach; synthesis: `solve` (two aircraft only, if asked with --solve).
import { readFileSync } from "node:fs";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { timeCalls } from "./stats.mjs";

const repo = join(dirname(fileURLToPath(import.meta.url)), "..");
const { initSync, reach, solve } = await import(join(repo, "pkg", "reachguard.js"));
// Initialised here, not through the package's Node entry, to read the module's memory.
const { memory } = initSync({ module: readFileSync(join(repo, "pkg", "reachguard_bg.wasm")) });
const [file, runsText] = process.argv.slice(2).filter((a) => !a.startsWith("--"));
const runs = Number(runsText ?? 3);
const text = readFileSync(file, "utf8");

const time = (f) => timeCalls(f, 1, runs);

const out = { scenario: JSON.parse(text).name, reach: time(() => reach(text)) };
out.reachAndVerify = time(() => reach(text, { certificate: true }));
if (process.argv.includes("--solve")) out.synthesis = time(() => solve(text));
out.memoryBytes = memory.buffer.byteLength;
console.log(JSON.stringify(out));
