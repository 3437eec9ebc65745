// The page: loads a scenario, asks the worker for tubes (reach) or a synthesis (solve), and
// draws the projected tubes. No engine logic here: geometry comes from the package's project().
const COLOURS = [
  { outer: "#f4a6a6", inner: "#d62728", line: "#7f1010" },
  { outer: "#9ecae1", inner: "#1f77b4", line: "#0b3c66" },
];
const $ = (id) => document.getElementById(id);
const worker = new Worker(new URL("./worker.js", import.meta.url), { type: "module" });
let requestId = 0;
let last = null; // the last reply drawn
const api = { computations: 0, timings: [] };
window.__reachguard = api;

function request(kind) {
  const id = ++requestId;
  document.body.dataset.state = "computing";
  performance.mark(`edit-${id}`);
  worker.postMessage({ id, kind, scenario: $("scenario-json").value });
  return id;
}

worker.onmessage = ({ data }) => {
  if (data.id !== requestId) return; // a newer edit is on its way
  api.computations += 1;
  if (!data.ok) {
    const { code, message, path } = data.error;
    $("error").textContent = `${code}: ${message}${path ? ` (at ${path})` : ""}`;
    document.body.dataset.state = "error";
    return;
  }
  $("error").textContent = "";
  last = data.reply;
  const slider = $("time");
  const max = String(last.drawings[0].samples.length - 1);
  // A new grid or a solve shows the whole tube; an edit keeps the chosen time.
  if (slider.max !== max || last.kind === "solve") {
    slider.max = max;
    slider.value = max;
  }
  draw();
  report();
  performance.mark(`drawn-${data.id}`);
  const m = performance.measure(`edit-to-redraw-${data.id}`, `edit-${data.id}`, `drawn-${data.id}`);
  api.timings.push({ kind: last.kind, totalMs: m.duration, computeMs: last.computeMs });
  document.body.dataset.state = "ready";
};

/** World bounds of everything drawn, padded, with equal scales on both axes. */
function frame(canvas) {
  let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
  for (const d of last.drawings) {
    for (let i = 0; i < d.outer.length; i += 2) {
      x0 = Math.min(x0, d.outer[i]); x1 = Math.max(x1, d.outer[i]);
      y0 = Math.min(y0, d.outer[i + 1]); y1 = Math.max(y1, d.outer[i + 1]);
    }
  }
  const pad = 0.05 * Math.max(x1 - x0, y1 - y0, 1e-9);
  [x0, x1, y0, y1] = [x0 - pad, x1 + pad, y0 - pad, y1 + pad];
  const scale = Math.min(canvas.width / (x1 - x0), canvas.height / (y1 - y0));
  const ox = (canvas.width - scale * (x1 - x0)) / 2, oy = (canvas.height - scale * (y1 - y0)) / 2;
  return { map: (x, y) => [ox + scale * (x - x0), canvas.height - (oy + scale * (y - y0))], scale };
}

/** Boundary of E(c, M) for a 2x2 column-major M. */
function ellipsePath(ctx, map, cx, cy, m) {
  const [a, b, d] = [m[0], 0.5 * (m[1] + m[2]), m[3]];
  const mean = (a + d) / 2, diff = Math.hypot((a - d) / 2, b);
  const l1 = Math.max(mean + diff, 0), l2 = Math.max(mean - diff, 0);
  const theta = 0.5 * Math.atan2(2 * b, a - d);
  ctx.beginPath();
  for (let i = 0; i <= 48; i++) {
    const t = (2 * Math.PI * i) / 48;
    const u = Math.sqrt(l1) * Math.cos(t), v = Math.sqrt(l2) * Math.sin(t);
    const [px, py] = map(cx + u * Math.cos(theta) - v * Math.sin(theta), cy + u * Math.sin(theta) + v * Math.cos(theta));
    i === 0 ? ctx.moveTo(px, py) : ctx.lineTo(px, py);
  }
  ctx.closePath();
}

