// Checks an MCAP file of mpog-monitor record with the official MCAP reader (@mcap/core over
// @mcap/nodejs) and Foxglove's OMG IDL decoder (@foxglove/omgidl-parser,
// @foxglove/omgidl-serialization), as Foxglove would open it:
//   node check.mjs FILE [--min-per-topic N] [--topics T1,T2,...]
//     - the streaming reader reads every record, checking the chunks' and the data section's CRCs;
//     - the indexed reader opens the summary (its CRC, statistics, chunk and message indexes) and
//       reads every message with CRC checks; both readers must see the same messages and the
//       statistics must count them;
//     - every channel: message encoding "cdr", a schema of encoding "omgidl" naming its root type;
//       every message decodes with that schema to an object with car_id and stamp_ns;
//     - --topics: exactly these topics have channels; --min-per-topic: each has N messages or more.
//   node check.mjs --same-samples A B
//     - every message payload of A is in B, per topic (B may hold more: a recording of a replay
//       starts before it and may see other writers).
// Prints one JSON line of figures; exit 0 when every check passes, 1 otherwise (the reason on
// stderr).
import { open } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { decompress as zstdDecompress } from "fzstd";

const decompressHandlers = {
  zstd: (data, size) => {
    const out = zstdDecompress(data);
    if (BigInt(out.byteLength) !== size) throw new Error(`zstd chunk: ${out.byteLength} bytes, expected ${size}`);
    return out;
  },
};

function fail(why) {
  process.stderr.write(`check.mjs: ${why}\n`);
  process.exit(1);
}

async function readAll(path) {
  const handle = await open(path, "r");
  try {
    // 1. Streaming: every record in file order, CRCs checked.
    const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    stream.append(await handle.readFile());
    const streamed = [];
    const channels = new Map();
    const schemas = new Map();
    let dataEnd;
    let footer;
    for (let r; (r = stream.nextRecord()); ) {
      if (r.type === "Message") streamed.push(r);
      else if (r.type === "Channel") channels.set(r.id, r);
      else if (r.type === "Schema") schemas.set(r.id, r);
      else if (r.type === "DataEnd") dataEnd = r;
      else if (r.type === "Footer") footer = r;
    }
    if (!stream.done()) fail(`${path}: the streaming reader did not reach the end`);
    if (!dataEnd || dataEnd.dataSectionCrc === 0) fail(`${path}: no DataEnd record with a CRC`);
    if (!footer || footer.summaryCrc === 0) fail(`${path}: no footer with a summary CRC`);

    // 2. Indexed: the summary, then every message through the chunk and message indexes.
    const indexed = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    if (indexed.chunkIndexes.length === 0) fail(`${path}: no chunk index`);
    if (indexed.summaryOffsetsByOpcode.size === 0) fail(`${path}: no summary offsets`);
    // The summary's channels and schemas are the data section's.
    for (const [id, ch] of channels) {
      const s = indexed.channelsById.get(id);
      if (!s || s.topic !== ch.topic || s.schemaId !== ch.schemaId) fail(`${path}: channel ${id} differs in the summary`);
    }
    for (const ci of indexed.chunkIndexes) {
      if (ci.compression !== "zstd" && ci.compression !== "lz4") fail(`${path}: an uncompressed chunk`);
      if (ci.messageIndexOffsets.size === 0) fail(`${path}: a chunk without message indexes`);
    }
    const stats = indexed.statistics;
    if (!stats) fail(`${path}: no statistics`);
    const messages = [];
    for await (const m of indexed.readMessages({ validateCrcs: true })) messages.push(m);
    if (BigInt(messages.length) !== stats.messageCount) {
      fail(`${path}: the statistics count ${stats.messageCount} messages, the indexed reader read ${messages.length}`);
    }
    if (messages.length !== streamed.length) {
      fail(`${path}: the indexed reader read ${messages.length} messages, the streaming reader ${streamed.length}`);
    }
    for (const [id, n] of stats.channelMessageCounts) {
      const seen = messages.filter((m) => m.channelId === id).length;
      if (BigInt(seen) !== n) fail(`${path}: channel ${id}: statistics ${n} messages, read ${seen}`);
    }
    if (stats.chunkCount !== indexed.chunkIndexes.length) fail(`${path}: chunk count differs from the chunk indexes`);
    return { messages, channels: indexed.channelsById, schemas: indexed.schemasById, stats };
  } finally {
    await handle.close();
  }
}

