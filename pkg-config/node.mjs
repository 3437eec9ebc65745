// Node entry point of the package: loads the WebAssembly module synchronously from the package
// directory, so that `import { reach } from "reachguard"` is all a Node user writes. Browsers
// use `reachguard.js` (the `default` export condition) and call its `init()` first.
import { readFileSync } from "node:fs";
import { initSync } from "./reachguard.js";

initSync({ module: readFileSync(new URL("./reachguard_bg.wasm", import.meta.url)) });

export * from "./reachguard.js";
