// Turns wasm-pack's output in pkg/ into the npm package: merges package.overlay.json into the
// generated package.json and copies the Node entry point, the CLI and the npm README.
// Run by scripts/build-package.sh after `wasm-pack build`.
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
console.log(`assembled ${merged.name}@${merged.version} in ${pkg}`);
