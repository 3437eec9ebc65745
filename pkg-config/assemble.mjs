// Turns wasm-pack's output in pkg/ into the npm package: merges package.overlay.json into the
// generated package.json and copies the Node entry point, the CLI, the npm README and the threaded
// build's entry points. Run by scripts/build-package.sh after `wasm-pack build` and the threaded build.
import { copyFileSync, mkdirSync, readFileSync, writeFileSync, chmodSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const pkg = join(here, "..", "pkg");
const generated = JSON.parse(readFileSync(join(pkg, "package.json"), "utf8"));
const overlay = JSON.parse(readFileSync(join(here, "package.overlay.json"), "utf8"));
const merged = {
  name: overlay.name,
  version: generated.version,
  description: overlay.description,
  license: generated.license,
  ...overlay,
};
delete merged.collaborators;
writeFileSync(join(pkg, "package.json"), JSON.stringify(merged, null, 2) + "\n");
copyFileSync(join(here, "node.mjs"), join(pkg, "node.mjs"));
mkdirSync(join(pkg, "bin"), { recursive: true });
copyFileSync(join(here, "bin", "reachguard.mjs"), join(pkg, "bin", "reachguard.mjs"));
chmodSync(join(pkg, "bin", "reachguard.mjs"), 0o755);
copyFileSync(join(here, "README.npm.md"), join(pkg, "README.md"));
// The threaded build's entry points, beside its module (scripts/build-threads.sh).
for (const file of ["node.mjs", "web.mjs", "pool.mjs", "worker.mjs", "node.d.ts", "web.d.ts"]) {
  copyFileSync(join(here, "threads", file), join(pkg, "threads", file));
}
console.log(`assembled ${merged.name}@${merged.version} in ${pkg}`);
