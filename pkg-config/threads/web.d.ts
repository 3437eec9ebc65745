// Types of "reachguard/threads" in browsers: the API of "reachguard/web", started by `init`.
export * from "../reachguard.js";
/**
 * Compiles the threaded module and starts its pool (once); resolves to the threads the engine's
 * calls use. Needs a cross-origin isolated page; call the engine from a worker.
 */
export default function init(options?: {
  module_or_path?: WebAssembly.Module | URL | string | Request;
  workers?: number;
}): Promise<number>;
