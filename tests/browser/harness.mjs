// What the browser tests share: the page's server (scripts/serve.mjs), Debian's headless Chromium
// driven by playwright-core from tools/, and checks of what the page shows (state, errors, pixels).
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

export const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
export const artifacts = join(root, "test-artifacts", "browser");
const chromiumPath = process.env.REACHGUARD_CHROMIUM ?? "/usr/bin/chromium";
const playwrightEntry = join(root, "tools", "node_modules", "playwright-core", "index.mjs");

export const SCENARIOS = [
  { name: "quadrotor-pair", short: "quadrotor" },
  { name: "fixedwing-pair", short: "fixedwing" },
];
// The page's drawing colours (opaque, on white).
export const COLOURS = {
  "A outer": [0xf4, 0xa6, 0xa6],
  "A inner": [0xd6, 0x27, 0x28],
  "B outer": [0x9e, 0xca, 0xe1],
  "B inner": [0x1f, 0x77, 0xb4],
};
export const COLOUR_TOLERANCE = 10; // largest per-channel difference that still counts as the colour
export const MIN_PIXELS = 50;
export const LOAD_TIMEOUT = 90_000; // first load compiles the wasm module
export const SOLVE_TIMEOUT = 150_000; // solve takes about 1-2 s in wasm; generous for a busy machine
export const EDIT_TIMEOUT = 60_000;
export const TEST_TIMEOUT = 300_000;

let chromium;
let context;
let userDataDir;
let server;
let pageUrl;

/**
 * Starts the page's server and Debian's headless Chromium (a fresh profile); call `shutDown`
 * after. Fails with the command to run when the package, chromium or playwright-core is missing.
 */
export async function setUp() {
  assert.ok(existsSync(join(root, "pkg", "reachguard_bg.wasm")), "pkg/reachguard_bg.wasm is missing: run `bash scripts/build-package.sh` before the browser tests");
  assert.ok(existsSync(join(root, "www", "index.html")), "www/index.html is missing");
  assert.ok(existsSync(chromiumPath), `${chromiumPath} is missing: run \`bash scripts/install-tools.sh\` (installs Debian's chromium)`);
  assert.ok(existsSync(playwrightEntry), "tools/node_modules/playwright-core is missing: run `bash scripts/install-tools.sh` (or `cd tools && npm ci`)");
  ({ chromium } = await import(playwrightEntry));
  mkdirSync(artifacts, { recursive: true });
  ({ child: server, url: pageUrl } = await startServer());
  userDataDir = mkdtempSync(join(tmpdir(), "reachguard-chromium-"));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
    ],
    viewport: { width: 1400, height: 1000 },
    acceptDownloads: true,
    timeout: 60_000,
  });
}

/** Closes the browser and the server and removes the profile. */
export async function shutDown() {
  await context?.close().catch(() => {});
  await stopServer(server);
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
}

/** The page's URL on the test server. */
export function pageAddress() {
  return pageUrl;
}

/**
 * Starts scripts/serve.mjs on a free port (with `extraArgs`) and resolves with the child and the
 * page URL it prints.
 */
export function startServer(extraArgs = []) {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, [join(root, "scripts", "serve.mjs"), "--port", "0", ...extraArgs], {
      cwd: root,
      stdio: ["ignore", "pipe", "pipe"],
    });
    let stdout = "";
    let stderr = "";
    const timer = setTimeout(() => {
      child.kill("SIGKILL");
      reject(new Error(`scripts/serve.mjs printed no "reachguard page: URL" line within 20 s; stdout: ${JSON.stringify(stdout)}; stderr: ${JSON.stringify(stderr)}`));
    }, 20_000);
    child.stdout.setEncoding("utf8");
    child.stderr.setEncoding("utf8");
    child.stdout.on("data", (chunk) => {
      stdout += chunk;
      const m = stdout.match(/reachguard page: (http:\/\/127\.0\.0\.1:\d+\/www\/index\.html)/);
      if (m) {
        clearTimeout(timer);
        resolve({ child, url: m[1] });
      }
    });
    child.stderr.on("data", (chunk) => { stderr += chunk; });
    child.on("error", (e) => { clearTimeout(timer); reject(new Error(`cannot start scripts/serve.mjs: ${e.message}`)); });
    child.on("exit", (code, signal) => {
      clearTimeout(timer);
      reject(new Error(`scripts/serve.mjs exited (code ${code}, signal ${signal}) before printing its URL; stdout: ${JSON.stringify(stdout)}; stderr: ${JSON.stringify(stderr)}`));
    });
  });
}

/** Stops the server `child` (by default the one `setUp` started). */
export function stopServer(child = server) {
  if (!child || child.exitCode !== null || child.signalCode !== null) return Promise.resolve();
  return new Promise((resolve) => {
    const timer = setTimeout(() => { child.kill("SIGKILL"); }, 5_000);
    child.once("exit", () => { clearTimeout(timer); resolve(); });
    child.kill("SIGTERM");
  });
}

