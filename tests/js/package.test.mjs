// The npm package as a user gets it (run by scripts/test.sh after scripts/build-package.sh):
// `npm pack`, install the tarball into a fresh project, and from plain Node ESM call the engine
// on both paper scenarios (the results must agree with the native build), use the CLI, compile
// a TypeScript consumer with `tsc --strict`, throw a coded error for every error class, and
// stay usable after a trap inside the module.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync, spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync, rmSync, cpSync } from "node:fs";
import { availableParallelism, tmpdir } from "node:os";
import { join, dirname } from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

const repo = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const nativeBin = join(repo, "target", "release", "reachguard");
const tsc = join(repo, "tools", "node_modules", ".bin", "tsc");
const scenarios = ["quadrotor-pair", "fixedwing-pair"];
let project;
let engine;

before(() => {
  project = mkdtempSync(join(tmpdir(), "reachguard-consumer-"));
  const packed = JSON.parse(
    execFileSync("npm", ["pack", "--json", "--pack-destination", project], { cwd: join(repo, "pkg") }).toString(),
  );
  writeFileSync(join(project, "package.json"), JSON.stringify({ name: "consumer", private: true, type: "module" }));
  execFileSync("npm", ["install", "--no-audit", "--no-fund", "--offline", join(project, packed[0].filename)], {
    cwd: project,
    stdio: "pipe",
  });
  cpSync(join(repo, "scenarios"), join(project, "scenarios"), { recursive: true });
});

after(() => rmSync(project, { recursive: true, force: true }));

async function load() {
  engine ??= await import(pathToFileURL(join(project, "node_modules", "reachguard", "node.mjs")).href);
  return engine;
}

function scenarioText(name) {
  return readFileSync(join(repo, "scenarios", `${name}.json`), "utf8");
}

function native(command, name) {
  return JSON.parse(execFileSync(nativeBin, [command, join(repo, "scenarios", `${name}.json`)], { maxBuffer: 1 << 30 }));
}

/** Largest |a - b| / max(|a|, |b|, 1e-300) over two number arrays, after a length check. */
function worstRelative(a, b, label) {
  assert.equal(a.length, b.length, `${label}: lengths differ`);
  let worst = 0;
  for (let i = 0; i < a.length; i++) {
    const scale = Math.max(Math.abs(a[i]), Math.abs(b[i]));
    if (scale > 0) worst = Math.max(worst, Math.abs(a[i] - b[i]) / scale);
  }
  return worst;
}

test("plain Node ESM import of the installed package: reach agrees with the native build to 1e-12", async () => {
  const { reach } = await load();
  for (const name of scenarios) {
    const wasm = reach(JSON.parse(scenarioText(name)));
    const ref = native("reach", name);
    assert.deepEqual(wasm.times, ref.times);
    let worst = 0;
    for (const [i, a] of wasm.aircraft.entries()) {
      for (const key of ["centers", "goodCurves", "external", "internal"]) {
        assert.ok(a[key] instanceof Float64Array, `${key} is a Float64Array`);
        worst = Math.max(worst, worstRelative(a[key], ref.aircraft[i][key], `${name} ${key}`));
      }
    }
    console.log(`${name}: reach, largest relative difference wasm vs native ${worst.toExponential(2)}`);
    assert.ok(worst <= 1e-12, `${name}: ${worst}`);
  }
});

/** Largest |a - b| / max |b| over two number arrays (relative to the array's scale). */
function worstScaled(a, b, label) {
  assert.equal(a.length, b.length, `${label}: lengths differ`);
  const scale = Math.max(...Array.from(b, Math.abs), 1e-300);
  let worst = 0;
  for (let i = 0; i < a.length; i++) worst = Math.max(worst, Math.abs(a[i] - b[i]) / scale);
  return worst;
}

