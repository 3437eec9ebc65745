#!/usr/bin/env node
// The package's command line: `reachguard reach|solve|validate FILE` and `reachguard schema`.
// Prints JSON on stdout (typed arrays as plain arrays). Errors print a JSON error
// {code, message, path} on stderr and exit, like the native binary, with 2 for invalid input,
// 3 when the computation fails on a valid scenario (`numerical`, `internal`) and 4 when the
// file cannot be read (`io`).
import { readFileSync } from "node:fs";
import { reach, schema, solve, validate } from "../node.mjs";

const USAGE = "usage: reachguard reach FILE | solve FILE | validate FILE | schema";

/** JSON with typed arrays written as arrays. */
function toJson(value) {
  return JSON.stringify(value, (_key, v) => (ArrayBuffer.isView(v) ? Array.from(v) : v));
}

function fail(code, message, path = "") {
  process.stderr.write(toJson({ code, message, path }) + "\n");
  process.exit({ numerical: 3, internal: 3, io: 4 }[code] ?? 2);
}

function readScenario(file) {
  if (!file) fail("invalid_field", USAGE);
  try {
    return readFileSync(file, "utf8");
  } catch (e) {
    fail("io", `cannot read ${file}: ${e.message}`);
  }
}

const [command, file] = process.argv.slice(2);
const commands = {
  schema: () => schema(),
  validate: () => validate(readScenario(file)),
  reach: () => reach(readScenario(file), undefined),
  solve: () => solve(readScenario(file), undefined),
};
if (!(command in commands)) fail("invalid_field", USAGE);
let result;
try {
  result = commands[command]();
} catch (e) {
  if (typeof e?.code === "string") fail(e.code, e.message, e.path ?? "");
  throw e;
}
process.stdout.write(toJson(result) + "\n");
