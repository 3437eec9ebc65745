// Browser tests of the page in www/: Debian's headless Chromium (driven by playwright-core from
// tools/) loads the page from scripts/serve.mjs, like a person would, and checks what it shows.
// Run: `node --test tests/browser/` after `bash scripts/install-tools.sh` (chromium,
// playwright-core) and `bash scripts/build-package.sh` (pkg/). Screenshots of each state land in
// test-artifacts/browser/.
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import {
  SCENARIOS, SOLVE_TIMEOUT, EDIT_TIMEOUT, TEST_TIMEOUT, setUp, shutDown, openPage, waitLoaded, afterComputation,
  assertReady, assertNoProblems, readPlot, assertBothAircraftDrawn, assertPlotShowsBothAircraft, screenshot,
  assertNotCertified, assertCertified, scenarioText, engineThreads, startServer, stopServer,
} from "./harness.mjs";

describe("the page in www/, in headless Chromium", { timeout: 30 * 60_000 }, () => {
  before(setUp);
  after(shutDown);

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
        // scripts/serve.mjs isolates the page, so its worker runs the threaded build.
        const engine = await engineThreads(page);
        assert.deepEqual(engine, { isolated: true, cores: engine.cores, threads: engine.cores }, "the threaded build on every core");
      });

      test("the plot shows outer and inner sets of both aircraft", { timeout: TEST_TIMEOUT }, async () => {
        await assertBothAircraftDrawn(page, `plot of ${name} after load`);
      });

      test("solve synthesises certified tubes and draws them", { timeout: TEST_TIMEOUT }, async () => {
        const status = await afterComputation(page, problems, `solve of ${name}`, SOLVE_TIMEOUT, () => page.click("#solve"));
        await screenshot(page, short === "quadrotor" ? "solved.png" : `solved-${short}.png`);
        assert.equal(status.state, "ready", `solve of ${name}: state is ${JSON.stringify(status.state)}, #error says ${JSON.stringify(status.error)}`);
        assertCertified(status, `solve of ${name}`);
        await assertBothAircraftDrawn(page, `plot of ${name} after solve`, { outerMayHide: true });
        assertNoProblems(problems);
      });
    });
  }

  test("without cross-origin isolation the page runs the plain build and shows the same plot", { timeout: TEST_TIMEOUT }, async () => {
    const { child, url } = await startServer(["--no-isolation"]);
    const plain = await openPage(null, { url: `${url}?scenario=quadrotor-pair` });
    const threaded = await openPage("quadrotor-pair");
    try {
      for (const { page, problems } of [plain, threaded]) await waitLoaded(page, problems);
      await assertReady(plain.page, "loading quadrotor-pair without isolation");
      assertNoProblems(plain.problems);
      const engine = await engineThreads(plain.page);
      assert.deepEqual(engine, { isolated: false, cores: engine.cores, threads: 1 });
      const [a, b] = [await readPlot(plain.page), await readPlot(threaded.page)];
      assert.equal(a.hash, b.hash, `the two builds drew different plots (pixel counts ${JSON.stringify(a.counts)} and ${JSON.stringify(b.counts)})`);
    } finally {
      await plain.page.close().catch(() => {});
      await threaded.page.close().catch(() => {});
      await stopServer(child);
    }
  });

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