// Records every change of body[data-state] (old and new value), so a test can tell that a
// computation really ran even when the page debounces edits or computes fast.
export function recordStates() {
  window.__testStates = [];
  new MutationObserver((records) => {
    for (const r of records) {
      if (r.target === document.body) window.__testStates.push({ old: r.oldValue, now: document.body.dataset.state });
    }
  }).observe(document, { subtree: true, attributes: true, attributeOldValue: true, attributeFilter: ["data-state"] });
}

/** Opens a fresh page and collects console errors, uncaught exceptions and failed requests. */
export async function openPage(scenario, { url: exact } = {}) {
  const page = await context.newPage();
  const problems = { console: [], pageerror: [], requests: [] };
  const onConsole = (where) => (msg) => {
    // Chromium asks for /favicon.ico by itself; a 404 there is no fault of the page.
    if (msg.type() === "error" && !/\/favicon\.ico$/.test(msg.location()?.url ?? "")) problems.console.push(`${where}: ${msg.text()}${msg.location()?.url ? ` (${msg.location().url}:${msg.location().lineNumber})` : ""}`);
  };
  page.on("console", onConsole("page"));
  page.on("worker", (w) => w.on("console", onConsole(`worker ${w.url()}`)));
  page.on("pageerror", (e) => problems.pageerror.push(String(e?.stack ?? e)));
  page.on("requestfailed", (r) => problems.requests.push(`${r.method()} ${r.url()} failed: ${r.failure()?.errorText}`));
  page.on("response", (r) => { if (r.status() >= 400 && !new URL(r.url()).pathname.endsWith("/favicon.ico")) problems.requests.push(`${r.request().method()} ${r.url()} answered ${r.status()}`); });
  await page.addInitScript(recordStates);
  const url = exact ?? (scenario ? `${pageUrl}?scenario=${scenario}` : pageUrl);
  const response = await page.goto(url, { waitUntil: "load", timeout: LOAD_TIMEOUT });
  assert.ok(response && response.ok(), `GET ${url} answered ${response?.status()}`);
  return { page, problems };
}

export function describeProblems(problems) {
  return JSON.stringify(problems, null, 2);
}

export function assertNoProblems(problems, { allowConsole = false } = {}) {
  const found = { ...problems, console: allowConsole ? [] : problems.console };
  const none = found.console.length === 0 && found.pageerror.length === 0 && found.requests.length === 0;
  assert.ok(none, `the page reported problems (console errors, uncaught exceptions, failed or >= 400 requests):\n${describeProblems(found)}`);
}

/** Whether the page is cross-origin isolated, and the threads its last computation used. */
export async function engineThreads(page) {
  return page.evaluate(() => ({
    isolated: window.crossOriginIsolated,
    cores: navigator.hardwareConcurrency,
    threads: window.__reachguard?.timings.at(-1)?.threads,
  }));
}

export async function pageStatus(page) {
  return page.evaluate(() => ({
    state: document.body?.dataset.state,
    error: document.getElementById("error")?.textContent ?? "(no #error element)",
    certificate: document.getElementById("certificate")?.textContent ?? "(no #certificate element)",
    states: window.__testStates,
    computations: window.__reachguard?.computations,
  }));
}

/** Waits until body[data-state] is `ready` or `error` (the first computation after load). */
export async function waitLoaded(page, problems) {
  try {
    await page.waitForFunction(() => ["ready", "error"].includes(document.body?.dataset.state), null, { timeout: LOAD_TIMEOUT, polling: 100 });
  } catch (e) {
    const s = await pageStatus(page).catch(() => ({}));
    throw new Error(`the page did not reach state ready or error within ${LOAD_TIMEOUT / 1000} s: body[data-state] = ${JSON.stringify(s.state)}, #error = ${JSON.stringify(s.error)}; problems: ${describeProblems(problems)}`, { cause: e });
  }
}

/**
 * Runs `act` (an edit or a click) and waits until the page went through state `computing` and
 * settled in `ready` or `error` again. Returns the settled state.
 */
export async function afterComputation(page, problems, what, timeout, act) {
  const mark = await page.evaluate(() => window.__testStates.length);
  const computationsBefore = await page.evaluate(() => window.__reachguard?.computations);
  await act();
  try {
    await page.waitForFunction((n) => {
      const log = window.__testStates.slice(n);
      const computed = log.some((e) => e.old === "computing" || e.now === "computing");
      return computed && ["ready", "error"].includes(document.body.dataset.state);
    }, mark, { timeout, polling: 50 });
  } catch (e) {
    const s = await pageStatus(page).catch(() => ({}));
    throw new Error(`${what}: the page did not go through state computing and back to ready or error within ${timeout / 1000} s; state changes since: ${JSON.stringify((s.states ?? []).slice(mark))}, now ${JSON.stringify(s.state)}, #error = ${JSON.stringify(s.error)}; problems: ${describeProblems(problems)}`, { cause: e });
  }
  const s = await pageStatus(page);
  if (typeof computationsBefore === "number") {
    assert.ok(s.computations > computationsBefore, `${what}: window.__reachguard.computations did not increase (${computationsBefore} -> ${s.computations})`);
  }
  return s;
}