// The tubes are the same bit for bit (above), and so is the synthesis: Clarabel's exponential
// cones take logarithms, and natively the C library's `log` is routed to libm's (libm-shim), the
// one wasm32's std uses. Every decision must agree, and every number within 1e-12 (relative to
// its scale); here that is 0.
test("solve on both paper scenarios certifies and agrees with the native build", async () => {
  const { solve } = await load();
  for (const name of scenarios) {
    const wasm = solve(scenarioText(name));
    const ref = native("solve", name);
    assert.equal(wasm.certified, true, `${name} certified`);
    assert.equal(wasm.outcome, ref.outcome);
    assert.deepEqual(
      wasm.attempts.map((a) => [a.k, a.rounds, a.constraints, a.partOne.status, a.partTwo.status, a.certified]),
      ref.attempts.map((a) => [a.k, a.rounds, a.constraints, a.partOne.status, a.partTwo.status, a.certified]),
    );
    assert.ok(wasm.finalCertificate.pairs[0].sampleMargins instanceof Float64Array);
    let worst = 0;
    for (const [i, set] of wasm.controlSets.entries()) {
      assert.equal(set.name, ref.controlSets[i].name);
      const theirs = ref.controlSets[i].synthesised;
      worst = Math.max(worst, worstScaled(set.synthesised.center, theirs.center, "centre"));
      worst = Math.max(worst, worstScaled(set.synthesised.shape.flat(), theirs.shape.flat(), "shape"));
      worst = Math.max(worst, Math.abs(set.logVolumeRatio - ref.controlSets[i].logVolumeRatio));
    }
    const margins = worstScaled(
      wasm.finalCertificate.pairs[0].sampleMargins,
      ref.finalCertificate.pairs[0].sampleMargins,
      "margins",
    );
    console.log(`${name}: solve, control sets within ${worst.toExponential(2)}, margins within ${margins.toExponential(2)} of native`);
    assert.ok(worst <= 1e-12 && margins <= 1e-12, `${name}: control sets within ${worst}, margins within ${margins}`);
  }
});

test("the CLI prints JSON, exits 2 with a JSON error on a bad file and 4 on a missing one", () => {
  const cli = join(project, "node_modules", ".bin", "reachguard");
  const ok = spawnSync(cli, ["validate", join(project, "scenarios", "fixedwing-pair.json")]);
  assert.equal(ok.status, 0, ok.stderr.toString());
  assert.deepEqual(JSON.parse(ok.stdout), { valid: true });
  const reached = spawnSync(cli, ["reach", join(project, "scenarios", "fixedwing-pair.json")], { maxBuffer: 1 << 30 });
  assert.equal(reached.status, 0);
  assert.ok(Array.isArray(JSON.parse(reached.stdout).aircraft[0].external));
  writeFileSync(join(project, "bad.json"), '{"horizon": 5, "samples": ');
  const bad = spawnSync(cli, ["solve", join(project, "bad.json")]);
  assert.equal(bad.status, 2);
  const err = JSON.parse(bad.stderr);
  assert.equal(err.code, "malformed_json");
  assert.equal(typeof err.message, "string");
  const missing = spawnSync(cli, ["reach", join(project, "no-such-file.json")]);
  assert.equal(missing.status, 4);
  assert.equal(JSON.parse(missing.stderr).code, "io");
});

test("a TypeScript consumer compiles against the shipped types with tsc --strict", () => {
  writeFileSync(
    join(project, "consumer.ts"),
    `import { reach, solve, validate, version, project, type Scenario, type ReachResult, type SolveResult,
         type EngineError, type AircraftDrawing } from "reachguard";
import { threads, certify } from "reachguard/threads";
const scenario: Scenario = {
  horizon: 5, samples: 50, separation: 1,
  aircraft: [{ name: "A", model: { kind: "quadrotor" }, initialSet: { shape: { diagonal: [1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-6, 1e-6, 1e-6, 1e-6] } },
               controlSet: { shape: { diagonal: [0.01, 1e-8, 1e-8] } } }],
};
const r: ReachResult = reach(scenario);
const first: Float64Array = r.aircraft[0].external;
const s: SolveResult = solve(JSON.stringify(scenario), { tubes: true });
const certified: boolean = s.certified;
const drawn: AircraftDrawing[] = project(r.aircraft, { axes: [0, 1], points: 32 });
const outline: Float64Array = drawn[0].outer;
const status: string = s.attempts[0]?.partOne.status ?? "none";
try { validate("{"); } catch (e) { const err = e as EngineError; const code: string = err.code; console.log(code, err.path); }
const threadCount: number = threads;
console.log(version(), first.length, certified, status, outline.length, threadCount, certify(scenario).certified);
`,
  );
  writeFileSync(
    join(project, "tsconfig.json"),
    JSON.stringify({
      compilerOptions: { strict: true, noEmit: true, module: "nodenext", moduleResolution: "nodenext", target: "es2022", lib: ["es2022", "dom"], types: [] },
      files: ["consumer.ts"],
    }),
  );
  const out = spawnSync(tsc, ["-p", project]);
  assert.equal(out.status, 0, out.stdout.toString() + out.stderr.toString());
});

