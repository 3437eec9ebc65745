// One worker of the threaded build's pool (pool.mjs): instantiates the module on the shared
// memory it is sent, says so, and runs a pool thread (which never returns). Serves Node worker
// threads (`workerData`) and web workers (the first message) alike. Should the thread trap (an
// engine bug), the module is told, so that calls end with the error `internal` instead of
// waiting for the work the thread had taken; the trap is then rethrown, for the console.
import * as glue from "./reachguard.js";

async function channel() {
  if (typeof process === "object" && process.versions?.node) {
    const { workerData, parentPort } = await import("node:worker_threads");
    return { data: workerData, post: (message) => parentPort.postMessage(message) };
  }
  const data = await new Promise((resolve) => self.addEventListener("message", (e) => resolve(e.data), { once: true }));
  return { data, post: (message) => self.postMessage(message) };
}

const { data, post } = await channel();
glue.initSync({ module: data.module, memory: data.memory });
post("ready");
try {
  glue.__runPoolThread();
} catch (error) {
  glue.__poolThreadStopped();
  throw error;
}
