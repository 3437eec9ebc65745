// The package calls the Node benchmarks time or count, by name (bench/wasm-call-loop.mjs,
// bench/ab.mjs): `reach` is `tubes: false` (computed and summarised, no shapes into JS),
// `reach-arrays` the default with every shape as a Float64Array, `page` what the page's worker
// asks for on an edit (www/worker.js: `tubes: false` with the position-plane drawing of 72
// points), `certify` the `tubes: false` reach with its certificate.

/** Each named call of `engine` (a loaded package) on `scenario` (JSON text). */
export function packageCalls(engine, scenario) {
  return {
    solve: () => engine.solve(scenario),
    reach: () => engine.reach(scenario, { tubes: false }),
    "reach-arrays": () => engine.reach(scenario),
    page: () => engine.reach(scenario, { tubes: false, draw: [{ axes: "positionPlane", points: 72 }] }),
    certify: () => engine.reach(scenario, { tubes: false, certificate: true }),
  };
}