export async function assertReady(page, what) {
  const s = await pageStatus(page);
  assert.equal(s.state, "ready", `${what}: body[data-state] is ${JSON.stringify(s.state)}, not "ready"; #error says ${JSON.stringify(s.error)}`);
  assert.equal(s.error.trim(), "", `${what}: #error should be empty when the state is ready, but says ${JSON.stringify(s.error)}`);
  return s;
}

/**
 * Pixels of #plot near each drawing colour, pixels of a red or blue hue (the 3-D view blends its
 * transparent sets), the canvas size and a hash of its pixels. `region` limits the count to a
 * band of columns, as fractions of the width (the panels of the side-by-side view).
 */
export async function readPlot(page, region = { from: 0, to: 1 }) {
  return page.evaluate(({ colours, tolerance, region }) => {
    const canvas = document.getElementById("plot");
    if (!(canvas instanceof HTMLCanvasElement)) return { error: "#plot is not a canvas element" };
    const ctx = canvas.getContext("2d");
    const x0 = Math.floor(region.from * canvas.width), x1 = Math.ceil(region.to * canvas.width);
    const { data, width, height } = ctx.getImageData(x0, 0, x1 - x0, canvas.height);
    const counts = Object.fromEntries(Object.keys(colours).map((k) => [k, 0]));
    const entries = Object.entries(colours);
    let white = 0, reddish = 0, bluish = 0;
    let hash = 0x811c9dc5;
    const words = new Uint32Array(data.buffer, data.byteOffset, data.byteLength / 4);
    for (let i = 0; i < words.length; i++) {
      hash = Math.imul(hash ^ words[i], 0x01000193) >>> 0;
      const r = data[4 * i], g = data[4 * i + 1], b = data[4 * i + 2];
      if (r === 255 && g === 255 && b === 255) { white++; continue; }
      if (r > g + 25 && r > b + 25) reddish++;
      if (b > r + 25) bluish++;
      for (const [name, [cr, cg, cb]] of entries) {
        if (Math.abs(r - cr) <= tolerance && Math.abs(g - cg) <= tolerance && Math.abs(b - cb) <= tolerance) {
          counts[name]++;
          break;
        }
      }
    }
    return { width, height, counts, white, reddish, bluish, hash: hash.toString(16) };
  }, { colours: COLOURS, tolerance: COLOUR_TOLERANCE, region });
}

export async function assertBothAircraftDrawn(page, what, options) {
  return assertPlotShowsBothAircraft(await readPlot(page), what, options);
}

/**
 * Every drawing colour shows on more than MIN_PIXELS pixels. With `outerMayHide` only the inner
 * colours must: after synthesis an aircraft's outer sets can be so close to its inner ones that
 * the inner sets, drawn on top, cover them.
 */
export function assertPlotShowsBothAircraft(plot, what, { outerMayHide = false } = {}) {
  assert.ok(!plot.error, `${what}: ${plot.error}`);
  assert.ok(plot.width > 0 && plot.height > 0, `${what}: #plot is ${plot.width}x${plot.height}`);
  for (const [name, n] of Object.entries(plot.counts)) {
    if (outerMayHide && name.endsWith("outer")) continue;
    assert.ok(n > MIN_PIXELS, `${what}: #plot has ${n} pixels of ${name} (${"#" + COLOURS[name].map((c) => c.toString(16).padStart(2, "0")).join("")}, within ${COLOUR_TOLERANCE} per channel), want more than ${MIN_PIXELS}; all counts: ${JSON.stringify(plot.counts)}, white: ${plot.white} of ${plot.width * plot.height}`);
  }
  return plot;
}

export async function screenshot(page, file) {
  await page.screenshot({ path: join(artifacts, file), fullPage: true });
}

export function assertNotCertified(status, what) {
  assert.match(status.certificate, /not certified/, `${what}: #certificate should say "not certified" (the initial tubes of the paper scenarios collide), but says ${JSON.stringify(status.certificate)}`);
}

export function assertCertified(status, what) {
  assert.match(status.certificate, /certified/, `${what}: #certificate should say "certified", but says ${JSON.stringify(status.certificate)}`);
  assert.doesNotMatch(status.certificate, /not certified/, `${what}: #certificate still says "not certified" after solve: ${JSON.stringify(status.certificate)}`);
}

export async function scenarioText(page) {
  const text = await page.inputValue("#scenario-json");
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new Error(`#scenario-json does not hold valid JSON after load: ${e.message}; it holds ${JSON.stringify(text.slice(0, 200))}`);
  }
}

