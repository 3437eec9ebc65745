// The host's speed, apart from the engine, for BENCHMARKS.md: a fixed loop timed at the start
// and at the end of a benchmark run (`node bench/probe.mjs OUT.json start|end [--quick]`, which
// adds its entry to OUT.json). This machine is a VM whose host has at times run the same code
// at half its usual speed for hours: a probe slower than another run's says that run's figures
// are the host's, not the code's. The loop is plain JS (V8's optimised code, one core): 16
// independent chains of multiply-adds over a Float64Array, so it measures the core's clock and
// share rather than memory or the engine.
import { existsSync, readFileSync, writeFileSync } from "node:fs";

const [out, label] = process.argv.slice(2);
const quick = process.argv.includes("--quick");
const PASSES = 2500;
const WIDTH = 4096;

function loop() {
  const x = new Float64Array(WIDTH).map((_, i) => 1 + i / WIDTH);
  const acc = new Float64Array(16);
  for (let pass = 0; pass < PASSES; pass++) {
    for (let i = 0; i < WIDTH; i += 16) {
      for (let j = 0; j < 16; j++) acc[j] = acc[j] * 0.999 + x[i + j];
    }
  }
  return acc.reduce((a, b) => a + b, 0);
}

const runs = quick ? 2 : 7;
loop();
const ms = [];
let sink = 0;
for (let r = 0; r < runs; r++) {
  const start = performance.now();
  sink += loop();
  ms.push(performance.now() - start);
}
if (!Number.isFinite(sink)) throw new Error("probe: the loop overflowed");
ms.sort((a, b) => a - b);
const entry = {
  label,
  multiplyAdds: PASSES * WIDTH,
  runs,
  medianMs: ms[runs >> 1],
  minMs: ms[0],
  maxMs: ms[runs - 1],
  date: new Date().toISOString().slice(0, 16).replace("T", " ") + " UTC",
};
const probes = existsSync(out) ? JSON.parse(readFileSync(out, "utf8")) : [];
probes.push(entry);
writeFileSync(out, JSON.stringify(probes, null, 2));
console.log(`probe (${label}): ${entry.medianMs.toFixed(1)} ms (${entry.minMs.toFixed(1)}-${entry.maxMs.toFixed(1)}, ${runs} runs) for ${entry.multiplyAdds / 1e6} M multiply-adds`);
