// Checks mpog-monitor serve with Foxglove's own client (@foxglove/ws-protocol over the ws package):
//   node protocol.mjs ws://127.0.0.1:PORT --topics T1,T2,... --live T1,T2,...
//   1. a first client subscribes to every channel, takes a message, and drops its TCP connection
//      without a close frame (a browser killed mid-run);
//   2. a second client: serverInfo; advertise lists exactly --topics plus mpog/scene, each CDR
//      channel with an "omgidl" schema that Foxglove's parser takes and names its root type;
//      subscribed to every channel, each --live topic delivers messages that decode as their
//      type (with car_id and a receive time within a minute of now), the latched scene arrives
//      with the lanes and cars;
//   3. a subscription to a channel that does not exist gets a status error naming it;
//   4. after unsubscribing mpog/vehicle_state no more of it arrives, while the others go on.
// Prints one JSON line of figures; exit 0 when every check passes, 1 otherwise.
import wsProtocol from "@foxglove/ws-protocol";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const args = process.argv.slice(2);
const url = args[0];
const opt = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1].split(",").filter(Boolean) : [];
};
const topics = opt("--topics");
const live = opt("--live");
const fail = (why) => {
  process.stderr.write(`protocol.mjs: ${why}\n`);
  process.exit(1);
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const deadline = (ms, what) => sleep(ms).then(() => fail(`timed out after ${ms} ms: ${what}`));

function open() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  return { ws, client };
}

// 1. A client that vanishes mid-run.
{
  const { ws, client } = open();
  const state = new Map(); // subscription id -> topic
  const got = new Promise((resolve) =>
    client.on("message", (m) => state.get(m.subscriptionId) === "mpog/vehicle_state" && resolve()));
  client.on("advertise", (chs) => chs.forEach((c) => state.set(client.subscribe(c.id), c.topic)));
  await Promise.race([got, deadline(30000, "the first client got no VehicleState")]);
  ws.terminate(); // no close frame: the TCP connection just goes
}

// 2. The full check.
const { ws, client } = open();
const figures = { channels: 0, messages: {}, decoded: 0 };
let serverInfo;
let channels;
const statuses = [];
client.on("serverInfo", (i) => (serverInfo = i));
client.on("status", (s) => statuses.push(s));
const advertised = new Promise((resolve) => client.on("advertise", resolve));
channels = await Promise.race([advertised, deadline(20000, "no advertise")]);
if (!serverInfo || typeof serverInfo.name !== "string") fail("no serverInfo before advertise");
figures.server = serverInfo.name;
figures.channels = channels.length;
const names = channels.map((c) => c.topic).sort();
const wanted = [...topics, "mpog/scene"].sort();
if (JSON.stringify(names) !== JSON.stringify(wanted)) fail(`advertised ${names}, expected ${wanted}`);
const subs = new Map(); // subscription id -> {channel, decode, count}
for (const ch of channels) {
  let decode;
  if (ch.encoding === "cdr") {
    if (ch.schemaEncoding !== "omgidl") fail(`${ch.topic}: schemaEncoding ${ch.schemaEncoding}`);
    const defs = parseIDL(ch.schema);
    if (!defs.some((d) => d.name === ch.schemaName)) fail(`${ch.topic}: the schema does not define ${ch.schemaName}`);
    const reader = new MessageReader(ch.schemaName, defs);
    decode = (b) => reader.readMessage(b);
  } else if (ch.encoding === "json") {
    decode = (b) => JSON.parse(Buffer.from(b).toString("utf8"));
  } else {
    fail(`${ch.topic}: encoding ${ch.encoding}`);
  }
  subs.set(client.subscribe(ch.id), { ch, decode, count: 0, last: null });
}
const now = () => BigInt(Date.now()) * 1000000n;
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) fail(`a message for subscription ${subscriptionId}, which this client does not have`);
  let m;
  try {
    m = s.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    fail(`${s.ch.topic}: a message does not decode: ${e.message}`);
  }
  if (s.ch.encoding === "cdr") {
    if (typeof m.car_id !== "number") fail(`${s.ch.topic}: no car_id in ${JSON.stringify(Object.keys(m))}`);
    const age = now() - timestamp;
    if (age < -60000000000n || age > 60000000000n) fail(`${s.ch.topic}: receive time ${timestamp} is ${age} ns from now`);
  }
  s.count += 1;
  s.last = m;
  figures.decoded += 1;
});
const count = (topic) => [...subs.values()].filter((s) => s.ch.topic === topic).reduce((n, s) => n + s.count, 0);
const allLive = async () => {
  for (;;) {
    if (live.every((t) => count(t) >= 3) && count("mpog/scene") >= 1) return;
    await sleep(50);
  }
};
await Promise.race([allLive(), deadline(30000, `messages on every one of ${live} (so far ${JSON.stringify(Object.fromEntries(live.map((t) => [t, count(t)])))})`)]);
const scene = [...subs.values()].find((s) => s.ch.topic === "mpog/scene").last;
if (!Array.isArray(scene.lanes) || scene.lanes.length < 2 || !Array.isArray(scene.cars) || scene.cars.length < 2) {
  fail(`the scene lacks lanes or cars: ${JSON.stringify(scene).slice(0, 200)}`);
}
const stateSub = [...subs.entries()].find(([, s]) => s.ch.topic === "mpog/vehicle_state");
const carsSeen = new Set();
client.on("message", ({ subscriptionId }) => {
  if (subscriptionId === stateSub[0]) carsSeen.add(stateSub[1].last.car_id);
});
await sleep(300);
for (const c of scene.cars) if (!carsSeen.has(c.id)) fail(`no VehicleState of car ${c.id} (saw ${[...carsSeen]})`);

// 3. A subscription the server cannot take.
ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 999, channelId: 4242 }] }));
const refused = async () => {
  for (;;) {
    if (statuses.some((s) => s.level === 2 && s.message.includes("unknown channel 4242"))) return;
    await sleep(20);
  }
};
await Promise.race([refused(), deadline(5000, `no status error for channel 4242 (got ${JSON.stringify(statuses)})`)]);

// 4. Unsubscribe.
client.unsubscribe(stateSub[0]);
await sleep(300); // what was already on its way
const stateBefore = stateSub[1].count;
const othersBefore = figures.decoded - stateBefore;
await sleep(1000);
const stateAfter = stateSub[1].count - stateBefore;
const othersAfter = figures.decoded - stateSub[1].count - othersBefore;
if (stateAfter !== 0) fail(`${stateAfter} VehicleState messages arrived in the second after unsubscribing`);
if (othersAfter === 0) fail("after unsubscribing VehicleState no other message arrived either (the run ended?)");
figures.after_unsubscribe = { vehicle_state: stateAfter, others: othersAfter };
for (const s of subs.values()) figures.messages[s.ch.topic] = s.count;
client.close();
process.stdout.write(JSON.stringify(figures) + "\n");
process.exit(0);
