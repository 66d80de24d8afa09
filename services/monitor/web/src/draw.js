// Drawing the store on the page's canvases and tables.
import { HISTORY_S, modePaths } from "./store.js";

export const CAR_COLOURS = ["#1565c0", "#c62828", "#2e7d32", "#ef6c00", "#6a1b9a", "#00838f"];
const MODE_COLOURS = ["#7b1fa2", "#00897b", "#f9a825", "#5d4037", "#d81b60", "#3949ab"];
const carColour = (id) => CAR_COLOURS[id % CAR_COLOURS.length];
const modeColour = (z) => MODE_COLOURS[z % MODE_COLOURS.length];

export function orderName(store, order) {
  const orders = store.scene?.orders;
  return order >= 0 && orders && order < orders.length ? orders[order] : `order ${order}`;
}

// The world view: fits the cars and the ego's predicted paths (at least 10 m across), smoothed.
const view = { cx: 0, cy: 0, span: 12, init: false };

export function drawScene(canvas, store, ego) {
  const g = canvas.getContext("2d");
  const W = canvas.width;
  const H = canvas.height;
  g.clearRect(0, 0, W, H);
  const gm = store.modes.get(ego);
  const paths = gm ? modePaths(gm) : [];
  const pts = [];
  for (const c of store.cars.values()) if (c.state) pts.push([c.state.px_m, c.state.py_m]);
  for (const p of paths) for (const a of p.agents) for (const q of a) pts.push(q);
  if (pts.length === 0 && store.scene) for (const c of store.scene.conflicts) pts.push([c.x_m, c.y_m]);
  if (pts.length) {
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const [x, y] of pts) {
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    const span = Math.max(10, (x1 - x0) * 1.2, (y1 - y0) * 1.2 * (W / H));
    const k = view.init ? 0.1 : 1;
    view.cx += k * ((x0 + x1) / 2 - view.cx);
    view.cy += k * ((y0 + y1) / 2 - view.cy);
    view.span += k * (span - view.span);
    view.init = true;
  }
  const scale = W / view.span;
  const X = (x) => W / 2 + (x - view.cx) * scale;
  const Y = (y) => H / 2 - (y - view.cy) * scale;
  const line = (p) => {
    g.beginPath();
    p.forEach(([x, y], i) => (i ? g.lineTo(X(x), Y(y)) : g.moveTo(X(x), Y(y))));
    g.stroke();
  };

  // Lanes: the road (the lane's width), its centreline dashed.
  if (store.scene) {
    g.lineCap = "round";
    g.lineJoin = "round";
    for (const lane of store.scene.lanes) {
      g.strokeStyle = "#d0d0d0";
      g.lineWidth = lane.width_m * scale;
      line(lane.points);
    }
    g.setLineDash([6, 6]);
    g.strokeStyle = "#999";
    g.lineWidth = 1;
    for (const lane of store.scene.lanes) line(lane.points);
    g.setLineDash([]);
    for (const c of store.scene.conflicts) {
      g.fillStyle = "#555";
      g.beginPath();
      g.arc(X(c.x_m), Y(c.y_m), 3, 0, 2 * Math.PI);
      g.fill();
      g.fillText(c.name, X(c.x_m) + 5, Y(c.y_m) - 5);
    }
  }

  // Each mode's predicted paths for every agent, opacity and width by the ego's belief.
  const belief = store.beliefs.get(ego);
  const legend = [];
  for (const p of paths) {
    const prob = belief && p.z < belief.num_modes ? Number(belief.probability[p.z]) : 1 / Math.max(1, paths.length);
    g.globalAlpha = 0.12 + 0.88 * prob;
    g.strokeStyle = modeColour(p.z);
    g.lineWidth = 1 + 4 * prob;
    g.setLineDash(p.valid ? [] : [3, 4]);
    for (const a of p.agents) line(a);
    legend.push({ z: p.z, prob, valid: p.valid, order: orderName(store, p.order) });
  }
  g.globalAlpha = 1;
  g.setLineDash([]);

  // The ego's own plan, thin black.
  const plan = store.plans.get(ego);
  if (plan && plan.points.length) {
    g.strokeStyle = "#000";
    g.lineWidth = 1;
    line(plan.points.map((q) => [q.px_m, q.py_m]));
  }

  // The cars: the collision footprint (a circle of the scenario's radius) and the heading (a
  // wheelbase long).
  const radius = store.scene?.vehicle?.radius_m ?? 0.3;
  const wheelbase = store.scene?.vehicle?.wheelbase_m ?? 0.33;
  for (const [id, c] of store.cars) {
    const s = c.state;
    if (!s) continue;
    g.fillStyle = carColour(id);
    g.globalAlpha = 0.35;
    g.beginPath();
    g.arc(X(s.px_m), Y(s.py_m), radius * scale, 0, 2 * Math.PI);
    g.fill();
    g.globalAlpha = 1;
    g.strokeStyle = carColour(id);
    g.lineWidth = 2;
    g.stroke();
    g.beginPath();
    g.moveTo(X(s.px_m), Y(s.py_m));
    g.lineTo(X(s.px_m + wheelbase * Math.cos(s.heading_rad)), Y(s.py_m + wheelbase * Math.sin(s.heading_rad)));
    g.stroke();
    g.fillStyle = "#000";
    g.font = "12px system-ui";
    g.fillText(`car ${id}${id === ego ? " (ego)" : ""}`, X(s.px_m) + radius * scale + 3, Y(s.py_m) - 3);
  }
  // Scale bar: 1 m.
  g.strokeStyle = "#000";
  g.lineWidth = 2;
  g.beginPath();
  g.moveTo(10, H - 10);
  g.lineTo(10 + scale, H - 10);
  g.stroke();
  g.fillStyle = "#000";
  g.fillText("1 m", 14 + scale, H - 6);
  return legend;
}

