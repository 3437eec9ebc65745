// Browser entry point of the threaded build: `await init()` compiles the module, starts its
// pool on a web worker per core (`navigator.hardwareConcurrency`, or `{ workers }`) and resolves
// to the number of threads; the API is then the same as "reachguard/web". It needs a
// cross-origin isolated page (COOP and COEP headers, for shared memory) and, since the caller
// blocks while the pool works, a worker to call the engine from (a page's main thread may not
// block). Without isolation use "reachguard/web".
import * as glue from "./reachguard.js";
import { startPool, workerCount } from "./pool.mjs";

function spawn(data) {
  return new Promise((resolve, reject) => {
    const worker = new Worker(new URL("./worker.mjs", import.meta.url), { type: "module" });
    worker.addEventListener("message", () => resolve(), { once: true });
    worker.addEventListener("error", (e) => reject(new Error(`reachguard/threads: a worker failed to start: ${e.message}`)), { once: true });
    worker.postMessage(data);
  });
}

let started;

/** Starts the module and its pool once; resolves to the threads the engine's calls use. */
export default function init({ module_or_path, workers } = {}) {
  started ??= (async () => {
    if (!globalThis.crossOriginIsolated) {
      throw new Error("reachguard/threads needs a cross-origin isolated page (COOP/COEP headers); use reachguard/web");
    }
    const source = module_or_path ?? new URL("./reachguard_bg.wasm", import.meta.url);
    const module = source instanceof WebAssembly.Module ? source : await WebAssembly.compileStreaming(fetch(source));
    glue.initSync({ module });
    return startPool(glue, module, workerCount(workers, navigator.hardwareConcurrency), spawn);
  })();
  return started;
}

export * from "./reachguard.js";
