// Serves the repository statically on 127.0.0.1 (the page in www/, the built package in pkg/,
// the scenarios), and prints the page's URL. `node scripts/serve.mjs [--port N] [--scenario NAME]`
// (port 0: any free port; default 8080 or $PORT). Every response carries the COOP and COEP headers
// that make the page cross-origin isolated, so that its worker may use the threaded build
// (shared memory); the page loads nothing from another origin, which isolation would block.
// `--no-isolation` leaves them out (the page then runs the plain build).
import { createServer } from "node:http";
import { readFile } from "node:fs/promises";
import { extname, join, normalize, dirname } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..");
const types = { ".html": "text/html; charset=utf-8", ".js": "text/javascript", ".mjs": "text/javascript", ".css": "text/css",
  ".json": "application/json", ".wasm": "application/wasm", ".png": "image/png", ".svg": "image/svg+xml", ".ts": "text/plain" };
const flag = (name) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : undefined;
};
const port = Number(flag("--port") ?? process.env.PORT ?? 8080);
const scenario = flag("--scenario");

const isolation = process.argv.includes("--no-isolation")
  ? {}
  : { "cross-origin-opener-policy": "same-origin", "cross-origin-embedder-policy": "require-corp" };

const server = createServer(async (req, res) => {
  const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
  if (path === "/" || path === "/www") {
    res.writeHead(302, { location: "/www/index.html" }).end();
    return;
  }
  const allowed = ["/www/", "/pkg/", "/scenarios/"].some((p) => path.startsWith(p));
  if (!allowed || path.includes("..")) {
    res.writeHead(404).end("not found");
    return;
  }
  try {
    const body = await readFile(join(root, path));
    res.writeHead(200, { "content-type": types[extname(path)] ?? "application/octet-stream", "cache-control": "no-store", ...isolation }).end(body);
  } catch {
    res.writeHead(404).end("not found");
  }
});
server.listen(port, "127.0.0.1", () => {
  const query = scenario ? `?scenario=${encodeURIComponent(scenario)}` : "";
  console.log(`reachguard page: http://127.0.0.1:${server.address().port}/www/index.html${query}`);
});
