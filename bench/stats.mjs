// Timing statistics shared by the Node and browser benchmarks: `{ median, min, max, q1, q3,
// runs }` (ms).

/** Statistics of a list of timings (ms); `q1` and `q3` the quartiles. */
export function stats(values) {
  const sorted = [...values].sort((a, b) => a - b);
  const at = (fraction) => sorted[Math.floor(sorted.length * fraction)];
  return { median: at(0.5), min: sorted[0], max: sorted.at(-1), q1: at(0.25), q3: at(0.75), runs: sorted.length };
}

/** Times `fn` `runs` times after `warmup` untimed calls. */
export function timeCalls(fn, warmup, runs) {
  for (let i = 0; i < warmup; i++) fn();
  const times = [];
  for (let i = 0; i < runs; i++) {
    const t = performance.now();
    fn();
    times.push(performance.now() - t);
  }
  return stats(times);
}
