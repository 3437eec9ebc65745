// Drawing of the page's views on a 2-D context: a canvas's, or the SVG recorder of svg.js for the
// download. Only geometry that comes from the engine's project() is drawn; what is computed here
// is screen mapping (an orthographic camera for 3-D, ellipse outlines from shape matrices).
export const COLOURS = [
  { outer: "#f4a6a6", inner: "#d62728", line: "#7f1010" },
  { outer: "#9ecae1", inner: "#1f77b4", line: "#0b3c66" },
];
const ELLIPSE_POINTS = 48;
const HANDLE_RADIUS = 7; // px, the draggable start points
const TITLE_HEIGHT = 22; // px above each panel
const PLANE_MAX_STRETCH = 25; // most the plane view stretches a flat scene's short axis
const MAX_LOOPS = 30; // planar sets per aircraft in the 3-D view of two position axes

const colourOf = (i) => COLOURS[i % COLOURS.length];

/** Eigen-decomposition of a symmetric 2x2 matrix `[a b; b d]`: semi-axis lengths and angle. */
function ellipseAxes(a, b, d) {
  const mean = (a + d) / 2, diff = Math.hypot((a - d) / 2, b);
  return { r1: Math.sqrt(Math.max(mean + diff, 0)), r2: Math.sqrt(Math.max(mean - diff, 0)), theta: 0.5 * Math.atan2(2 * b, a - d) };
}

/** Boundary points of `E(c, M)` for a 2x2 column-major `M`, in the plane of `c`. */
export function ellipsePoints(cx, cy, m, count = ELLIPSE_POINTS) {
  const { r1, r2, theta } = ellipseAxes(m[0], 0.5 * (m[1] + m[2]), m[3]);
  const out = [];
  for (let i = 0; i < count; i++) {
    const t = (2 * Math.PI * i) / count;
    const u = r1 * Math.cos(t), v = r2 * Math.sin(t);
    out.push([cx + u * Math.cos(theta) - v * Math.sin(theta), cy + u * Math.sin(theta) + v * Math.cos(theta)]);
  }
  return out;
}

function polygon(ctx, points) {
  ctx.beginPath();
  points.forEach(([x, y], i) => (i === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y)));
  ctx.closePath();
}

/**
 * A map from world `(x, y)` into `rect`, fitted to `bounds` `[x0, x1, y0, y1]` (padded), and its
 * inverse. The scales are equal unless `maxStretch > 1`: then the short side of a long, flat
 * scene (the fixed-wing tubes are 300 m long and a few metres high) is stretched up to that
 * factor, and `stretch` says by how much, for the axis label.
 */
export function fitFrame(fitted, rect, maxStretch = 1) {
  let [x0, x1, y0, y1] = fitted;
  const pad = 0.05 * Math.max(x1 - x0, y1 - y0, 1e-9);
  [x0, x1, y0, y1] = [x0 - pad, x1 + pad, y0 - pad, y1 + pad];
  const fitX = rect.w / (x1 - x0), fitY = rect.h / (y1 - y0);
  const equal = Math.min(fitX, fitY);
  const sx = Math.min(fitX, equal * maxStretch), sy = Math.min(fitY, equal * maxStretch);
  const ox = rect.x + (rect.w - sx * (x1 - x0)) / 2;
  const base = rect.y + rect.h - (rect.h - sy * (y1 - y0)) / 2; // the screen row of y0
  return {
    rect, sx, sy, fitted, bounds: [x0, x1, y0, y1], stretch: Math.max(sx, sy) / Math.min(sx, sy),
    map: (x, y) => [ox + sx * (x - x0), base - sy * (y - y0)],
    unmap: (px, py) => [x0 + (px - ox) / sx, y0 + (base - py) / sy],
  };
}

