// Browser tests of what a person does with the page: drag a start point, use the controls and
// the keyboard, share the view by its URL, download the result and the picture, switch to the
// 3-D, control-set and before/after views, and read it at 1280x800 and on a phone-sized screen.
// Run with the other browser tests: `node --test tests/browser/`.
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { readFile } from "node:fs/promises";
import { join } from "node:path";
import { pathToFileURL } from "node:url";
import {
  COLOURS, SOLVE_TIMEOUT, EDIT_TIMEOUT, TEST_TIMEOUT, artifacts, setUp, shutDown, openPage, waitLoaded,
  afterComputation, assertReady, assertNoProblems, readPlot, assertPlotShowsBothAircraft, screenshot,
  assertCertified, assertNotCertified, scenarioText, root,
} from "./harness.mjs";

const MIN_HUE_PIXELS = 500;

/** The client coordinates of aircraft `i`'s start point (the white handle) on the plot. */
async function startPointOnScreen(page, i) {
  return page.evaluate((i) => {
    const { state } = window.__reachguard;
    const d = state.reply.before.plane[i];
    const frame = state.frames[0];
    const [px, py] = frame.map(d.centers[0], d.centers[1]);
    const canvas = document.getElementById("plot");
    const r = canvas.getBoundingClientRect();
    return { x: r.left + (px * r.width) / canvas.width, y: r.top + (py * r.height) / canvas.height, scale: r.width / canvas.width, sx: frame.sx, sy: frame.sy };
  }, i);
}

async function loaded(name) {
  const opened = await openPage(name);
  await waitLoaded(opened.page, opened.problems);
  await assertReady(opened.page, `loading ${name}`);
  return opened;
}

/** Picks a radio button; the 3-D view may project first (state computing), then ready. */
async function choose(page, name, value) {
  await page.check(`input[name=${name}][value="${value}"]`);
  await page.waitForFunction(() => document.body.dataset.state === "ready", null, { timeout: EDIT_TIMEOUT, polling: 50 });
}

async function download(page, button) {
  const [file] = await Promise.all([page.waitForEvent("download", { timeout: EDIT_TIMEOUT }), page.click(button)]);
  const path = join(artifacts, `download-${file.suggestedFilename()}`);
  await file.saveAs(path);
  return { name: file.suggestedFilename(), bytes: await readFile(path) };
}

