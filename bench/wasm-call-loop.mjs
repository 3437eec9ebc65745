// One of the package's calls on a scenario N times, for bench/count.mjs:
//   node bench/wasm-call-loop.mjs solve|reach|reach-arrays|page|certify SCENARIO N
// (the calls: bench/calls.mjs).
import { readFileSync } from "node:fs";
import { packageCalls } from "./calls.mjs";

const [mode, file, calls] = process.argv.slice(2);
const engine = await import(new URL("../pkg/node.mjs", import.meta.url));
const modes = packageCalls(engine, readFileSync(file, "utf8"));
const call = modes[mode];
if (!call) throw new Error(`mode is one of ${Object.keys(modes).join(", ")}, not ${mode}`);
for (let i = 0; i < Number(calls); i++) call();
