// Reads a clutch recording the way Foxglove does: @mcap/core's indexed reader (chunk and
// message indexes, zstd), and each message decoded by protobufjs from the FileDescriptorSet
// in its schema record. Checks that every channel decodes, that the message counts match
// the file's statistics, that times agree with the log times, and prints a sample of each.
//
//   node read.mjs recording.mcap
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { open } from "node:fs/promises";
import zstd from "@foxglove/wasm-zstd";
import protobufjs from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const EPOCH_NS = 1767225600000000000n;
const fail = (why) => {
  console.error(`foxglove check: ${why}`);
  process.exit(1);
};

await zstd.isLoaded;
const handle = await open(process.argv[2], "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: { zstd: (buf, size) => zstd.decompress(buf, Number(size)) },
});
const types = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (ch.messageEncoding !== "protobuf" || schema?.encoding !== "protobuf") {
    fail(`${ch.topic}: encoding ${ch.messageEncoding} / ${schema?.encoding}`);
  }
  const root = protobufjs.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(schema.data));
  types.set(id, root.lookupType(schema.name));
}
const counts = new Map();
const samples = new Map();
for await (const m of reader.readMessages()) {
  const type = types.get(m.channelId);
  const msg = type.toObject(type.decode(m.data), { enums: String });
  const topic = reader.channelsById.get(m.channelId).topic;
  counts.set(topic, (counts.get(topic) ?? 0) + 1);
  if (m.logTime !== EPOCH_NS + BigInt(Math.round(msg.t * 1e9))) fail(`${topic}: t ${msg.t} vs log time ${m.logTime}`);
  if (topic.startsWith("/estimate/") && !["ok", "duty_clamped", "duty_non_finite", "reanchored", "rejected_jump",
      "rejected_out_of_range", "rejected_non_finite", "stale", "fault"].includes(msg.status)) {
    fail(`${topic}: status ${msg.status}`);
  }
  if (counts.get(topic) === 1000) samples.set(topic, msg);
}
for (const [id, n] of reader.statistics.channelMessageCounts) {
  const topic = reader.channelsById.get(id).topic;
  if (BigInt(counts.get(topic) ?? 0) !== n) fail(`${topic}: read ${counts.get(topic)}, statistics ${n}`);
}
for (const [topic, n] of counts) console.log(`${topic}: ${n} messages, e.g. ${JSON.stringify(samples.get(topic))}`);
await handle.close();
