// Reads an MCAP file twice with @mcap/core, the format's reference TypeScript library: once record by
// record (McapStreamReader, CRCs validated: every record, chunks decompressed) and once through its
// summary (McapIndexedReader: the chunk indexes, message indexes and statistics). Prints one JSON
// object with what each saw; exits 1 with the reader's error if either refuses the file.
// Usage: node check_mcap.mjs FILE.mcap
import { McapStreamReader } from "@mcap/core";
import { readFileSync } from "node:fs";
import { decompressHandlers, indexedReader } from "./mcap_file.mjs";

const file = process.argv[2];
if (!file) {
  console.error("usage: node check_mcap.mjs FILE.mcap");
  process.exit(2);
}
const bytes = readFileSync(file);
try {
  const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  stream.append(bytes);
  const opcodes = {};
  const channels = new Map();
  const schemas = new Map();
  const counts = {};
  const firstData = {};
  let messages = 0;
  let header = null;
  for (let record; (record = stream.nextRecord()); ) {
    opcodes[record.type] = (opcodes[record.type] ?? 0) + 1;
    if (record.type === "Header") header = record;
    if (record.type === "Schema") schemas.set(record.id, record);
    if (record.type === "Channel") channels.set(record.id, record);
    if (record.type === "Message") {
      messages++;
      const topic = channels.get(record.channelId).topic;
      counts[topic] = (counts[topic] ?? 0) + 1;
      if (!(topic in firstData)) firstData[topic] = Buffer.from(record.data).toString("hex");
    }
  }
  if (!stream.done()) throw new Error("the stream reader did not reach the end of the file");

  const indexed = await indexedReader(bytes);
  const indexedCounts = {};
  let indexedMessages = 0;
  for await (const m of indexed.readMessages()) {
    indexedMessages++;
    const topic = indexed.channelsById.get(m.channelId).topic;
    indexedCounts[topic] = (indexedCounts[topic] ?? 0) + 1;
  }
  console.log(JSON.stringify({
    profile: header?.profile ?? null,
    library: header?.library ?? null,
    messages,
    counts,
    opcodes,
    firstData,
    schemas: [...schemas.values()].map((s) => ({ id: s.id, name: s.name, encoding: s.encoding, bytes: s.data.length })),
    channels: [...channels.values()].map((c) => ({ id: c.id, topic: c.topic, encoding: c.messageEncoding, schemaId: c.schemaId })),
    indexedMessages,
    indexedCounts,
    chunkIndexes: indexed.chunkIndexes.length,
    statisticsMessageCount: indexed.statistics ? Number(indexed.statistics.messageCount) : null,
  }));
} catch (error) {
  console.error(`@mcap/core refused ${file}: ${error?.message ?? error}`);
  process.exit(1);
}