// A time plot of the last HISTORY_S seconds: series [{colour, label, points: [[t, v]]}].
export function drawPlot(canvas, now, series, { lo, hi, unit = "" } = {}) {
  const g = canvas.getContext("2d");
  const W = canvas.width;
  const H = canvas.height;
  g.clearRect(0, 0, W, H);
  let vmin = lo ?? Infinity;
  let vmax = hi ?? -Infinity;
  if (lo === undefined || hi === undefined) {
    for (const s of series) for (const [, v] of s.points) { vmin = Math.min(vmin, v); vmax = Math.max(vmax, v); }
    if (!isFinite(vmin)) { vmin = 0; vmax = 1; }
    if (vmax - vmin < 0.5) { const m = (vmax + vmin) / 2; vmin = m - 0.25; vmax = m + 0.25; }
  }
  const L = 40;
  // The last HISTORY_S seconds, and at least 10 s across from the start of a run.
  const t0 = Math.max(0, now - HISTORY_S);
  const span = Math.max(10, now - t0);
  const X = (t) => L + ((t - t0) / span) * (W - L - 5);
  const Y = (v) => H - 14 - ((v - vmin) / (vmax - vmin)) * (H - 22);
  g.strokeStyle = "#ccc";
  g.fillStyle = "#444";
  g.font = "10px system-ui";
  g.lineWidth = 1;
  for (const v of [vmin, (vmin + vmax) / 2, vmax]) {
    g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(W - 5, Y(v)); g.stroke();
    g.fillText(`${v.toFixed(2)}${unit}`, 2, Y(v) + 3);
  }
  g.fillText(`t = ${now.toFixed(1)} s (last ${HISTORY_S} s)`, L, H - 2);
  let lx = L + 150;
  for (const s of series) {
    g.strokeStyle = s.colour;
    g.lineWidth = 1.5;
    g.beginPath();
    s.points.forEach(([t, v], i) => (i ? g.lineTo(X(t), Y(v)) : g.moveTo(X(t), Y(v))));
    g.stroke();
    g.fillStyle = s.colour;
    g.fillText(s.label, lx, H - 2);
    lx += g.measureText(s.label).width + 12;
  }
}

