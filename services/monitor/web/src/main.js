// mpog-monitor serve's page: live over the Foxglove WebSocket protocol from the server that served
// it, or an MCAP file of mpog-monitor record opened here; both decode with Foxglove's OMG IDL
// decoder and go through the same store and drawing (store.js, draw.js).
import { FoxgloveClient } from "@foxglove/ws-protocol";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { McapIndexedReader } from "@mcap/core";
import { decompress as zstdDecompress } from "fzstd";
import { Store } from "./store.js";
import { drawScene, drawPlots, fillTables } from "./draw.js";

const $ = (id) => document.getElementById(id);
const store = new Store();
const page = { store, status: "connecting", ego: 0, mode: "live", decodeErrors: 0, file: null };
window.mpog = page; // for the tests and the console

// A decoder of one channel's messages: (Uint8Array) -> object.
function makeDecoder(encoding, schemaName, schemaText, schemaEncoding) {
  if (encoding === "cdr" && schemaEncoding === "omgidl") {
    const reader = new MessageReader(schemaName, parseIDL(schemaText));
    return (bytes) => reader.readMessage(bytes);
  }
  if (encoding === "json") {
    const text = new TextDecoder();
    return (bytes) => JSON.parse(text.decode(bytes));
  }
  return null;
}

function ingest(topic, decode, bytes, ns) {
  try {
    store.ingest(topic, decode(bytes), ns);
  } catch (e) {
    page.decodeErrors += 1;
    if (page.decodeErrors <= 5) console.warn(`${topic}: ${e.message}`);
  }
}

// Live: the server this page came from.
function connect() {
  const url = `ws://${location.host}/`;
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
  const bySubscription = new Map();
  client.on("open", () => setStatus("live", `live: ${url}`));
  client.on("serverInfo", (info) => setStatus("live", `live: ${info.name}`));
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      let decode;
      try {
        decode = makeDecoder(ch.encoding, ch.schemaName, ch.schema, ch.schemaEncoding);
      } catch (e) {
        console.warn(`${ch.topic}: schema ${ch.schemaName} does not parse: ${e.message}`);
      }
      if (!decode) continue;
      bySubscription.set(client.subscribe(ch.id), { topic: ch.topic, decode });
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const sub = bySubscription.get(subscriptionId);
    if (!sub) return;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    // The scene always; the stack's topics unless a file is shown.
    if (page.mode === "live" || sub.topic === "mpog/scene") ingest(sub.topic, sub.decode, bytes, timestamp);
  });
  client.on("status", (s) => console.warn(`server: ${s.message}`));
  client.on("close", () => {
    setStatus("down", "disconnected: reconnecting…");
    setTimeout(connect, 1000);
  });
  client.on("error", () => {});
}

function setStatus(cls, text) {
  page.status = cls;
  if (page.mode === "file") return;
  $("status").className = cls;
  $("status").textContent = text;
}

// An MCAP file: every message read through its summary and indexes, then played at its own
// timing (or sought with the slider).
const decompressHandlers = { zstd: (data) => zstdDecompress(data) };

async function openFile(file) {
  const readable = {
    size: async () => BigInt(file.size),
    read: async (offset, length) =>
      new Uint8Array(await file.slice(Number(offset), Number(offset + length)).arrayBuffer()),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const decoders = new Map();
  const text = new TextDecoder();
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    if (!schema) continue;
    const decode = makeDecoder(ch.messageEncoding, schema.name, text.decode(schema.data), schema.encoding);
    if (decode) decoders.set(id, { topic: ch.topic, decode });
  }
  const messages = [];
  for await (const m of reader.readMessages()) {
    const d = decoders.get(m.channelId);
    if (d) messages.push({ ...d, data: m.data, ns: m.logTime });
  }
  messages.sort((a, b) => (a.ns < b.ns ? -1 : a.ns > b.ns ? 1 : 0));
  if (messages.length === 0) throw new Error("no message of a known encoding");
  const first = messages[0].ns;
  const duration = Number(messages[messages.length - 1].ns - first) * 1e-9;
  page.file = { name: file.name, messages, first, duration, cursor: 0, next: 0, playing: true, wall: performance.now() };
  page.mode = "file";
  store.reset();
  $("file-bar").classList.add("on");
  $("status").className = "file";
  $("status").textContent = `file: ${file.name} (${messages.length} messages, ${duration.toFixed(1)} s)`;
  $("play").textContent = "pause";
}

// Ingests the file's messages up to the cursor (from the start again after a seek back).
function advanceFile() {
  const f = page.file;
  const nowWall = performance.now();
  if (f.playing) f.cursor = Math.min(f.duration, f.cursor + (nowWall - f.wall) * 1e-3);
  f.wall = nowWall;
  const until = f.first + BigInt(Math.round(f.cursor * 1e9));
  while (f.next < f.messages.length && f.messages[f.next].ns <= until) {
    const m = f.messages[f.next++];
    ingest(m.topic, m.decode, m.data, m.ns);
  }
  if (f.cursor >= f.duration) f.playing = false;
  $("seek").value = String(Math.round((1000 * f.cursor) / Math.max(f.duration, 1e-9)));
  $("file-time").textContent = `${f.cursor.toFixed(1)} / ${f.duration.toFixed(1)} s`;
  $("play").textContent = f.playing ? "pause" : "play";
}

function seek(fraction) {
  const f = page.file;
  f.cursor = fraction * f.duration;
  store.reset();
  f.next = 0;
}

// Drawing, at the display's rate; the tables four times a second.
let lastTables = 0;
function frame(t) {
  if (page.mode === "file") advanceFile();
  const ids = store.carIds();
  const select = $("ego");
  if (select.options.length !== ids.length) {
    select.innerHTML = ids.map((id) => `<option value="${id}">car ${id}</option>`).join("");
    select.value = String(page.ego);
  }
  const legend = drawScene($("scene"), store, page.ego);
  drawPlots({ speed: $("speed"), accel: $("accel"), belief: $("belief") }, store, page.ego);
  if (t - lastTables > 250) {
    fillTables({ cars: $("cars"), services: $("services"), topics: $("topics"), legend: $("legend") }, store, page.ego, legend);
    lastTables = t;
  }
  requestAnimationFrame(frame);
}

$("ego").addEventListener("change", (e) => (page.ego = Number(e.target.value)));
$("mcap").addEventListener("change", (e) => {
  const file = e.target.files[0];
  if (!file) return;
  openFile(file).catch((err) => {
    page.fileError = err.message;
    $("status").className = "down";
    $("status").textContent = `${file.name}: ${err.message}`;
  });
});
$("play").addEventListener("click", () => {
  const f = page.file;
  if (!f) return;
  if (f.cursor >= f.duration) seek(0);
  f.playing = !f.playing;
});
$("seek").addEventListener("input", (e) => {
  if (page.file) seek(Number(e.target.value) / 1000);
});
$("live").addEventListener("click", () => {
  page.mode = "live";
  page.file = null;
  store.reset();
  $("file-bar").classList.remove("on");
  setStatus(page.status, page.status === "live" ? "live" : "disconnected: reconnecting…");
});

connect();
requestAnimationFrame(frame);
