// The page of mpog-monitor serve in Debian's headless Chromium (puppeteer-core; no browser
// download):
//   node page.mjs http://127.0.0.1:PORT/ [--screenshot FILE] [--mcap FILE] [--skip-live]
//                 [--min-move-m D]
//   1. it connects and shows every car of the scenario (a row with its position in the cars
//      table, a state in the page's store);
//   2. within 8 s every car's position moves by more than D m (default 0.3), in the store and
//      in the cars table;
//   3. each mode's paths in the legend, the belief, the services' loops (every car's planner and
//      tracker, an NE farm); --screenshot: then the page as a PNG;
//   (--skip-live: not 1-3, for a server whose stack has stopped)
//   4. --mcap: opens the file in the page's file input: it shows every car of the file, and
//      paused and sought with the slider to 10 %, 20 %, ..., 100 % of the file the time advances,
//      every car is shown at 5 of the points or more (the end included) and each car is at more
//      than one place.
// No uncaught error on the page. Prints one JSON line of figures; exit 0 when all holds.
import puppeteer from "puppeteer-core";

const args = process.argv.slice(2);
const url = args[0];
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
const minMove = Number(opt("--min-move-m", "0.3"));
const fail = async (why) => {
  process.stderr.write(`page.mjs: ${why}\n`);
  if (browser) await browser.close().catch(() => {});
  process.exit(1);
};

let browser;
const errors = [];
try {
  browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    // --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start.
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1000"],
    defaultViewport: { width: 1400, height: 1000 },
  });
} catch (e) {
  await fail(`cannot start chromium: ${e.message}`);
}
const page = await browser.newPage();
page.on("pageerror", (e) => errors.push(e.message));
page.on("console", (m) => {
  if (m.type() === "error") errors.push(m.text());
});
await page.goto(url, { waitUntil: "load" });

// The positions of every car the page knows, from its store and from its cars table.
const snapshot = () =>
  page.evaluate(() => {
    const s = window.mpog.store;
    const cars = {};
    for (const [id, c] of s.cars) if (c.state) cars[id] = [c.state.px_m, c.state.py_m];
    const rows = {};
    for (const tr of document.querySelectorAll("#cars tr[data-car]")) {
      const td = tr.querySelectorAll("td");
      rows[tr.dataset.car] = [Number(td[2].textContent), Number(td[3].textContent)];
    }
    return {
      status: window.mpog.status,
      mode: window.mpog.mode,
      scene: s.scene ? s.scene.cars.map((c) => c.id) : null,
      cars,
      rows,
      beliefPoints: [...s.beliefHistory.values()].reduce((n, h) => n + h.length, 0),
      loops: [...s.loops.keys()].sort(),
      legend: document.getElementById("legend").textContent,
      decodeErrors: window.mpog.decodeErrors,
      time: s.now,
    };
  });

const waitFor = async (pred, ms, what) => {
  const end = Date.now() + ms;
  let snap;
  while (Date.now() < end) {
    snap = await snapshot();
    if (pred(snap)) return snap;
    await new Promise((r) => setTimeout(r, 100));
  }
  return fail(`${what} within ${ms} ms; the page shows ${JSON.stringify(snap)}`);
};
const everyCar = (s) => s.scene && s.scene.every((id) => s.cars[id] && s.rows[id] && Number.isFinite(s.rows[id][0]));
const moved = (a, b, ids) => ids.map((id) => Math.hypot(b.cars[id][0] - a.cars[id][0], b.cars[id][1] - a.cars[id][1]));

const skipLive = args.includes("--skip-live");
let figures = {};
if (!skipLive) {
// 1. Connected, every car of the scenario shown (in the store and in the cars table).
const first = await waitFor((s) => s.status === "live" && everyCar(s), 30000, "connected with every car");

// 2. The cars move: within 8 s every car is more than --min-move-m from where it was (checked
// every 0.25 s).
let second;
for (let waited = 0; ; waited += 250) {
  await new Promise((r) => setTimeout(r, 250));
  second = await snapshot();
  figures.moved_m = moved(first, second, first.scene).map((d) => Number(d.toFixed(3)));
  figures.moved_after_s = (waited + 250) / 1000;
  if (figures.moved_m.every((d) => d > minMove)) break;
  if (waited >= 8000) await fail(`a car moved less than ${minMove} m in 8 s: ${figures.moved_m}`);
}
// The cars table follows (it is redrawn four times a second).
await new Promise((r) => setTimeout(r, 400));
const third = await snapshot();
const rowMoved = first.scene.map((id) => Math.hypot(third.rows[id][0] - first.rows[id][0], third.rows[id][1] - first.rows[id][1]));
if (rowMoved.some((d) => !(d > minMove))) await fail(`the cars table did not follow the cars: ${rowMoved}`);

// 3. The other views: the belief, the modes in the legend, and in the services table every car's
// planner and tracker and an NE farm. Then the screenshot.
const loopsShown = (s) =>
  s.loops.some((l) => l.startsWith("farm")) &&
  s.scene.every((id) => s.loops.includes(`planner car${id}`) && s.loops.includes(`tracker car${id}`));
const views = await waitFor((s) => s.beliefPoints > 0 && s.legend.includes("mode 0") && loopsShown(s), 30000,
  "the belief, the modes and the services");
figures.cars = views.scene;
figures.loops = views.loops;
const shot = opt("--screenshot");
if (shot) await page.screenshot({ path: shot });

}

// 4. An MCAP recording in the same page.
const mcap = opt("--mcap");
if (mcap) {
  const input = await page.$("#mcap");
  await input.uploadFile(mcap);
  await waitFor((s) => s.mode === "file" && everyCar(s), 20000, `${mcap} opened with every car`);
  // Paused, then sought with its slider to 10 %, 20 %, ..., 100 % of the file: the time goes
  // forward, every car is shown at each point, and each car is at more than one place.
  await page.click("#play");
  const seekTo = async (v) => {
    await page.evaluate((value) => {
      const el = document.getElementById("seek");
      el.value = String(value);
      el.dispatchEvent(new Event("input"));
    }, v);
    await new Promise((r) => setTimeout(r, 300));
    return snapshot();
  };
  const points = [];
  for (let v = 100; v <= 1000; v += 100) points.push(await seekTo(v));
  for (let k = 1; k < points.length; k++) {
    if (points[k].mode !== "file") await fail("the page left the file");
    if (!(points[k].time > points[k - 1].time)) await fail(`seeking forward did not advance the file's time: ${points.map((p) => p.time)}`);
  }
  // (The recording starts before the plant: its first tenth may hold no car yet.)
  const shown = points.filter(everyCar);
  if (shown.length < 5 || !everyCar(points[points.length - 1])) await fail(`every car of the file at only ${shown.length} of the 10 points`);
  const a = shown[0];
  figures.file_points_with_every_car = shown.length;
  figures.file_moved_m = a.scene.map((id) => Number(Math.max(...shown.map((p) => moved(a, p, [id])[0])).toFixed(3)));
  if (figures.file_moved_m.some((d) => !(d > minMove))) await fail(`a car of the file stays in one place from 10 % to 100 %: ${figures.file_moved_m}`);
  const b = points[points.length - 1];
  figures.file_time_s = Number(b.time.toFixed(2));
}
const last = await snapshot();
figures.decode_errors = last.decodeErrors;
if (last.decodeErrors > 0) await fail(`${last.decodeErrors} messages did not decode on the page`);
if (errors.length) await fail(`errors on the page: ${errors.join("; ")}`);
await browser.close();
process.stdout.write(JSON.stringify(figures) + "\n");
