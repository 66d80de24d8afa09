// The page of mpog-monitor serve in Debian's headless Chromium (puppeteer-core; no browser
// download):
//   node page.mjs http://127.0.0.1:PORT/ [--screenshot FILE] [--mcap FILE] [--skip-live]
//                 [--min-move-m D]
//   1. it connects and shows every car of the scenario (a row with its position in the cars
//      table, a state in the page's store), each mode's paths in the legend, the belief, the
//      services' loops (farm, planner, tracker of each car);
//   2. over the next 1.5 s every car's position moves by more than D m (default 0.3);
//   3. --screenshot: the page as a PNG;
//   (--skip-live: not 1-3, for a server whose stack has stopped)
//   4. --mcap: opens the file in the page's file input: it shows every car of the file and the
//      cars move as the file plays.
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
let second = { decodeErrors: 0 };
if (!skipLive) {
// 1. Connected, every car shown, the other views filled: the belief, the modes in the legend, and
// in the services table every car's planner and tracker and an NE farm.
const loopsShown = (s) =>
  s.loops.some((l) => l.startsWith("farm")) &&
  s.scene.every((id) => s.loops.includes(`planner car${id}`) && s.loops.includes(`tracker car${id}`));
const first = await waitFor(
  (s) => s.status === "live" && everyCar(s) && s.beliefPoints > 0 && s.legend.includes("mode 0") && loopsShown(s),
  30000, "connected with every car, the belief, the modes and the services");
figures = { cars: first.scene, loops: first.loops };
// 3. The screenshot, while the modes are still apart.
const shot = opt("--screenshot");
if (shot) await page.screenshot({ path: shot });

// 2. The cars move.
await new Promise((r) => setTimeout(r, 1500));
second = await snapshot();
figures.moved_m = moved(first, second, first.scene).map((d) => Number(d.toFixed(3)));
if (figures.moved_m.some((d) => !(d > minMove))) await fail(`a car moved less than ${minMove} m in 1.5 s: ${figures.moved_m}`);
const rowMoved = first.scene.map((id) => Math.hypot(second.rows[id][0] - first.rows[id][0], second.rows[id][1] - first.rows[id][1]));
if (rowMoved.some((d) => !(d > minMove))) await fail(`the cars table did not follow the cars: ${rowMoved}`);

}

// 4. An MCAP recording in the same page.
const mcap = opt("--mcap");
if (mcap) {
  const input = await page.$("#mcap");
  await input.uploadFile(mcap);
  const a = await waitFor((s) => s.mode === "file" && everyCar(s), 20000, `${mcap} opened with every car`);
  await new Promise((r) => setTimeout(r, 1000));
  const b = await snapshot();
  if (b.mode !== "file") await fail("the page left the file");
  figures.file_moved_m = moved(a, b, a.scene).map((d) => Number(d.toFixed(3)));
  if (figures.file_moved_m.some((d) => !(d > minMove / 2))) await fail(`a car of the file did not move while it played: ${figures.file_moved_m}`);
  figures.file_time_s = Number(b.time.toFixed(2));
}
const last = await snapshot();
figures.decode_errors = last.decodeErrors;
if (last.decodeErrors > 0) await fail(`${second.decodeErrors} messages did not decode on the page`);
if (errors.length) await fail(`errors on the page: ${errors.join("; ")}`);
await browser.close();
process.stdout.write(JSON.stringify(figures) + "\n");