/** A scenario edited by `edit`, as an object. */
function edited(edit) {
  const s = JSON.parse(scenarioText("quadrotor-pair"));
  edit(s);
  return s;
}

test("bad input throws an Error with code, message and path, for every error class", async () => {
  const { reach, validate } = await load();
  const cases = [
    ["malformed_json", "", '{"horizon": 5,'],
    ["invalid_field", "aircraft[0].model.kind", edited((s) => (s.aircraft[0].model.kind = "helicopter"))],
    ["invalid_field", "horizon", edited((s) => (s.horizon = "five"))],
    ["invalid_field", "aircraft[0]", edited((s) => (s.aircraft[0].colour = "red"))],
    ["dimension_mismatch", "aircraft[0].initialSet.center", edited((s) => (s.aircraft[0].initialSet.center = [0, 0]))],
    ["not_symmetric", "aircraft[1].controlSet.shape", edited((s) => (s.aircraft[1].controlSet.shape = [[0.01, 1e-3, 0], [0, 1e-8, 0], [0, 0, 1e-8]]))],
    ["not_positive_semidefinite", "aircraft[1].controlSet.shape", edited((s) => (s.aircraft[1].controlSet.shape = { diagonal: [0.01, -1e-8, 1e-8] }))],
    ["non_finite", "separation", edited((s) => (s.separation = NaN))],
    ["non_finite", "aircraft[0].initialSet.center", edited((s) => (s.aircraft[0].initialSet.center[3] = Infinity))],
    ["out_of_range", "horizon", edited((s) => (s.horizon = -5))],
    ["limit_exceeded", "samples", edited((s) => (s.samples = 10_000_000))],
    ["numerical", "aircraft[0].model.airspeed", edited((s) => {
      s.aircraft[0].model = { kind: "fixedWing", airspeed: 3, heading: 1, start: [0, 0] };
      s.aircraft[0].initialSet = { shape: { diagonal: [1, 1, 1, 1, 1, 1] } };
      s.aircraft[0].controlSet = { shape: { diagonal: [1e-4, 1e-4] } };
    })],
  ];
  for (const [code, path, input] of cases) {
    for (const call of [reach, validate]) {
      assert.throws(
        () => call(input),
        (e) => {
          assert.ok(e instanceof Error, "an Error");
          assert.equal(e.code, code, `${call.name}: ${e.message}`);
          assert.ok(e.path.startsWith(path), `${code}: path ${e.path} vs ${path}`);
          assert.ok(e.message.length > 0);
          return true;
        },
      );
    }
  }
  assert.throws(() => reach(42), (e) => e.code === "malformed_json");
});

test("project turns tubes into drawable 2-D outlines and 3-D shapes", async () => {
  const { reach, solve, project } = await load();
  const r = reach(scenarioText("quadrotor-pair"));
  const flat = project(r.aircraft, { axes: [0, 1], points: 48, stride: 20 });
  assert.equal(flat.length, 2);
  assert.deepEqual(flat[0].samples, [0, 20, 40, 60, 80, 100, 120, 140, 160, 180, 200]);
  assert.ok(flat[0].outer instanceof Float64Array);
  assert.equal(flat[0].outer.length, 11 * 48 * 2);
  assert.equal(flat[0].centers[0], 1.6);
  const solid = project(r.aircraft, { axes: [0, 1, 2], stride: 100 });
  assert.equal(solid[1].outer.length, 3 * 9);
  const s = solve(scenarioText("fixedwing-pair"), { tubes: true });
  const after = project(s.tubes.final, { axes: [0, 1] });
  assert.equal(after[0].samples.length, s.tubes.times.length);
  assert.throws(() => project(r.aircraft, { axes: [0, 0] }), (e) => e.code === "out_of_range" && e.path === "axes");
  assert.throws(() => project(r.aircraft, { axes: [0, 1], colour: "red" }), (e) => e.code === "invalid_field");
  assert.throws(() => project([{ name: "x", stateDim: 2, directionCount: 1, centers: [0, 0], external: [1], internal: [1] }], { axes: [0, 1] }),
    (e) => e.code === "dimension_mismatch" && e.path === "[0].external");
});

