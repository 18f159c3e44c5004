// Opens ridesim MCAP files the way Foxglove does: @mcap/core McapIndexedReader (indexed open,
// chunk indexes and channels present), then one full readMessages pass with CRC validation.
// Also exports the official Foxglove JSON Schemas (npm @foxglove/schemas, export jsonschema) to
// a folder for validate.py: `node validate.mjs --export-schemas DIR`.
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import * as schemas from "@foxglove/schemas/jsonschema.js";
import { open, writeFile, mkdir } from "node:fs/promises";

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
let failed = 0;
for (const path of args) {
  const fh = await open(path, "r");
  try {
    const r = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(fh), decompressHandlers });
    if (r.chunkIndexes.length === 0 || r.channelsById.size === 0) {
      throw new Error("Foxglove would treat this file as unindexed");
    }
    let n = 0;
    let last = 0n;
    for await (const m of r.readMessages({ validateCrcs: true })) {
      if (m.logTime < last || m.logTime === 0n) throw new Error(`bad log time ${m.logTime}`);
      last = m.logTime;
      JSON.parse(new TextDecoder().decode(m.data));
      n++;
    }
    const stats = r.statistics;
    if (!stats || stats.messageCount !== BigInt(n)) throw new Error(`statistics ${stats?.messageCount} != ${n}`);
    const meta = [];
    for await (const md of r.readMetadata({})) meta.push(md.name);
    const att = [];
    for await (const a of r.readAttachments({ validateCrcs: true })) att.push(a.name);
    console.log(`@mcap/core: ${path}: OK, indexed, ${r.chunkIndexes.length} chunks, ${r.channelsById.size} channels, ${n} messages, metadata [${meta}], attachments [${att}], library ${JSON.stringify(r.header.library)}`);
  } catch (e) {
    console.error(`@mcap/core: ${path}: FAILED: ${e.message}`);
    failed++;
  } finally {
    await fh.close();
  }
}
process.exit(failed ? 1 : 0);
