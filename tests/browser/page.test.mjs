// Browser tests of the page in www/: Debian's headless Chromium (driven by playwright-core from
// tools/) loads the page from scripts/serve.mjs, like a person would, and checks what it shows.
// Run: `node --test tests/browser/` after `bash scripts/install-tools.sh` (chromium,
// playwright-core) and `bash scripts/build-package.sh` (pkg/). Screenshots of each state land in
// test-artifacts/browser/.
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const artifacts = join(root, "test-artifacts", "browser");
const chromiumPath = process.env.REACHGUARD_CHROMIUM ?? "/usr/bin/chromium";
const playwrightEntry = join(root, "tools", "node_modules", "playwright-core", "index.mjs");

const SCENARIOS = [
  { name: "quadrotor-pair", short: "quadrotor" },
  { name: "fixedwing-pair", short: "fixedwing" },
];
// The page's drawing colours (opaque, on white).
const COLOURS = {
  "A outer": [0xf4, 0xa6, 0xa6],
  "A inner": [0xd6, 0x27, 0x28],
  "B outer": [0x9e, 0xca, 0xe1],
  "B inner": [0x1f, 0x77, 0xb4],
};
const COLOUR_TOLERANCE = 10; // largest per-channel difference that still counts as the colour
const MIN_PIXELS = 50;
const LOAD_TIMEOUT = 90_000; // first load compiles the wasm module
const SOLVE_TIMEOUT = 150_000; // solve takes about 1-2 s in wasm; generous for a busy machine
const EDIT_TIMEOUT = 60_000;
const TEST_TIMEOUT = 300_000;

let chromium;
let context;
let userDataDir;
let server;
let pageUrl;