/** World bounds of the plane outlines of every drawing of `sides`. */
export function planeBounds(sides) {
  let b = [Infinity, -Infinity, Infinity, -Infinity];
  for (const side of sides) {
    for (const d of side.plane) {
      for (let i = 0; i < d.outer.length; i += 2) {
        b = [Math.min(b[0], d.outer[i]), Math.max(b[1], d.outer[i]), Math.min(b[2], d.outer[i + 1]), Math.max(b[3], d.outer[i + 1])];
      }
    }
  }
  return b;
}

/** The panels of a view: one, or two side by side for the before/after comparison. */
export function panelRects(width, height, count) {
  const w = width / count;
  return Array.from({ length: count }, (_, i) => ({ x: i * w + 4, y: TITLE_HEIGHT, w: w - 8, h: height - TITLE_HEIGHT - 4 }));
}

function title(ctx, rect, text) {
  ctx.fillStyle = "#222";
  ctx.font = "14px system-ui, sans-serif";
  ctx.textAlign = "left";
  ctx.fillText(text, rect.x + 2, rect.y - 7);
}

function clear(ctx, width, height) {
  ctx.globalAlpha = 1;
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, width, height);
}

/**
 * The plane view: for every aircraft, the outer outlines and inner ellipses of samples `0..=upto`,
 * the nominal paths, the separation around the first aircraft at the closest time, and the start
 * points (draggable). Draws both outer tubes first, so no outer set hides an inner one.
 */
function drawPlanePanel(ctx, frame, side, scene) {
  const { map } = frame;
  const { upto, closest, separation, starts, selected } = scene;
  const points = side.plane[0].outer.length / (2 * side.plane[0].samples.length);
  side.plane.forEach((d, i) => {
    ctx.fillStyle = colourOf(i).outer;
    for (let s = 0; s <= upto && s < d.samples.length; s++) {
      const loop = [];
      for (let p = 0; p < points; p++) loop.push(map(d.outer[(s * points + p) * 2], d.outer[(s * points + p) * 2 + 1]));
      polygon(ctx, loop);
      ctx.fill();
    }
  });
  side.plane.forEach((d, i) => {
    const path = d.samples.map((_, s) => map(d.centers[2 * s], d.centers[2 * s + 1]));
    ctx.beginPath();
    path.forEach(([x, y], s) => (s === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y)));
    ctx.strokeStyle = colourOf(i).line;
    ctx.lineWidth = 1;
    ctx.stroke();
  });
  // Inner sets get an outline as well: on the fixed-wing scenario they are a few pixels wide.
  side.plane.forEach((d, i) => {
    ctx.fillStyle = colourOf(i).inner;
    ctx.strokeStyle = colourOf(i).inner;
    ctx.lineWidth = 2;
    for (let s = 0; s <= upto && s < d.samples.length; s++) {
      polygon(ctx, ellipsePoints(d.centers[2 * s], d.centers[2 * s + 1], d.inner.subarray(4 * s, 4 * s + 4)).map(([x, y]) => map(x, y)));
      ctx.fill();
      ctx.stroke();
    }
  });
  const d0 = side.plane[0];
  const s = d0.samples.indexOf(closest);
  if (s >= 0) {
    const circle = ellipsePoints(d0.centers[2 * s], d0.centers[2 * s + 1], [separation ** 2, 0, 0, separation ** 2], 96);
    ctx.setLineDash([6, 4]);
    polygon(ctx, circle.map(([x, y]) => map(x, y)));
    ctx.strokeStyle = "#444";
    ctx.lineWidth = 1;
    ctx.stroke();
    ctx.setLineDash([]);
  }
  starts?.forEach(([x, y], i) => {
    const [px, py] = map(x, y);
    ctx.beginPath();
    ctx.arc(px, py, HANDLE_RADIUS, 0, 2 * Math.PI);
    ctx.fillStyle = "#ffffff";
    ctx.fill();
    ctx.strokeStyle = colourOf(i).line;
    ctx.lineWidth = i === selected ? 3 : 1.5;
    ctx.stroke();
  });
}

