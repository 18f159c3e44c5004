// Opens ridesim MCAP files the way Foxglove does: @mcap/core McapIndexedReader (indexed open,
// chunk indexes and channels present), then one full readMessages pass with CRC validation,
// decoding every message as Foxglove does: JSON with JSON.parse, CDR (ros2msg schemas) with
// @foxglove/rosmsg (the schema text) and @foxglove/rosmsg2-serialization; every number finite,
// the timestamp of each signal message equal to its log time.
// `node validate.mjs --same A.mcap B.mcap`: the same drive recorded in CDR and in JSON decodes
// to the same messages (every field's value, timestamps as {sec, nanosec} / {sec, nsec}).
// Also exports the official Foxglove JSON Schemas (npm @foxglove/schemas, export jsonschema) to
// a folder for validate.py: `node validate.mjs --export-schemas DIR`.
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import * as schemas from "@foxglove/schemas/jsonschema.js";
import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { open, writeFile, mkdir } from "node:fs/promises";

function finite(v, path) {
  if (typeof v === "number" && !Number.isFinite(v)) throw new Error(`non-finite ${v} at ${path}`);
  if (v === null) throw new Error(`null at ${path}`);
  if (typeof v === "object" && !ArrayBuffer.isView(v)) {
    for (const [k, x] of Object.entries(v)) finite(x, `${path}.${k}`);
  }
}

const args = process.argv.slice(2);
if (args[0] === "--export-schemas") {
  await mkdir(args[1], { recursive: true });
  for (const name of ["FrameTransforms", "SceneUpdate"]) {
    await writeFile(`${args[1]}/${name}.json`, JSON.stringify(schemas[name]));
  }
  console.log(`exported Foxglove schemas to ${args[1]}`);
  process.exit(0);
}
const decompressHandlers = await loadDecompressHandlers();

/// Every message of a file decoded: [topic, logTime, object] in file order.
async function decodeAll(path) {
  const fh = await open(path, "r");
  try {
    const r = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(fh), decompressHandlers });
    const readers = new Map();
    for (const [id, ch] of r.channelsById) {
      if (ch.messageEncoding === "cdr") {
        const schema = r.schemasById.get(ch.schemaId);
        readers.set(id, new MessageReader(parseMessageDefinition(new TextDecoder().decode(schema.data), { ros2: true })));
      }
    }
    const out = [];
    for await (const m of r.readMessages({ validateCrcs: true })) {
      const reader = readers.get(m.channelId);
      const msg = reader ? reader.readMessage(m.data) : JSON.parse(new TextDecoder().decode(m.data));
      if (reader) msg.timestamp = { sec: msg.timestamp.sec, nsec: msg.timestamp.nanosec };
      out.push([r.channelsById.get(m.channelId).topic, m.logTime, msg]);
    }
    return out;
  } finally {
    await fh.close();
  }
}

if (args[0] === "--same") {
  const [a, b] = [await decodeAll(args[1]), await decodeAll(args[2])];
  if (a.length !== b.length) throw new Error(`${a.length} messages against ${b.length}`);
  let compared = 0;
  for (let i = 0; i < a.length; i++) {
    const [[ta, la, ma], [tb, lb, mb]] = [a[i], b[i]];
    if (ta !== tb || la !== lb) throw new Error(`message ${i}: ${ta}@${la} against ${tb}@${lb}`);
    const keys = Object.keys(ma).sort();
    if (JSON.stringify(keys) !== JSON.stringify(Object.keys(mb).sort())) {
      throw new Error(`${ta}@${la}: fields ${keys} against ${Object.keys(mb).sort()}`);
    }
    for (const k of keys) {
      if (JSON.stringify(ma[k]) !== JSON.stringify(mb[k])) {
        throw new Error(`${ta}@${la}: ${k} = ${JSON.stringify(ma[k])} against ${JSON.stringify(mb[k])}`);
      }
    }
    compared++;
  }
  console.log(`@mcap/core + @foxglove/rosmsg2-serialization: ${args[1]} and ${args[2]} decode to the same ${compared} messages`);
  process.exit(0);
}
let failed = 0;
for (const path of args) {
  const fh = await open(path, "r");
  try {
    const r = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(fh), decompressHandlers });
    if (r.chunkIndexes.length === 0 || r.channelsById.size === 0) {
      throw new Error("Foxglove would treat this file as unindexed");
    }
    const readers = new Map();
    for (const [id, ch] of r.channelsById) {
      if (ch.messageEncoding !== "cdr") continue;
      const schema = r.schemasById.get(ch.schemaId);
      if (schema?.encoding !== "ros2msg") throw new Error(`${ch.topic}: CDR without a ros2msg schema`);
      const defs = parseMessageDefinition(new TextDecoder().decode(schema.data), { ros2: true });
      readers.set(id, new MessageReader(defs));
    }
    let n = 0;
    let cdr = 0;
    let last = 0n;
    for await (const m of r.readMessages({ validateCrcs: true })) {
      if (m.logTime < last || m.logTime === 0n) throw new Error(`bad log time ${m.logTime}`);
      last = m.logTime;
      const reader = readers.get(m.channelId);
      const msg = reader ? reader.readMessage(m.data) : JSON.parse(new TextDecoder().decode(m.data));
      finite(msg, r.channelsById.get(m.channelId).topic);
      if (reader) {
        const t = BigInt(msg.timestamp.sec) * 1000000000n + BigInt(msg.timestamp.nanosec);
        if (t !== m.logTime) throw new Error(`CDR timestamp ${t} != log time ${m.logTime}`);
        if (!(typeof msg.tire_load_n === "number" || typeof msg.heave_m === "number")) {
          throw new Error(`CDR message without its signals: ${JSON.stringify(msg)}`);
        }
        cdr++;
      }
      n++;
    }
    const stats = r.statistics;
    if (!stats || stats.messageCount !== BigInt(n)) throw new Error(`statistics ${stats?.messageCount} != ${n}`);
    const meta = [];
    for await (const md of r.readMetadata({})) meta.push(md.name);
    const att = [];
    for await (const a of r.readAttachments({ validateCrcs: true })) att.push(a.name);
    console.log(`@mcap/core: ${path}: OK, indexed, ${r.chunkIndexes.length} chunks, ${r.channelsById.size} channels, ${n} messages (${cdr} CDR), metadata [${meta}], attachments [${att}], library ${JSON.stringify(r.header.library)}`);
  } catch (e) {
    console.error(`@mcap/core: ${path}: FAILED: ${e.message}`);
    failed++;
  } finally {
    await fh.close();
  }
}
process.exit(failed ? 1 : 0);
