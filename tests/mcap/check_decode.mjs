// Decodes every message of an MCAP recording twice, with Foxglove's readers (nobody here wrote them):
// with its channel's omgidl schema (@foxglove/omgidl-parser + omgidl-serialization: what Foxglove
// shows) and with the generated ROS 2 .msg files of cdcr_msgs (@foxglove/rosmsg +
// rosmsg2-serialization: what a ROS 2 tool decodes). Every field must agree: names lower-cased (ROS 2
// names have no capitals), multi-dimensional arrays flattened row-major, a char[N] text as its bytes.
// Prints {"counts": {topic: n}, "problems": [...], "first": {topic: the first message as decoded with
// the IDL}}, problems empty when both agree on every field; exits 1 only if a reader refuses a schema
// or a message.
// Usage: node check_decode.mjs FILE.mcap MSG_DIR
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader as IdlReader } from "@foxglove/omgidl-serialization";
import { parse as parseMsg } from "@foxglove/rosmsg";
import { MessageReader as Ros2Reader } from "@foxglove/rosmsg2-serialization";
import { readFileSync, readdirSync } from "node:fs";
import path from "node:path";
import { indexedReader } from "./mcap_file.mjs";

const [file, msgDir] = process.argv.slice(2);
if (!file || !msgDir) {
  console.error("usage: node check_decode.mjs FILE.mcap MSG_DIR");
  process.exit(2);
}

// The .msg files, and one ROS 2 "full definition" per root type (the root, then each type it uses,
// as rosbag2 stores them).
const msgs = new Map(readdirSync(msgDir).filter((f) => f.endsWith(".msg"))
  .map((f) => [path.basename(f, ".msg"), readFileSync(path.join(msgDir, f), "utf8")]));
const qualify = new RegExp("^(" + [...msgs.keys()].join("|") + ")(\\[|\\s)", "gm");
function fullDefinition(root) {
  const order = [root];
  for (let i = 0; i < order.length; ++i)
    for (const line of msgs.get(order[i]).split("\n")) {
      const type = line.split("#")[0].trim().split(/\s+/)[0]?.replace(/\[.*\]$/, "");
      if (type && msgs.has(type) && !order.includes(type)) order.push(type);
    }
  return order.map((t, i) => (i === 0 ? "" : "=".repeat(80) + "\nMSG: cdcr_msgs/" + t + "\n") +
                             msgs.get(t).replace(qualify, "cdcr_msgs/$1$2")).join("\n");
}

function flat(value) {
  if (ArrayBuffer.isView(value)) return Array.from(value);
  if (Array.isArray(value)) return value.flatMap((v) => (Array.isArray(v) || ArrayBuffer.isView(v) ? flat(v) : [v]));
  return value;
}
// a: decoded with the IDL, b: with the .msg.
function compare(a, b, where, problems) {
  if (b === undefined) return void problems.push(`${where}: not in the .msg`);
  if (typeof a === "string") {   // an IDL char[N]: the .msg's uint8[N]
    const text = Buffer.from(flat(b) ?? []).toString("latin1").replace(/\0[\s\S]*$/, "");
    if (text !== a.replace(/\0[\s\S]*$/, "")) problems.push(`${where}: '${a}' vs '${text}'`);
    return;
  }
  if (a !== null && typeof a === "object" && !Array.isArray(a) && !ArrayBuffer.isView(a)) {
    if (b === null || typeof b !== "object") return void problems.push(`${where}: a struct vs ${b}`);
    const keys = Object.keys(a);
    if (keys.length !== Object.keys(b).length) problems.push(`${where}: ${keys.length} fields vs ${Object.keys(b).length}`);
    for (const k of keys) compare(a[k], b[k.toLowerCase()], `${where}.${k}`, problems);
    return;
  }
  const fa = flat(a), fb = flat(b);
  if (Array.isArray(fa)) {
    if (!Array.isArray(fb) || fa.length !== fb.length) return void problems.push(`${where}: ${fa.length} values vs ${fb?.length}`);
    fa.forEach((v, i) => compare(v, fb[i], `${where}[${i}]`, problems));
    return;
  }
  const same = fa === fb || (Number.isNaN(fa) && Number.isNaN(fb)) || (typeof fa === "bigint" || typeof fb === "bigint" ? String(fa) === String(fb) : false);
  if (!same) problems.push(`${where}: ${fa} vs ${fb}`);
}

try {
  const reader = await indexedReader(readFileSync(file));
  const readers = new Map();
  const counts = {};
  const first = {};
  const problems = [];
  for await (const m of reader.readMessages()) {
    const channel = reader.channelsById.get(m.channelId);
    const schema = reader.schemasById.get(channel.schemaId);
    if (!readers.has(schema.id)) {
      if (schema.encoding !== "omgidl") throw new Error(`schema ${schema.name} is ${schema.encoding}, not omgidl`);
      const type = schema.name.split("::").pop();
      if (!msgs.has(type)) throw new Error(`no ${type}.msg in ${msgDir} for the schema ${schema.name}`);
      readers.set(schema.id, {
        idl: new IdlReader(schema.name, parseIDL(new TextDecoder().decode(schema.data))),
        ros2: new Ros2Reader(parseMsg(fullDefinition(type), { ros2: true })),
      });
    }
    const { idl, ros2 } = readers.get(schema.id);
    const decoded = idl.readMessage(m.data);
    compare(decoded, ros2.readMessage(m.data), `${channel.topic}#${m.sequence}`, problems);
    first[channel.topic] ??= decoded;
    counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
    if (problems.length >= 20) break;
  }
  const plain = (key, value) => (typeof value === "bigint" ? value.toString()
                                 : ArrayBuffer.isView(value) ? Array.from(value, (v) => (typeof v === "bigint" ? v.toString() : v))
                                 : value);
  console.log(JSON.stringify({ counts, problems, first }, plain));
} catch (e) {
  console.error(String(e?.stack ?? e));
  process.exit(1);
}