function axisLabels(ctx, frame, names) {
  const { rect } = frame;
  const stretched = (k) => (frame.stretch > 1.01 && (k === 0) === frame.sx > frame.sy ? `, stretched ×${frame.stretch.toPrecision(2)}` : "");
  ctx.fillStyle = "#555";
  ctx.font = "12px system-ui, sans-serif";
  ctx.textAlign = "right";
  ctx.fillText(`${names[0]} (m${stretched(0)}) →`, rect.x + rect.w - 4, rect.y + rect.h - 6);
  ctx.textAlign = "left";
  ctx.fillText(`↑ ${names[1]} (m${stretched(1)})`, rect.x + 4, rect.y + 14);
}

/** The plane view of one or two panels; returns the frames (for hit tests of the start points). */
export function drawPlane(ctx, width, height, scene) {
  clear(ctx, width, height);
  const rects = panelRects(width, height, scene.panels.length);
  const bounds = scene.bounds ?? planeBounds(scene.panels.map((p) => p.side));
  return scene.panels.map((panel, i) => {
    const frame = fitFrame(bounds, rects[i], PLANE_MAX_STRETCH);
    title(ctx, rects[i], panel.title);
    drawPlanePanel(ctx, frame, panel.side, { ...scene, starts: i === 0 ? scene.starts : null });
    axisLabels(ctx, frame, scene.axisNames);
    return frame;
  });
}

// ---- 3-D: an orthographic camera turned by yaw (about the vertical axis) and pitch.

/** Rows of the camera rotation: screen right, screen up, towards the viewer. */
export function cameraRows({ yaw, pitch }) {
  const [cy, sy, cp, sp] = [Math.cos(yaw), Math.sin(yaw), Math.cos(pitch), Math.sin(pitch)];
  return [
    [cy, sy, 0],
    [-sp * sy, sp * cy, cp],
    [cp * sy, -cp * cy, sp],
  ];
}

const dot = (r, p) => r[0] * p[0] + r[1] * p[1] + r[2] * p[2];

/** `P M P'` for the 2x3 projection `P` (rows r0, r1) and a 3x3 column-major `M`. */
function projectShape(r0, r1, m) {
  const mv = (r) => [0, 1, 2].map((j) => m[3 * j] * r[0] + m[3 * j + 1] * r[1] + m[3 * j + 2] * r[2]);
  const m0 = mv(r0), m1 = mv(r1);
  return [dot(r0, m0), dot(r1, m0), dot(r0, m1), dot(r1, m1)];
}

/**
 * 3-D items in world coordinates `(e1, e2, e3)`: solid ellipsoids (three position axes) or planar
 * loops at their time (two position axes and time as the third axis, scaled to the plane's size).
 */
function solidItems(side, scene) {
  const items = [];
  if (side.solid) {
    side.solid.forEach((d, i) => {
      d.samples.forEach((sample, s) => {
        if (sample > scene.uptoSample) return;
        const c = [d.centers[3 * s], d.centers[3 * s + 1], d.centers[3 * s + 2]];
        items.push({ aircraft: i, inner: false, centre: c, shape: d.outer.subarray(9 * s, 9 * s + 9) });
        items.push({ aircraft: i, inner: true, centre: c, shape: d.inner.subarray(9 * s, 9 * s + 9) });
      });
    });
    return items;
  }
  const [x0, x1] = planeBounds([side]);
  const tScale = (x1 - x0) / Math.max(scene.times.at(-1) - scene.times[0], 1e-9);
  const stride = Math.max(1, Math.ceil(side.plane[0].samples.length / MAX_LOOPS));
  side.plane.forEach((d, i) => {
    const points = d.outer.length / (2 * d.samples.length);
    for (let s = 0; s < d.samples.length && d.samples[s] <= scene.uptoSample; s += stride) {
      const t = scene.times[d.samples[s]] * tScale;
      const lift = ([x, z]) => [x, t, z];
      const outer = [];
      for (let p = 0; p < points; p++) outer.push(lift([d.outer[(s * points + p) * 2], d.outer[(s * points + p) * 2 + 1]]));
      const inner = ellipsePoints(d.centers[2 * s], d.centers[2 * s + 1], d.inner.subarray(4 * s, 4 * s + 4)).map(lift);
      const centre = lift([d.centers[2 * s], d.centers[2 * s + 1]]);
      items.push({ aircraft: i, inner: false, centre, loop: outer }, { aircraft: i, inner: true, centre, loop: inner });
    }
  });
  return items;
}

