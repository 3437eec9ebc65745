// The thread pool of the threaded build (`reachguard/threads`): `workers` workers (web workers,
// or Node worker threads), each instantiating the same compiled module on the module's shared
// memory and then running one of the engine's pool threads for as long as the page or process
// lives. Calls then split their work over the pool as the native build does over its cores.
// The calling thread blocks while the pool works (`Atomics.wait`), which browsers allow in a
// worker but not on a page's main thread: call the engine from a worker there.

/** The number of workers to start: `requested` if a positive integer, else `cores`. */
export function workerCount(requested, cores) {
  const n = Number(requested);
  return Number.isInteger(n) && n > 0 ? n : Math.max(1, cores);
}

/**
 * Starts `workers` workers with `spawn({ module, memory })` (each resolves once its instance is
 * running), then builds the pool on them. Returns the threads the engine's calls then use.
 */
export async function startPool(glue, module, workers, spawn) {
  const memory = glue.__sharedMemory();
  await Promise.all(Array.from({ length: workers }, () => spawn({ module, memory })));
  return glue.__startThreadPool(workers);
}
