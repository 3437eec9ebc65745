// The package's `solve` or `reach` (`tubes: false`) of a scenario N times, for bench/count.mjs:
//   node bench/wasm-call-loop.mjs solve|reach SCENARIO N
import { readFileSync } from "node:fs";

const [mode, file, calls] = process.argv.slice(2);
const engine = await import(new URL("../pkg/node.mjs", import.meta.url));
const scenario = readFileSync(file, "utf8");
for (let i = 0; i < Number(calls); i++) {
  if (mode === "solve") engine.solve(scenario);
  else if (mode === "reach") engine.reach(scenario, { tubes: false });
  else throw new Error(`mode is solve or reach, not ${mode}`);
}
