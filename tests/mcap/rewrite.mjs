// Rewrites an MCAP file with the official MCAP writer (@mcap/core's McapWriter; chunked,
// uncompressed, with its own indexes and summary), copying every schema, channel and message:
//   node rewrite.mjs IN OUT                  the same content, another writer (play must take it)
//   node rewrite.mjs IN OUT --wrong-schema   VehicleState's schema text altered (one field's type),
//                                            messages untouched: a file of another schema
// Exit 0 when OUT was written; 1 otherwise.
import { open } from "node:fs/promises";
import { McapIndexedReader, McapWriter } from "@mcap/core";
import { FileHandleReadable, FileHandleWritable } from "@mcap/nodejs";
import { decompress as zstdDecompress } from "fzstd";

const [inPath, outPath, flag] = process.argv.slice(2);
if (!inPath || !outPath || (flag && flag !== "--wrong-schema")) {
  process.stderr.write("usage: rewrite.mjs IN OUT [--wrong-schema]\n");
  process.exit(1);
}
const input = await open(inPath, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(input),
  decompressHandlers: { zstd: (data) => zstdDecompress(data) },
});
const output = await open(outPath, "w");
const writer = new McapWriter({ writable: new FileHandleWritable(output) });
await writer.start({ profile: "", library: "rewrite.mjs (@mcap/core)" });
const schemaIds = new Map();
for (const [id, s] of reader.schemasById) {
  let data = s.data;
  if (flag && s.name === "mpog::msg::VehicleState") {
    const text = new TextDecoder().decode(s.data);
    const altered = text.replace("double px_m;", "float px_m;");
    if (altered === text) {
      process.stderr.write("rewrite.mjs: VehicleState's schema has no 'double px_m;'\n");
      process.exit(1);
    }
    data = new TextEncoder().encode(altered);
  }
  schemaIds.set(id, await writer.registerSchema({ name: s.name, encoding: s.encoding, data }));
}
const channelIds = new Map();
for (const [id, c] of reader.channelsById) {
  channelIds.set(id, await writer.registerChannel({
    topic: c.topic, messageEncoding: c.messageEncoding, schemaId: schemaIds.get(c.schemaId),
    metadata: c.metadata,
  }));
}
for await (const m of reader.readMessages()) {
  await writer.addMessage({ ...m, channelId: channelIds.get(m.channelId) });
}
await writer.end();
await output.close();
await input.close();