test("reach and solve draw in the module: the same drawings as project, without the shapes", async () => {
  const { reach, solve, project } = await load();
  const text = scenarioText("quadrotor-pair");
  const full = reach(text);
  const lean = reach(text, { tubes: false, certificate: true, draw: [{ axes: "positionPlane", points: 40, stride: 10 }, { axes: "position", stride: 50 }] });
  assert.equal(lean.aircraft[0].external.length, 0, "tubes: false leaves the shapes out");
  assert.equal(lean.aircraft[0].centers.length, full.aircraft[0].centers.length, "the centres stay");
  assert.equal(lean.certificate.certified, false);
  const viaProject = project(full.aircraft, { axes: [0, 1], points: 40, stride: 10 });
  assert.equal(lean.drawings.length, 2);
  for (const [i, d] of lean.drawings[0].entries()) {
    assert.deepEqual(d.samples, viaProject[i].samples);
    assert.deepEqual(Array.from(d.outer), Array.from(viaProject[i].outer), "the same outlines as project's");
    assert.deepEqual(Array.from(d.inner), Array.from(viaProject[i].inner));
  }
  assert.equal(lean.drawings[1][0].outer.length, 5 * 9, "position: three axes, 3x3 shapes at samples 0, 50, ..., 200");
  const fixed = solve(scenarioText("fixedwing-pair"), { draw: [{ axes: "position", points: 16, stride: 30 }] });
  assert.equal(fixed.tubes, undefined, "draw alone brings no tubes");
  assert.equal(fixed.drawings.initial[0][0].outer.length, 11 * 16 * 2, "fixed-wing: two position axes, outlines");
  assert.equal(fixed.drawings.final[0][1].samples.length, 11);
  assert.throws(() => reach(text, { draw: [{ axes: "altitude" }] }), (e) => e.code === "invalid_field" && e.path === "draw[0].axes");
  assert.throws(() => reach(text, { draw: [{ axes: [0, 1] }], colour: "red" }), (e) => e.code === "invalid_field");
  assert.throws(() => project(full.aircraft, { axes: "position" }), (e) => e.code === "invalid_field" && e.path === "axes");
});

test("certify gives reach's certificate from outer tubes alone, and the same errors", async () => {
  const { reach, certify } = await load();
  for (const name of ["quadrotor-pair", "fixedwing-pair"]) {
    const text = scenarioText(name);
    const fromReach = reach(text, { tubes: false, certificate: true }).certificate;
    const alone = certify(text);
    assert.equal(alone.certified, fromReach.certified, name);
    assert.equal(alone.pairs.length, fromReach.pairs.length);
    for (const [i, pair] of alone.pairs.entries()) {
      const other = fromReach.pairs[i];
      assert.ok(pair.sampleMargins instanceof Float64Array, "margins cross as typed arrays");
      for (const key of ["sampleMargins", "intervalMargins", "directions"]) {
        assert.deepEqual(Array.from(pair[key]), Array.from(other[key]), `${name}: ${key}, bit for bit`);
      }
      assert.equal(pair.minMargin, other.minMargin);
    }
  }
  const moved = JSON.parse(scenarioText("fixedwing-pair"));
  moved.separation = -1;
  assert.throws(() => certify(JSON.stringify(moved)), (e) => e.code === "out_of_range" && e.path === "separation");
  assert.throws(() => certify("{"), (e) => e.code === "malformed_json");
});

test("after a trap inside the module, the next call still works", async () => {
  const { reach, __trapForTests } = await load();
  const before = reach(scenarioText("fixedwing-pair"));
  for (let i = 0; i < 20; i++) {
    assert.throws(() => __trapForTests(), WebAssembly.RuntimeError);
  }
  const afterwards = reach(scenarioText("fixedwing-pair"));
  assert.equal(worstRelative(afterwards.aircraft[0].external, before.aircraft[0].external, "after trap"), 0);
});

/** Runs `source` as an ES module in the consumer project (bare specifiers resolve there). */
function inConsumer(source, env = {}) {
  const out = spawnSync("node", ["--input-type=module", "-e", source], {
    cwd: project,
    env: { ...process.env, ...env },
    maxBuffer: 1 << 30,
    timeout: 120_000,
  });
  assert.equal(out.status, 0, out.stdout.toString() + out.stderr.toString());
  return JSON.parse(out.stdout.toString());
}