describe("working with the page in headless Chromium", { timeout: 30 * 60_000 }, () => {
  before(setUp);
  after(shutDown);

  test("dragging a start point moves the aircraft in the scenario and recomputes the drawing", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await loaded("quadrotor-pair");
    try {
      const before = await readPlot(page);
      const scenario = await scenarioText(page);
      const start = await startPointOnScreen(page, 0);
      const [dxPx, dyPx] = [-60, 40]; // screen pixels: left and down
      await afterComputation(page, problems, "dragging aircraft A's start point", EDIT_TIMEOUT, async () => {
        await page.mouse.move(start.x, start.y);
        await page.mouse.down();
        await page.mouse.move(start.x + dxPx, start.y + dyPx, { steps: 6 });
        await page.mouse.up();
      });
      await page.waitForFunction(() => document.body.dataset.state === "ready", null, { timeout: EDIT_TIMEOUT });
      await screenshot(page, "dragged.png");
      const moved = await scenarioText(page);
      const dx = moved.aircraft[0].initialSet.center[0] - scenario.aircraft[0].initialSet.center[0];
      const dy = moved.aircraft[0].initialSet.center[1] - scenario.aircraft[0].initialSet.center[1];
      const want = [dxPx / start.scale / start.sx, -dyPx / start.scale / start.sy];
      assert.ok(Math.abs(dx - want[0]) < 0.05 * Math.abs(want[0]) + 0.01, `dragging A by ${dxPx} px moved it by ${dx} m in x, want about ${want[0]}`);
      assert.ok(Math.abs(dy - want[1]) < 0.05 * Math.abs(want[1]) + 0.01, `dragging A by ${dyPx} px moved it by ${dy} m in y, want about ${want[1]}`);
      assert.deepEqual(moved.aircraft[1], scenario.aircraft[1], "dragging A changed aircraft B");
      const after = await readPlot(page);
      assert.notEqual(after.hash, before.hash, "the plot did not change after the drag");
      // The drawn start point is where the pointer let go.
      const now = await startPointOnScreen(page, 0);
      assert.ok(Math.hypot(now.x - start.x - dxPx, now.y - start.y - dyPx) < 4, `A's start point is drawn at (${now.x}, ${now.y}), the pointer let go at (${start.x + dxPx}, ${start.y + dyPx})`);
      assertNoProblems(problems);
    } finally {
      await page.close();
    }
  });

  test("the keyboard reaches every control, moves a start point and solves", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await loaded("quadrotor-pair");
    try {
      const unlabelled = await page.evaluate(() => [...document.querySelectorAll("input, select, textarea, button, canvas")]
        .filter((el) => !(el.labels?.length || el.getAttribute("aria-label") || (el.tagName === "BUTTON" && el.textContent.trim())))
        .map((el) => el.id || el.outerHTML.slice(0, 60)));
      assert.deepEqual(unlabelled, [], "controls without a label or accessible name");

      const reached = new Set();
      await page.focus("#scenario-select");
      for (let i = 0; i < 40; i++) {
        reached.add(await page.evaluate(() => document.activeElement?.id || document.activeElement?.name || document.activeElement?.tagName));
        await page.keyboard.press("Tab");
      }
      for (const id of ["scenario-select", "separation", "k", "method", "yielding", "directions", "solve", "reach", "scenario-json", "download-json", "download-png", "download-svg", "copy-link", "view", "plot", "play", "time"]) {
        assert.ok(reached.has(id), `Tab never reached #${id} (reached: ${[...reached].join(", ")})`);
      }

      const scenario = await scenarioText(page);
      const width = await page.evaluate(() => { const [x0, x1] = window.__reachguard.state.frames[0].bounds; return x1 - x0; });
      await page.focus("#plot");
      await page.keyboard.press("2");
      await afterComputation(page, problems, "ArrowRight on the plot with aircraft B picked", EDIT_TIMEOUT, () => page.keyboard.press("ArrowRight"));
      const moved = await scenarioText(page);
      const dx = moved.aircraft[1].initialSet.center[0] - scenario.aircraft[1].initialSet.center[0];
      assert.ok(Math.abs(dx - 0.02 * width) < 1e-3 + 1e-3 * width, `ArrowRight moved B by ${dx} m in x, want 2% of the plot's ${width} m`);
      assert.deepEqual(moved.aircraft[0], scenario.aircraft[0], "the arrow key moved A although B was picked");
      await afterComputation(page, problems, "ArrowLeft on the plot", EDIT_TIMEOUT, () => page.keyboard.press("ArrowLeft"));
      assert.deepEqual(await scenarioText(page), scenario, "ArrowLeft after ArrowRight should restore the scenario");

      await page.focus("#solve");
      const s = await afterComputation(page, problems, "Enter on the Solve button", SOLVE_TIMEOUT, () => page.keyboard.press("Enter"));
      assertCertified(s, "solving by keyboard");
      assertNoProblems(problems);
    } finally {
      await page.close();
    }
  });

  test("k, method, yielding aircraft and directions edit the scenario and recompute", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await loaded("quadrotor-pair");
    try {
      const edits = [
        ["#k", "0.5", (s) => s.synthesis.k === 0.5],
        ["#directions", "12", (s) => s.directions.count === 12],
      ];
      for (const [selector, value, holds] of edits) {
        await afterComputation(page, problems, `setting ${selector} to ${value}`, EDIT_TIMEOUT, async () => {
          await page.fill(selector, value);
          await page.dispatchEvent(selector, "change");
        });
        assert.ok(holds(await scenarioText(page)), `${selector} = ${value} is not in #scenario-json`);
      }
      await afterComputation(page, problems, "choosing the matrix-norm method", EDIT_TIMEOUT, () => page.selectOption("#method", "matrixNorm"));
      await afterComputation(page, problems, "making A the yielding aircraft", EDIT_TIMEOUT, () => page.selectOption("#yielding", "A"));
      const scenario = await scenarioText(page);
      assert.equal(scenario.synthesis.method, "matrixNorm");
      assert.equal(scenario.synthesis.yielding, "A");

      await afterComputation(page, problems, "solve with the edited options", SOLVE_TIMEOUT, () => page.click("#solve"));
      await assertReady(page, "solve with k 0.5, matrix norm, A yielding, 12 directions");
      const details = await page.textContent("#details");
      assert.match(details, /method matrixNorm/, `#details should name the method: ${details}`);
      assert.match(details, /A yields/, `#details should say that A yields: ${details}`);
      assert.match(details, /^k = 0\.500: /m, `the first attempt should use k = 0.5: ${details}`);
      const result = JSON.parse((await download(page, "#download-json")).bytes.toString("utf8"));
      assert.equal(result.kind, "solve");
      assert.equal(result.result.tubes.initial[0].directionCount, 12, "the solve's tubes should have 12 directions");
      assertNoProblems(problems);
    } finally {
      await page.close();
    }
  });

  test("an edit's certificate, computed in the second worker, is the module's certificate", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await loaded("quadrotor-pair");
    try {
      const before = await page.evaluate(() => window.__reachguard.state.reply.before.certificate.pairs[0].minMargin);
      await afterComputation(page, problems, "changing #separation to 0.05", EDIT_TIMEOUT, async () => {
        await page.fill("#separation", "0.05");
        await page.dispatchEvent("#separation", "change");
      });
      await assertReady(page, "after the separation edit");
      const shown = await page.evaluate(() => window.__reachguard.state.reply.before.certificate);
      const text = JSON.stringify(await scenarioText(page));
      const engine = await import(pathToFileURL(join(root, "pkg", "reachguard.js")).href);
      engine.initSync({ module: await readFile(join(root, "pkg", "reachguard_bg.wasm")) });
      const expected = engine.reach(text, { tubes: false, certificate: true }).certificate;
      assert.equal(shown.certified, expected.certified);
      assert.equal(shown.pairs[0].minMargin, expected.pairs[0].minMargin, "the page's least margin is the module's, bit for bit");
      assert.deepEqual(Array.from(shown.pairs[0].sampleMargins), Array.from(expected.pairs[0].sampleMargins));
      const details = await page.textContent("#details");
      assert.match(details, new RegExp(`least margin ${expected.pairs[0].minMargin.toFixed(3)} m`), `#details: ${details}`);
      assert.ok(shown.pairs[0].minMargin > before + 0.5, `a separation 0.95 m smaller should raise the least margin (${before} -> ${shown.pairs[0].minMargin})`);
      assertNoProblems(problems);
    } finally {
      await page.close();
    }
  });

  test("the URL holds the scenario and the view; opening it restores them", { timeout: TEST_TIMEOUT }, async () => {
    const first = await loaded("quadrotor-pair");
    let second;
    try {
      await afterComputation(first.page, first.problems, "changing #separation to 1.7", EDIT_TIMEOUT, async () => {
        await first.page.fill("#separation", "1.7");
        await first.page.dispatchEvent("#separation", "change");
      });
      await choose(first.page, "view", "3d");
      await first.page.waitForFunction(() => /[#&]view=3d/.test(location.hash) && /[#&]s=/.test(location.hash), null, { timeout: EDIT_TIMEOUT });
      const url = await first.page.evaluate(() => location.href);
      second = await openPage(null, { url: url.replace(/\?[^#]*/, "") });
      await waitLoaded(second.page, second.problems);
      await assertReady(second.page, "opening the shared URL");
      const restored = await scenarioText(second.page);
      assert.equal(restored.separation, 1.7, "the shared URL did not restore the separation");
      assert.deepEqual(restored, await scenarioText(first.page), "the shared URL restores a different scenario");
      assert.ok(await second.page.isChecked('input[name=view][value="3d"]'), "the shared URL did not restore the 3-D view");
      assert.equal(await second.page.inputValue("#separation"), "1.7");
      assertNoProblems(second.problems);
    } finally {
      await first.page.close();
      await second?.page.close();
    }
  });

  test("downloads: the result as JSON, the picture as PNG and as SVG", { timeout: TEST_TIMEOUT }, async () => {
    const { page, problems } = await loaded("quadrotor-pair");
    try {
      const json = await download(page, "#download-json");
      assert.match(json.name, /^quadrotor-pair-reach-plane\.json$/);
      const result = JSON.parse(json.bytes.toString("utf8"));
      assert.equal(result.scenario.name, "quadrotor-pair");
      assert.equal(result.result.certificate.certified, false);
      assert.equal(result.result.aircraft[0].centers.length, 201 * 10, "the tubes should come as plain lists");

      const png = await download(page, "#download-png");
      assert.deepEqual([...png.bytes.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a], "not a PNG");
      assert.ok(png.bytes.length > 5_000, `the PNG is only ${png.bytes.length} bytes`);

      const svg = (await download(page, "#download-svg")).bytes.toString("utf8");
      assert.match(svg, /^<svg xmlns="http:\/\/www\.w3\.org\/2000\/svg" width="900" height="600"/);
      for (const [name, rgb] of Object.entries(COLOURS)) {
        const hex = "#" + rgb.map((c) => c.toString(16).padStart(2, "0")).join("");
        assert.ok(svg.includes(`fill="${hex}"`), `the SVG has no shape filled with ${name} (${hex})`);
      }
      const paths = svg.match(/<path /g)?.length ?? 0;
      assert.ok(paths > 400, `the SVG has only ${paths} paths (two tubes of outer and inner sets expected)`);
      // The SVG is a picture a browser can show: load it as an image.
      const size = await page.evaluate(async (text) => {
        const img = new Image();
        img.src = URL.createObjectURL(new Blob([text], { type: "image/svg+xml" }));
        await img.decode();
        return [img.naturalWidth, img.naturalHeight];
      }, svg);
      assert.deepEqual(size, [900, 600]);
      assertNoProblems(problems);
    } finally {
      await page.close();
    }
  });

  test("3-D view, control sets and the before/after comparison", { timeout: TEST_TIMEOUT }, async () => {
    for (const name of ["quadrotor-pair", "fixedwing-pair"]) {
      const { page, problems } = await loaded(name);
      try {
        await choose(page, "view", "3d");
        await screenshot(page, `3d-${name}.png`);
        const solid = await readPlot(page);
        assert.ok(solid.reddish > MIN_HUE_PIXELS && solid.bluish > MIN_HUE_PIXELS, `${name}: the 3-D view should show both aircraft (red ${solid.reddish}, blue ${solid.bluish} pixels)`);
        await page.focus("#plot");
        await page.keyboard.press("ArrowLeft");
        await page.keyboard.press("ArrowUp");
        const turned = await readPlot(page);
        assert.notEqual(turned.hash, solid.hash, `${name}: the arrow keys did not turn the 3-D camera`);

        assert.ok(await page.isDisabled('input[name=show][value="compare"]'), `${name}: before/after should be disabled before a solve`);
        const s = await afterComputation(page, problems, `${name}: solve`, SOLVE_TIMEOUT, () => page.click("#solve"));
        assertCertified(s, `${name}: solve`);
        assert.ok(!(await page.isDisabled('input[name=show][value="compare"]')), `${name}: before/after should be enabled after a solve`);

        await choose(page, "view", "controls");
        await screenshot(page, `control-sets-${name}.png`);
        // Original control sets light, synthesised ones dark, in each aircraft's colours.
        assertPlotShowsBothAircraft(await readPlot(page), `${name}: control sets`);

        await choose(page, "view", "plane");
        await page.check('input[name=show][value="compare"]');
        await screenshot(page, `before-after-${name}.png`);
        const left = await readPlot(page, { from: 0, to: 0.5 });
        const right = await readPlot(page, { from: 0.5, to: 1 });
        assertPlotShowsBothAircraft(left, `${name}: the "before" panel`);
        assertPlotShowsBothAircraft(right, `${name}: the "after" panel`, { outerMayHide: true });
        assert.notEqual(left.hash, right.hash, `${name}: before and after look the same`);
        await page.check('input[name=show][value="before"]');
        assertNotCertified({ certificate: await page.textContent("#certificate") }, `${name}: showing the tubes before synthesis`);
        await page.check('input[name=show][value="after"]');
        assertCertified({ certificate: await page.textContent("#certificate") }, `${name}: showing the tubes after synthesis`);
        assertNoProblems(problems);
      } finally {
        await page.close();
      }
    }
  });

  test("readable at 1280x800 and on a narrow screen", { timeout: TEST_TIMEOUT }, async () => {
    for (const [width, height] of [[1280, 800], [390, 844]]) {
      const { page, problems } = await loaded("quadrotor-pair");
      try {
        await page.setViewportSize({ width, height });
        await page.waitForTimeout(200);
        await screenshot(page, `viewport-${width}x${height}.png`);
        const layout = await page.evaluate(() => {
          const box = (id) => document.getElementById(id).getBoundingClientRect();
          const smallest = Math.min(...[...document.querySelectorAll("label, button, #details, #certificate, p")].map((el) => parseFloat(getComputedStyle(el).fontSize)));
          return { scrollWidth: document.documentElement.scrollWidth, innerWidth, plot: box("plot").toJSON(), certificate: box("certificate").toJSON(), solve: box("solve").toJSON(), smallest };
        });
        assert.ok(layout.scrollWidth <= width, `${width}x${height}: the page scrolls sideways (${layout.scrollWidth} px wide)`);
        assert.ok(layout.plot.right <= width && layout.plot.width > 0.6 * Math.min(width, 900), `${width}x${height}: the plot is ${layout.plot.width} px wide, from ${layout.plot.left} to ${layout.plot.right}`);
        assert.ok(layout.smallest >= 12, `${width}x${height}: text as small as ${layout.smallest} px`);
        if (width >= 1280) {
          // The main things at a glance: the plot, the certificate and Solve without scrolling.
          for (const [what, b] of [["plot", layout.plot], ["certificate", layout.certificate], ["Solve", layout.solve]]) {
            assert.ok(b.top >= 0 && b.top < height, `${width}x${height}: the ${what} starts at ${b.top} px, below the first screen`);
          }
        }
        assertNoProblems(problems);
      } finally {
        await page.close();
      }
    }
  });
});
