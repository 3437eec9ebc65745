// Node entry point of the threaded build: `import { solve } from "reachguard/threads"` compiles
// the module, starts its pool on a worker thread per core (`REACHGUARD_THREADS` caps them, as
// natively) and exports the same API as "reachguard". The workers do not keep the process alive.
import { readFileSync } from "node:fs";
import { availableParallelism } from "node:os";
import { Worker } from "node:worker_threads";
import * as glue from "./reachguard.js";
import { startPool, workerCount } from "./pool.mjs";

function spawn(workerData) {
  return new Promise((resolve, reject) => {
    // Workers inherit the process's flags, but `--input-type` (for `node -e`) stops them loading
    // their file.
    const execArgv = process.execArgv.filter((flag) => !flag.startsWith("--input-type"));
    const worker = new Worker(new URL("./worker.mjs", import.meta.url), { workerData, execArgv });
    worker.unref();
    worker.once("message", resolve);
    worker.once("error", reject);
  });
}

const module = new WebAssembly.Module(readFileSync(new URL("./reachguard_bg.wasm", import.meta.url)));
glue.initSync({ module });

/** The threads the engine's calls use (the pool's workers). */
export const threads = await startPool(glue, module, workerCount(process.env.REACHGUARD_THREADS, availableParallelism()), spawn);

export * from "./reachguard.js";