// The threaded build is the same crate compiled with wasm atomics: its work is split over the
// pool as natively over the cores, and every result is the same bits as the plain build's.
test("reachguard/threads starts a pool and gives the plain build's results bit for bit", () => {
  const source = `
    import { readFileSync } from "node:fs";
    import * as plain from "reachguard";
    import * as threaded from "reachguard/threads";
    const same = (a, b) => a.length === b.length && a.every((v, i) => Object.is(v, b[i]));
    const out = { threads: threaded.threads, cases: [] };
    for (const name of ${JSON.stringify(scenarios)}) {
      const s = readFileSync("scenarios/" + name + ".json", "utf8");
      const [p, t] = [plain.reach(s), threaded.reach(s)];
      const shapes = p.aircraft.every((a, i) => ["centers", "goodCurves", "external", "internal"]
        .every((k) => a[k].length > 0 && same(a[k], t.aircraft[i][k])));
      const solved = JSON.stringify(plain.solve(s)) === JSON.stringify(threaded.solve(s));
      const certified = JSON.stringify(plain.certify(s)) === JSON.stringify(threaded.certify(s));
      let error = null;
      try { threaded.solve(s.replace('"separation"', '"separation_typo"')); } catch (e) { error = e.code; }
      out.cases.push({ name, shapes, solved, certified, error });
    }
    console.log(JSON.stringify(out));`;
  const cores = availableParallelism();
  const pooled = inConsumer(source);
  assert.equal(pooled.threads, cores, "a worker per core");
  const single = inConsumer(source, { REACHGUARD_THREADS: "1" });
  assert.equal(single.threads, 1, "REACHGUARD_THREADS caps the workers");
  for (const run of [pooled, single]) {
    for (const c of run.cases) {
      assert.deepEqual(c, { name: c.name, shapes: true, solved: true, certified: true, error: c.error }, `${run.threads} threads`);
      assert.ok(typeof c.error === "string" && c.error.length > 0, `${c.name}: a structured error`);
    }
  }
});

// A trap on a pool thread (an engine bug) would leave work unfinished for ever: the call that
// waited for it, and every call after it, must end with the structured error `internal`
// instead. Two threads whatever the cores, so that the work goes to the pool.
test("reachguard/threads: after a trap on a pool thread, calls end with an error, not a wait", () => {
  const out = inConsumer(`
    import { readFileSync } from "node:fs";
    import { reach, solve, certify, validate, __trapOnPoolForTests } from "reachguard/threads";
    const s = readFileSync("scenarios/quadrotor-pair.json", "utf8");
    const before = solve(s).certified;
    const codes = [__trapOnPoolForTests, () => solve(s), () => reach(s), () => certify(s)].map((call) => {
      try { call(); return "returned"; } catch (e) { return e.code ?? e.constructor.name; }
    });
    console.log(JSON.stringify({ before, codes, valid: validate(s).valid }));`, { REACHGUARD_THREADS: "2" });
  assert.deepEqual(out, { before: true, codes: ["internal", "internal", "internal", "internal"], valid: true });
});

// Also a trap while the caller takes an array from a pool job (as a failed JS allocation would
// end it): the job must not wait for that caller for ever, or two such calls would leave the
// two threads stuck and the next call waiting.
test("reachguard/threads: after a trap inside the module, the pool still works", () => {
  const out = inConsumer(`
    import { readFileSync } from "node:fs";
    import { reach, solve, __trapForTests, __trapWhileTakingForTests } from "reachguard/threads";
    const s = readFileSync("scenarios/quadrotor-pair.json", "utf8");
    const before = reach(s).aircraft[0].external;
    const trapsOf = (call, times) => {
      let traps = 0;
      for (let i = 0; i < times; i++) { try { call(); } catch (e) { traps += e instanceof WebAssembly.RuntimeError; } }
      return traps;
    };
    const traps = [trapsOf(__trapForTests, 20), trapsOf(__trapWhileTakingForTests, 3)];
    const after = reach(s).aircraft[0].external;
    console.log(JSON.stringify({ traps, same: after.every((v, i) => Object.is(v, before[i])), certified: solve(s).certified }));`,
    { REACHGUARD_THREADS: "2" });
  assert.deepEqual(out, { traps: [20, 3], same: true, certified: true });
});
