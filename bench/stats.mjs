// Timing statistics shared by the Node and browser benchmarks: `{ median, min, max, runs }` (ms).

/** Statistics of a list of timings (ms). */
export function stats(values) {
  const sorted = [...values].sort((a, b) => a - b);
  return { median: sorted[Math.floor(sorted.length / 2)], min: sorted[0], max: sorted.at(-1), runs: sorted.length };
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