export function drawPlots(canvases, store, ego) {
  const cars = [...store.cars.entries()];
  drawPlot(canvases.speed, store.now, cars.map(([id, c]) => ({
    colour: carColour(id), label: `car ${id}`, points: c.history.map((h) => [h.t, h.speed]),
  })));
  drawPlot(canvases.accel, store.now, cars.map(([id, c]) => ({
    colour: carColour(id), label: `car ${id}`, points: c.history.map((h) => [h.t, h.accel]),
  })));
  const hist = store.beliefHistory.get(ego) ?? [];
  const n = hist.reduce((m, h) => Math.max(m, h.p.length), 0);
  const gm = store.modes.get(ego);
  const series = [];
  for (let z = 0; z < n; z++) {
    const order = gm && z < gm.modes.length ? orderName(store, gm.modes[z].order) : "";
    series.push({ colour: modeColour(z), label: `mode ${z} ${order}`, points: hist.filter((h) => z < h.p.length).map((h) => [h.t, h.p[z]]) });
  }
  drawPlot(canvases.belief, store.now, series, { lo: 0, hi: 1 });
}

const fmt = (v, d = 2) => (v === undefined || v === null ? "" : Number(v).toFixed(d));

export function fillTables(tables, store, ego, legend) {
  const rows = [];
  for (const id of store.carIds()) {
    const c = store.cars.get(id);
    const s = c?.state;
    const sc = store.scene?.cars.find((x) => x.id === id);
    rows.push(`<tr data-car="${id}"><td style="color:${carColour(id)}">car ${id}${id === ego ? " (ego)" : ""}</td><td>${sc?.strategy ?? ""}</td>` +
      `<td>${s ? fmt(s.px_m) : "—"}</td><td>${s ? fmt(s.py_m) : "—"}</td><td>${s ? fmt(s.speed_mps) : ""}</td><td>${s ? fmt(s.accel_mps2) : ""}</td><td>${s ? fmt(s.s_m) : ""}</td></tr>`);
  }
  tables.cars.innerHTML = "<tr><th>car</th><th>strategy</th><th>x (m)</th><th>y (m)</th><th>speed (m/s)</th><th>accel (m/s²)</th><th>s (m)</th></tr>" + rows.join("");

  const loops = [...store.loops.values()].sort((a, b) => a.car - b.car || a.service.localeCompare(b.service));
  tables.services.innerHTML = "<tr><th>service</th><th>rate (Hz)</th><th>target (Hz)</th><th>ticks</th><th>deadline misses</th><th>compute p50 / p99 (ms)</th></tr>" +
    loops.map(({ service, car, loop }) => {
      const ticks = Number(loop.ticks);
      const misses = Number(loop.deadline_misses);
      const pct = ticks ? ` (${((100 * misses) / ticks).toFixed(1)} %)` : "";
      return `<tr><td>${service} car ${car}</td><td>${fmt(loop.rate_hz, 1)}</td><td>${loop.period_s > 0 ? fmt(1 / loop.period_s, 0) : "per state"}</td><td>${ticks}</td>` +
        `<td class="${misses ? "miss" : ""}">${misses}${pct}</td><td>${fmt(loop.compute_p50_s * 1e3, 1)} / ${fmt(loop.compute_p99_s * 1e3, 1)}</td></tr>`;
    }).join("");

  tables.topics.innerHTML = "<tr><th>topic</th><th>messages</th><th>rate (Hz)</th></tr>" +
    [...store.topics.entries()].sort().map(([t, tr]) => `<tr><td>${t}</td><td>${tr.count}</td><td>${fmt(store.rate(t), 1)}</td></tr>`).join("");

  tables.legend.innerHTML = legend.length
    ? legend.map((l) => `<span style="margin-right:12px"><b style="color:${MODE_COLOURS[l.z % MODE_COLOURS.length]}">━</b> mode ${l.z} ${l.order}: p = ${l.prob.toFixed(2)}${l.valid ? "" : " (invalid)"}</span>`).join("")
    : `no GameModes of car ${ego} yet`;
}
