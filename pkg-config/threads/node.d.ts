// Types of "reachguard/threads" in Node: the API of "reachguard", with its pool already started.
export * from "../reachguard.js";
/** The threads the engine's calls use (the pool's workers: one per core, or `REACHGUARD_THREADS`). */
export declare const threads: number;