/** Starts scripts/serve.mjs on a free port and resolves with the page URL it prints. */
function startServer() {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, [join(root, "scripts", "serve.mjs"), "--port", "0"], {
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

function stopServer() {
  if (!server || server.exitCode !== null || server.signalCode !== null) return Promise.resolve();
  return new Promise((resolve) => {
    const timer = setTimeout(() => { server.kill("SIGKILL"); }, 5_000);
    server.once("exit", () => { clearTimeout(timer); resolve(); });
    server.kill("SIGTERM");
  });
}

// Records every change of body[data-state] (old and new value), so a test can tell that a
// computation really ran even when the page debounces edits or computes fast.
function recordStates() {
  window.__testStates = [];
  new MutationObserver((records) => {
    for (const r of records) {
      if (r.target === document.body) window.__testStates.push({ old: r.oldValue, now: document.body.dataset.state });
    }
  }).observe(document, { subtree: true, attributes: true, attributeOldValue: true, attributeFilter: ["data-state"] });
}

/** Opens a fresh page and collects console errors, uncaught exceptions and failed requests. */
async function openPage(scenario) {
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
  const url = scenario ? `${pageUrl}?scenario=${scenario}` : pageUrl;
  const response = await page.goto(url, { waitUntil: "load", timeout: LOAD_TIMEOUT });
  assert.ok(response && response.ok(), `GET ${url} answered ${response?.status()}`);
  return { page, problems };
}

function describeProblems(problems) {
  return JSON.stringify(problems, null, 2);
}

function assertNoProblems(problems, { allowConsole = false } = {}) {
  const found = { ...problems, console: allowConsole ? [] : problems.console };
  const none = found.console.length === 0 && found.pageerror.length === 0 && found.requests.length === 0;
  assert.ok(none, `the page reported problems (console errors, uncaught exceptions, failed or >= 400 requests):\n${describeProblems(found)}`);
}

async function pageStatus(page) {
  return page.evaluate(() => ({
    state: document.body?.dataset.state,
    error: document.getElementById("error")?.textContent ?? "(no #error element)",
    certificate: document.getElementById("certificate")?.textContent ?? "(no #certificate element)",
    states: window.__testStates,
    computations: window.__reachguard?.computations,
  }));
}

/** Waits until body[data-state] is `ready` or `error` (the first computation after load). */
async function waitLoaded(page, problems) {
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
async function afterComputation(page, problems, what, timeout, act) {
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

async function assertReady(page, what) {
  const s = await pageStatus(page);
  assert.equal(s.state, "ready", `${what}: body[data-state] is ${JSON.stringify(s.state)}, not "ready"; #error says ${JSON.stringify(s.error)}`);
  assert.equal(s.error.trim(), "", `${what}: #error should be empty when the state is ready, but says ${JSON.stringify(s.error)}`);
  return s;
}

/** Pixels of #plot near each drawing colour, plus the canvas size and a hash of its pixels. */
async function readPlot(page) {
  return page.evaluate(({ colours, tolerance }) => {
    const canvas = document.getElementById("plot");
    if (!(canvas instanceof HTMLCanvasElement)) return { error: "#plot is not a canvas element" };
    let ctx = canvas.getContext("2d");
    if (!ctx) {
      // Not a 2-D canvas: copy what it shows onto one.
      const copy = document.createElement("canvas");
      copy.width = canvas.width;
      copy.height = canvas.height;
      ctx = copy.getContext("2d");
      ctx.drawImage(canvas, 0, 0);
    }
    const { data, width, height } = ctx.getImageData(0, 0, canvas.width, canvas.height);
    const counts = Object.fromEntries(Object.keys(colours).map((k) => [k, 0]));
    const entries = Object.entries(colours);
    let white = 0;
    let hash = 0x811c9dc5;
    const words = new Uint32Array(data.buffer, data.byteOffset, data.byteLength / 4);
    for (let i = 0; i < words.length; i++) {
      hash = Math.imul(hash ^ words[i], 0x01000193) >>> 0;
      const r = data[4 * i], g = data[4 * i + 1], b = data[4 * i + 2];
      if (r === 255 && g === 255 && b === 255) { white++; continue; }
      for (const [name, [cr, cg, cb]] of entries) {
        if (Math.abs(r - cr) <= tolerance && Math.abs(g - cg) <= tolerance && Math.abs(b - cb) <= tolerance) {
          counts[name]++;
          break;
        }
      }
    }
    return { width, height, counts, white, hash: hash.toString(16) };
  }, { colours: COLOURS, tolerance: COLOUR_TOLERANCE });
}

async function assertBothAircraftDrawn(page, what) {
  return assertPlotShowsBothAircraft(await readPlot(page), what);
}

function assertPlotShowsBothAircraft(plot, what) {
  assert.ok(!plot.error, `${what}: ${plot.error}`);
  assert.ok(plot.width > 0 && plot.height > 0, `${what}: #plot is ${plot.width}x${plot.height}`);
  for (const [name, n] of Object.entries(plot.counts)) {
    assert.ok(n > MIN_PIXELS, `${what}: #plot has ${n} pixels of ${name} (${"#" + COLOURS[name].map((c) => c.toString(16).padStart(2, "0")).join("")}, within ${COLOUR_TOLERANCE} per channel), want more than ${MIN_PIXELS}; all counts: ${JSON.stringify(plot.counts)}, white: ${plot.white} of ${plot.width * plot.height}`);
  }
  return plot;
}

async function screenshot(page, file) {
  await page.screenshot({ path: join(artifacts, file), fullPage: true });
}

function assertNotCertified(status, what) {
  assert.match(status.certificate, /not certified/, `${what}: #certificate should say "not certified" (the initial tubes of the paper scenarios collide), but says ${JSON.stringify(status.certificate)}`);
}

function assertCertified(status, what) {
  assert.match(status.certificate, /certified/, `${what}: #certificate should say "certified", but says ${JSON.stringify(status.certificate)}`);
  assert.doesNotMatch(status.certificate, /not certified/, `${what}: #certificate still says "not certified" after solve: ${JSON.stringify(status.certificate)}`);
}

async function scenarioText(page) {
  const text = await page.inputValue("#scenario-json");
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new Error(`#scenario-json does not hold valid JSON after load: ${e.message}; it holds ${JSON.stringify(text.slice(0, 200))}`);
  }
}

describe("the page in www/, in headless Chromium", { timeout: 30 * 60_000 }, () => {
  before(async () => {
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
      timeout: 60_000,
    });
  });

  after(async () => {
    await context?.close().catch(() => {});
    await stopServer();
    if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
  });

  for (const { name, short } of SCENARIOS) {
    describe(`scenario ${name}`, () => {
      let page;
      let problems;
      before(async () => {
        ({ page, problems } = await openPage(name));
        await waitLoaded(page, problems);
      });
      after(async () => { await page?.close().catch(() => {}); });

      test("loads without console errors or failed requests, reaches ready, not certified", { timeout: TEST_TIMEOUT }, async () => {
        await screenshot(page, `loaded-${short}.png`);
        const status = await assertReady(page, `loading ${name}`);
        assertNoProblems(problems);
        assert.equal(await page.inputValue("#scenario-select"), name, `#scenario-select should show ${name} for ?scenario=${name}`);
        const scenario = await scenarioText(page);
        assert.equal(scenario.name, name, `#scenario-json should hold the ${name} scenario, holds ${JSON.stringify(scenario.name)}`);
        assertNotCertified(status, `loading ${name}`);
      });

      test("the plot shows outer and inner sets of both aircraft", { timeout: TEST_TIMEOUT }, async () => {
        await assertBothAircraftDrawn(page, `plot of ${name} after load`);
      });

      test("solve synthesises certified tubes and draws them", { timeout: TEST_TIMEOUT }, async () => {
        const status = await afterComputation(page, problems, `solve of ${name}`, SOLVE_TIMEOUT, () => page.click("#solve"));
        await screenshot(page, short === "quadrotor" ? "solved.png" : `solved-${short}.png`);
        assert.equal(status.state, "ready", `solve of ${name}: state is ${JSON.stringify(status.state)}, #error says ${JSON.stringify(status.error)}`);
        assertCertified(status, `solve of ${name}`);
        await assertBothAircraftDrawn(page, `plot of ${name} after solve`);
        assertNoProblems(problems);
      });
    });
  }

  test("changing the separation or the scenario JSON recomputes the tubes", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await openPage("quadrotor-pair");
    try {
      await waitLoaded(page, problems);
      await assertReady(page, "loading quadrotor-pair");
      const loaded = await readPlot(page);

      const separation = Number(await page.inputValue("#separation"));
      const scenario = await scenarioText(page);
      assert.equal(separation, scenario.separation, `#separation (${separation}) should show the scenario's separation (${scenario.separation})`);
      const wider = String(scenario.separation + 0.5);
      await afterComputation(page, problems, `changing #separation to ${wider}`, EDIT_TIMEOUT, async () => {
        await page.fill("#separation", wider);
        await page.dispatchEvent("#separation", "change");
      });
      await assertReady(page, `after changing #separation to ${wider}`);
      const before = await readPlot(page); // checked below, after the screenshot of the edit

      // Move aircraft A's initial centre by +1 m in x: the drawing must move.
      const edited = await scenarioText(page);
      assert.ok(Array.isArray(edited.aircraft?.[0]?.initialSet?.center), "quadrotor-pair: aircraft[0].initialSet.center is not an array in #scenario-json");
      edited.aircraft[0].initialSet.center[0] += 1;
      await afterComputation(page, problems, "moving aircraft A by +1 m in x in #scenario-json", EDIT_TIMEOUT, () => page.fill("#scenario-json", JSON.stringify(edited, null, 2)));
      await screenshot(page, "edited.png");
      await assertReady(page, "after moving aircraft A by +1 m");
      assertPlotShowsBothAircraft(before, "plot after changing the separation");
      const moved = await assertBothAircraftDrawn(page, "plot after moving aircraft A by +1 m");
      assert.notEqual(moved.hash, before.hash, `the plot did not change after moving aircraft A's initial centre by +1 m in x (pixel hash ${moved.hash}; counts before ${JSON.stringify(before.counts)}, after ${JSON.stringify(moved.counts)})`);
      assert.notEqual(moved.hash, loaded.hash, "the plot after the edits is the same as after load");
      assertNoProblems(problems);
    } finally {
      await page.close().catch(() => {});
    }
  });

  test("invalid JSON and an invalid matrix show the error with its path; valid JSON recovers", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await openPage("quadrotor-pair");
    try {
      await waitLoaded(page, problems);
      await assertReady(page, "loading quadrotor-pair");
      const valid = await page.inputValue("#scenario-json");

      let s = await afterComputation(page, problems, "typing malformed JSON", EDIT_TIMEOUT, () => page.fill("#scenario-json", '{"horizon": '));
      assert.equal(s.state, "error", `malformed JSON: state should be "error", is ${JSON.stringify(s.state)}`);
      assert.match(s.error, /malformed_json/, `malformed JSON: #error should contain the code malformed_json, says ${JSON.stringify(s.error)}`);

      const negative = JSON.parse(valid);
      negative.aircraft[1].controlSet.shape.diagonal[0] = -0.01;
      s = await afterComputation(page, problems, "a negative control-set diagonal of aircraft B", EDIT_TIMEOUT, () => page.fill("#scenario-json", JSON.stringify(negative, null, 2)));
      await screenshot(page, "error.png");
      assert.equal(s.state, "error", `negative diagonal: state should be "error", is ${JSON.stringify(s.state)}; #error says ${JSON.stringify(s.error)}`);
      assert.match(s.error, /not_positive_semidefinite/, `negative diagonal: #error should contain the code not_positive_semidefinite, says ${JSON.stringify(s.error)}`);
      assert.ok(s.error.includes("aircraft[1].controlSet.shape"), `negative diagonal: #error should contain the path aircraft[1].controlSet.shape, says ${JSON.stringify(s.error)}`);

      s = await afterComputation(page, problems, "restoring the valid scenario JSON", EDIT_TIMEOUT, () => page.fill("#scenario-json", valid));
      await assertReady(page, "after restoring the valid scenario JSON");
      assertNotCertified(s, "after restoring the valid scenario JSON");
      await assertBothAircraftDrawn(page, "plot after restoring the valid scenario JSON");
      // Console messages about the invalid input are the page's business; crashes and failed
      // requests are not.
      assertNoProblems(problems, { allowConsole: true });
    } finally {
      await page.close().catch(() => {});
    }
  });
});