/** Screen bounds of all items under the camera (ellipsoids by their projected extent). */
function screenBounds(items, rows) {
  let b = [Infinity, -Infinity, Infinity, -Infinity];
  const grow = (x, y, rx, ry) => { b = [Math.min(b[0], x - rx), Math.max(b[1], x + rx), Math.min(b[2], y - ry), Math.max(b[3], y + ry)]; };
  for (const it of items) {
    if (it.loop) {
      for (const p of it.loop) grow(dot(rows[0], p), dot(rows[1], p), 0, 0);
    } else {
      const m = projectShape(rows[0], rows[1], it.shape);
      grow(dot(rows[0], it.centre), dot(rows[1], it.centre), Math.sqrt(Math.max(m[0], 0)), Math.sqrt(Math.max(m[3], 0)));
    }
  }
  return b;
}

function drawAxes3d(ctx, frame, rows, origin, length, names) {
  ctx.font = "12px system-ui, sans-serif";
  ctx.textAlign = "center";
  ctx.lineWidth = 1;
  [0, 1, 2].forEach((k) => {
    const tip = origin.map((v, j) => v + (j === k ? length : 0));
    const [ax, ay] = frame.map(dot(rows[0], origin), dot(rows[1], origin));
    const [bx, by] = frame.map(dot(rows[0], tip), dot(rows[1], tip));
    ctx.strokeStyle = "#666";
    ctx.beginPath();
    ctx.moveTo(ax, ay);
    ctx.lineTo(bx, by);
    ctx.stroke();
    ctx.fillStyle = "#333";
    ctx.fillText(names[k], bx + (bx - ax) * 0.08, by + (by - ay) * 0.08 + 4);
  });
}

/** The nominal path of each aircraft through the centres of its drawn sets. */
function drawPaths3d(ctx, frame, rows, items) {
  const byAircraft = new Map();
  for (const it of items) if (!it.inner) byAircraft.set(it.aircraft, [...(byAircraft.get(it.aircraft) ?? []), it.centre]);
  for (const [i, centres] of byAircraft) {
    ctx.beginPath();
    centres.forEach((c, k) => {
      const [x, y] = frame.map(dot(rows[0], c), dot(rows[1], c));
      k === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y);
    });
    ctx.strokeStyle = colourOf(i).line;
    ctx.lineWidth = 1.5;
    ctx.stroke();
  }
}

/** The 3-D view: the tubes as transparent outer and opaque inner sets, drawn back to front. */
export function draw3d(ctx, width, height, scene) {
  clear(ctx, width, height);
  const rows = cameraRows(scene.camera);
  const rects = panelRects(width, height, scene.panels.length);
  const perPanel = scene.panels.map((p) => solidItems(p.side, scene));
  const all = perPanel.flat();
  if (all.length === 0) return [];
  const [sx0, sx1, sy0, sy1] = screenBounds(all, rows);
  const names = scene.panels[0].side.solid ? scene.axisNames : [scene.axisNames[0], "t (s)", scene.axisNames[1]];
  return scene.panels.map((panel, i) => {
    const frame = fitFrame([sx0, sx1, sy0, sy1], rects[i]);
    title(ctx, rects[i], panel.title);
    const items = perPanel[i].slice().sort((a, b) => dot(rows[2], a.centre) - dot(rows[2], b.centre) || a.inner - b.inner);
    for (const it of items) {
      const colour = colourOf(it.aircraft);
      const screen = it.loop
        ? it.loop.map((p) => frame.map(dot(rows[0], p), dot(rows[1], p)))
        : ellipsePoints(dot(rows[0], it.centre), dot(rows[1], it.centre), projectShape(rows[0], rows[1], it.shape)).map(([x, y]) => frame.map(x, y));
      polygon(ctx, screen);
      ctx.globalAlpha = it.inner ? 0.85 : 0.15;
      ctx.fillStyle = it.inner ? colour.inner : colour.outer;
      ctx.fill();
      if (!it.inner) {
        // The outline keeps each outer set readable where many overlap.
        ctx.globalAlpha = 0.5;
        ctx.strokeStyle = colour.inner;
        ctx.lineWidth = 0.7;
        ctx.stroke();
      }
    }
    ctx.globalAlpha = 1;
    drawPaths3d(ctx, frame, rows, perPanel[i]);
    const lows = [0, 1, 2].map((k) => Math.min(...all.map((it) => it.centre[k])));
    const span = Math.max(sx1 - sx0, sy1 - sy0);
    drawAxes3d(ctx, frame, rows, lows, 0.2 * span, names);
    return frame;
  });
}