function decoders(path, channels, schemas) {
  const out = new Map();
  for (const [id, ch] of channels) {
    if (ch.messageEncoding !== "cdr") fail(`${path}: channel ${ch.topic}: message encoding ${ch.messageEncoding}`);
    const schema = schemas.get(ch.schemaId);
    if (!schema) fail(`${path}: channel ${ch.topic}: no schema`);
    if (schema.encoding !== "omgidl") fail(`${path}: ${ch.topic}: schema encoding ${schema.encoding}`);
    const text = new TextDecoder().decode(schema.data);
    let reader;
    try {
      reader = new MessageReader(schema.name, parseIDL(text));
    } catch (e) {
      fail(`${path}: ${ch.topic}: the schema ${schema.name} does not parse: ${e.message}`);
    }
    out.set(id, { topic: ch.topic, type: schema.name, reader });
  }
  return out;
}

async function check(path, minPerTopic, topics) {
  const { messages, channels, schemas } = await readAll(path);
  const dec = decoders(path, channels, schemas);
  const perTopic = {};
  for (const { topic } of dec.values()) perTopic[topic] = 0;
  for (const m of messages) {
    const d = dec.get(m.channelId);
    let value;
    try {
      value = d.reader.readMessage(m.data);
    } catch (e) {
      fail(`${path}: ${d.topic} message ${m.sequence}: does not decode as ${d.type}: ${e.message}`);
    }
    if (typeof value.car_id !== "number" || value.car_id > 31) fail(`${path}: ${d.topic}: car_id ${value.car_id}`);
    if (typeof value.stamp_ns !== "bigint" || value.stamp_ns <= 0n) fail(`${path}: ${d.topic}: stamp_ns ${value.stamp_ns}`);
    if (d.type === "mpog::msg::VehicleState" && !Number.isFinite(value.px_m)) fail(`${path}: px_m ${value.px_m}`);
    perTopic[d.topic] += 1;
  }
  if (topics) {
    const have = Object.keys(perTopic).sort().join(",");
    if (have !== [...topics].sort().join(",")) fail(`${path}: channels ${have}, expected ${topics.join(",")}`);
  }
  for (const [topic, n] of Object.entries(perTopic)) {
    if (n < minPerTopic) fail(`${path}: ${topic}: ${n} messages, expected at least ${minPerTopic}`);
  }
  console.log(JSON.stringify({ file: path, messages: messages.length, per_topic: perTopic }));
}

async function sameSamples(a, b) {
  const key = (dec, m) => `${dec.get(m.channelId).topic} ${Buffer.from(m.data).toString("hex")}`;
  const ra = await readAll(a);
  const rb = await readAll(b);
  const da = decoders(a, ra.channels, ra.schemas);
  const db = decoders(b, rb.channels, rb.schemas);
  const inB = new Map();
  for (const m of rb.messages) {
    const k = key(db, m);
    inB.set(k, (inB.get(k) ?? 0) + 1);
  }
  let missing = 0;
  const missingPerTopic = {};
  let firstMissing;
  let lastMissing;
  ra.messages.forEach((m, i) => {
    const k = key(da, m);
    const n = inB.get(k) ?? 0;
    if (n === 0) {
      missing += 1;
      const topic = da.get(m.channelId).topic;
      missingPerTopic[topic] = (missingPerTopic[topic] ?? 0) + 1;
      firstMissing ??= i;
      lastMissing = i;
    } else {
      inB.set(k, n - 1);
    }
  });
  console.log(JSON.stringify({
    a: a, b: b, a_messages: ra.messages.length, b_messages: rb.messages.length, missing,
    missing_per_topic: missingPerTopic, first_missing: firstMissing, last_missing: lastMissing,
  }));
  if (missing > 0) fail(`${missing} of ${ra.messages.length} samples of ${a} are not in ${b}`);
}

const args = process.argv.slice(2);
try {
  if (args[0] === "--same-samples") {
    if (args.length !== 3) fail("usage: check.mjs --same-samples A B");
    await sameSamples(args[1], args[2]);
  } else {
    let minPerTopic = 1;
    let topics;
    const files = [];
    for (let i = 0; i < args.length; ++i) {
      if (args[i] === "--min-per-topic") minPerTopic = Number(args[++i]);
      else if (args[i] === "--topics") topics = args[++i].split(",");
      else files.push(args[i]);
    }
    if (files.length !== 1 || !Number.isInteger(minPerTopic)) fail("usage: check.mjs FILE [--min-per-topic N] [--topics T,...]");
    await check(files[0], minPerTopic, topics);
  }
} catch (e) {
  fail(e.stack ?? String(e));
}
