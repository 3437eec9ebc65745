// One of the package's calls on a scenario N times, for bench/count.mjs:
//   node bench/wasm-call-loop.mjs solve|reach|reach-arrays|page SCENARIO N
// `reach` is `tubes: false` (computed and summarised, no shapes into JS), `reach-arrays` the
// default with every shape as a Float64Array, `page` what the page's worker asks for on an
// edit (www/worker.js: `tubes: false` with the position-plane drawing of 72 points).
import { readFileSync } from "node:fs";

const [mode, file, calls] = process.argv.slice(2);
const engine = await import(new URL("../pkg/node.mjs", import.meta.url));
const scenario = readFileSync(file, "utf8");
const modes = {
  solve: () => engine.solve(scenario),
  reach: () => engine.reach(scenario, { tubes: false }),
  "reach-arrays": () => engine.reach(scenario),
  page: () => engine.reach(scenario, { tubes: false, draw: [{ axes: "positionPlane", points: 72 }] }),
};
const call = modes[mode];
if (!call) throw new Error(`mode is one of ${Object.keys(modes).join(", ")}, not ${mode}`);
for (let i = 0; i < Number(calls); i++) call();