// ---- Control sets: each aircraft's original and synthesised set projected on input pairs.

function inputPairs(m) {
  const pairs = [];
  for (let i = 0; i < m; i++) for (let j = i + 1; j < m; j++) pairs.push([i, j]);
  return pairs.length > 0 ? pairs : [[0, 0]];
}

/** `E(c, M)` of a set report (centre, shape rows) restricted to the inputs `(i, j)`. */
function inputProjection(set, [i, j]) {
  return { c: [set.center[i], set.center[j]], m: [set.shape[i][i], set.shape[j][i], set.shape[i][j], set.shape[j][j]] };
}

/** The control-set view: one row per aircraft, one panel per pair of inputs. */
export function drawControlSets(ctx, width, height, scene) {
  clear(ctx, width, height);
  const sets = scene.controlSets;
  const pairs = inputPairs(sets[0].original.center.length);
  const rowH = height / sets.length, colW = width / pairs.length;
  sets.forEach((set, r) => {
    pairs.forEach((pair, c) => {
      const rect = { x: c * colW + 40, y: r * rowH + TITLE_HEIGHT, w: colW - 56, h: rowH - TITLE_HEIGHT - 30 };
      const original = inputProjection(set.original, pair);
      const half = [Math.sqrt(original.m[0]), Math.sqrt(original.m[3])].map((v) => 1.15 * Math.max(v, 1e-12));
      // Each input pair gets its own scale: thrust and torques differ by orders of magnitude.
      const toRect = ([u, v]) => [
        rect.x + rect.w / 2 + ((u - original.c[0]) / half[0]) * (rect.w / 2),
        rect.y + rect.h / 2 - ((v - original.c[1]) / half[1]) * (rect.h / 2),
      ];
      ctx.strokeStyle = "#bbb";
      ctx.lineWidth = 1;
      ctx.strokeRect(rect.x, rect.y, rect.w, rect.h);
      const colour = colourOf(r);
      for (const [which, fill] of [[set.original, colour.outer], [set.synthesised, colour.inner]]) {
        if (!which) continue;
        const e = inputProjection(which, pair);
        polygon(ctx, ellipsePoints(e.c[0], e.c[1], e.m).map(toRect));
        ctx.fillStyle = fill;
        ctx.fill();
      }
      const [ni, nj] = pair.map((k) => set.inputNames[k] ?? `u${k}`);
      ctx.fillStyle = "#222";
      ctx.font = "13px system-ui, sans-serif";
      ctx.textAlign = "left";
      const semi = [original.m[0], original.m[3]].map((v) => Math.sqrt(v).toPrecision(2));
      ctx.fillText(`${set.name}: ${ni} ±${semi[0]} (→), ${nj} ±${semi[1]} (↑)`, rect.x, rect.y - 7);
    });
  });
  ctx.fillStyle = "#555";
  ctx.font = "12px system-ui, sans-serif";
  ctx.textAlign = "left";
  ctx.fillText(scene.controlSets[0].synthesised ? "light: original control set; dark: synthesised" : "original control sets (press Solve to synthesise)", 8, height - 8);
  return [];
}