function draw() {
  const canvas = $("plot");
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!last) return;
  const { map } = frame(canvas);
  const upto = Number($("time").value);
  const points = 72;
  // Both outer tubes first, then the nominal paths, then both inner tubes on top, so that no
  // aircraft's outer set hides the other's inner set. Inner sets get an outline as well: on the
  // fixed-wing scenario they are a few pixels wide at this scale.
  last.drawings.forEach((d, i) => {
    ctx.fillStyle = COLOURS[i % COLOURS.length].outer;
    for (let s = 0; s <= upto; s++) {
      ctx.beginPath();
      for (let p = 0; p < points; p++) {
        const [px, py] = map(d.outer[(s * points + p) * 2], d.outer[(s * points + p) * 2 + 1]);
        p === 0 ? ctx.moveTo(px, py) : ctx.lineTo(px, py);
      }
      ctx.closePath();
      ctx.fill();
    }
  });
  last.drawings.forEach((d, i) => {
    ctx.beginPath();
    for (let s = 0; s < d.samples.length; s++) {
      const [px, py] = map(d.centers[2 * s], d.centers[2 * s + 1]);
      s === 0 ? ctx.moveTo(px, py) : ctx.lineTo(px, py);
    }
    ctx.strokeStyle = COLOURS[i % COLOURS.length].line;
    ctx.lineWidth = 1;
    ctx.stroke();
  });
  last.drawings.forEach((d, i) => {
    const colour = COLOURS[i % COLOURS.length];
    ctx.fillStyle = colour.inner;
    ctx.strokeStyle = colour.inner;
    ctx.lineWidth = 2;
    for (let s = 0; s <= upto; s++) {
      ellipsePath(ctx, map, d.centers[2 * s], d.centers[2 * s + 1], d.inner.subarray(4 * s, 4 * s + 4));
      ctx.fill();
      ctx.stroke();
    }
  });
  const closest = last.closest?.[0]?.sample ?? last.solved?.encounter?.sample;
  if (closest !== undefined && last.drawings[0].samples.includes(closest)) {
    const s = last.drawings[0].samples.indexOf(closest);
    const d = last.drawings[0];
    const [cx, cy] = map(d.centers[2 * s], d.centers[2 * s + 1]);
    const [ex] = map(d.centers[2 * s] + last.separation, d.centers[2 * s + 1]);
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    ctx.arc(cx, cy, Math.abs(ex - cx), 0, 2 * Math.PI);
    ctx.strokeStyle = "#444";
    ctx.stroke();
    ctx.setLineDash([]);
  }
  $("time-label").textContent = `t = ${last.times[last.drawings[0].samples[upto]].toFixed(2)} s`;
}

function report() {
  const c = last.certificate;
  const pair = c?.pairs?.[0];
  const box = $("certificate");
  box.textContent = c?.certified ? "certified" : "not certified";
  box.className = c?.certified ? "yes" : "no";
  const lines = [];
  if (pair) {
    lines.push(`least margin ${pair.minMargin.toFixed(3)} m at t = ${pair.minMarginTime.toFixed(2)} s (${pair.minMarginAt})`);
    lines.push(`${pair.failedSamples} samples and ${pair.failedIntervals} intervals fail`);
  }
  const s = last.solved;
  if (s) {
    lines.push(`outcome: ${s.outcome.replaceAll("_", " ")}; k = ${s.k.toPrecision(3)}; method ${s.method}`);
    for (const a of s.attempts) {
      lines.push(`k = ${a.k.toPrecision(3)}: part I ${a.partOne.status}, part II ${a.partTwo.status}${a.certified === null ? "" : a.certified ? ", certified" : ", not certified"}`);
    }
    for (const set of s.controlSets) lines.push(`${set.name}: control set volume x ${Math.exp(set.logVolumeRatio).toPrecision(3)}`);
    if (s.outcome === "part_two_failed") lines.push("The other aircraft cannot keep the separation inside its control set, even after the yielding one gave way (every k tried).");
    if (s.outcome === "part_one_failed") lines.push("The yielding aircraft cannot keep away from the other's nominal path inside its control set.");
  } else {
    lines.push("Tubes of the original control sets. Press Solve to synthesise smaller ones.");
  }
  lines.push(`computed in ${last.computeMs.toFixed(0)} ms`);
  $("details").textContent = lines.join("\n");
}

async function load(name) {
  const text = await (await fetch(new URL(`../scenarios/${name}.json`, import.meta.url))).text();
  $("scenario-json").value = text;
  $("separation").value = String(JSON.parse(text).separation);
  $("scenario-select").value = name;
  request("reach");
}

let timer = null;
$("scenario-json").addEventListener("input", () => {
  clearTimeout(timer);
  timer = setTimeout(() => request("reach"), 150);
});
$("separation").addEventListener("change", () => {
  try {
    const s = JSON.parse($("scenario-json").value);
    s.separation = Number($("separation").value);
    $("scenario-json").value = JSON.stringify(s, null, 2);
  } catch {
    // The JSON is being edited; the engine reports the problem.
  }
  request("reach");
});
$("scenario-select").addEventListener("change", () => {
  const url = new URL(location.href);
  url.searchParams.set("scenario", $("scenario-select").value);
  history.replaceState(null, "", url);
  load($("scenario-select").value);
});
$("solve").addEventListener("click", () => request("solve"));
$("time").addEventListener("input", draw);
let playing = null;
$("play").addEventListener("click", () => {
  if (playing) { clearInterval(playing); playing = null; $("play").textContent = "Play"; return; }
  $("play").textContent = "Pause";
  $("time").value = "0";
  playing = setInterval(() => {
    const t = $("time");
    if (Number(t.value) >= Number(t.max)) { clearInterval(playing); playing = null; $("play").textContent = "Play"; return; }
    t.value = String(Number(t.value) + 1);
    draw();
  }, 40);
});

load(new URLSearchParams(location.search).get("scenario") ?? "quadrotor-pair");
