// Edit-to-redraw benchmark of the page (issue 5): in Debian's headless Chromium, changes the
// separation of the quadrotor scenario (30 directions) `runs` times (after 5 untimed edits)
// and reads the page's own
// performance measures (`edit-to-redraw-*`: from the edit to the finished redraw, including the
// worker's reach, certificate and projection, `computeMs`). Prints median and min-max.
//   bash scripts/build-package.sh && node bench/page-bench.mjs [runs] [--json OUT]
// Like the browser tests it needs chromium and tools/node_modules/playwright-core
// (bash scripts/install-tools.sh).
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { stats } from "./stats.mjs";

const repo = join(dirname(fileURLToPath(import.meta.url)), "..");
const runs = Number(process.argv.slice(2).find((a) => /^\d+$/.test(a)) ?? 15);
const WARM_UP = 5; // edits before the timed ones
const jsonAt = process.argv.indexOf("--json");
const { chromium } = await import(join(repo, "tools", "node_modules", "playwright-core", "index.mjs"));

function serve() {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, [join(repo, "scripts", "serve.mjs"), "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
    child.stdout.setEncoding("utf8");
    child.stdout.on("data", (text) => {
      const m = text.match(/reachguard page: (\S+)/);
      if (m) resolve({ child, url: m[1] });
    });
    child.on("exit", (code) => reject(new Error(`scripts/serve.mjs exited with ${code}`)));
  });
}

const fmt = ({ median, min, max }) => `${median.toFixed(1)} ms (${min.toFixed(1)}-${max.toFixed(1)})`;

const { child, url } = await serve();
const profile = mkdtempSync(join(tmpdir(), "reachguard-bench-"));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.REACHGUARD_CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  viewport: { width: 1280, height: 800 },
});
try {
  const page = await context.newPage();
  await page.goto(`${url}?scenario=quadrotor-pair`);
  // Waits in the page for the n-th finished redraw, woken by the page's own state changes: a
  // poll from here (a DevTools round trip every few ms) would compete with the page for this
  // machine's two cores while it is being timed.
  const ready = (n) => page.evaluate((n) => new Promise((resolve, reject) => {
    const done = () => document.body.dataset.state === "ready" && window.__reachguard.timings.length >= n;
    const failed = () => document.body.dataset.state === "error";
    const error = () => new Error(`the page reports an error: ${document.getElementById("error")?.textContent}`);
    if (done()) return resolve();
    if (failed()) return reject(error());
    const timer = setTimeout(() => reject(new Error(`no redraw ${n} within 120 s`)), 120_000);
    const observer = new MutationObserver(() => {
      if (failed()) {
        observer.disconnect();
        clearTimeout(timer);
        reject(error());
      }
      if (!done()) return;
      observer.disconnect();
      clearTimeout(timer);
      resolve();
    });
    observer.observe(document.body, { attributes: true, attributeFilter: ["data-state"] });
  }), n);
  await ready(1);
  // V8 first runs a wasm function from its baseline compiler and moves it to the optimising one
  // once it is hot; the first few edits after the page loads are slower (on this machine up to
  // 1.5x). Those are not timed: the figure is the steady state of a person editing.
  for (let i = 0; i < WARM_UP + runs; i++) {
    await page.fill("#separation", String(1 + 0.01 * (i + 1)));
    await page.dispatchEvent("#separation", "change");
    await ready(i + 2);
  }
  const timings = (await page.evaluate(() => window.__reachguard.timings)).slice(1 + WARM_UP);
  const engine = await page.evaluate(() => window.__reachguard.state.reply.computeMs);
  const result = {
    chromium: context.browser()?.version() ?? null,
    runs,
    total: stats(timings.map((t) => t.totalMs)),
    worker: stats(timings.map((t) => t.computeMs)),
  };
  if (jsonAt > 0) writeFileSync(process.argv[jsonAt + 1], JSON.stringify(result, null, 2));
  console.log(`page edit-to-redraw, quadrotor-pair, 30 directions, ${runs} separation edits after ${WARM_UP} untimed (Chromium ${context.browser()?.version() ?? ""}):`);
  console.log(`  edit to finished redraw: ${fmt(stats(timings.map((t) => t.totalMs)))}`);
  console.log(`  of which the workers (reach + drawings | certificate, the slower of the two): ${fmt(stats(timings.map((t) => t.computeMs)))}`);
  console.log(`  target: under 50 ms; last worker time ${engine.toFixed(1)} ms`);
} finally {
  await context.close();
  child.kill();
  rmSync(profile, { recursive: true, force: true });
}
