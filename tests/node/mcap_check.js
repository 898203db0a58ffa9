// Reads an MCAP file with the reference reader, @mcap/core (the library Foxglove opens files with), and prints
// one JSON line: whether it opened indexed, the library that wrote it, its CRCs, its channels with their
// schemas, message counts per topic, whether log times are in order, and whether each foxglove.* schema is
// the one @foxglove/schemas publishes. `--stream` reads the file as a stream instead (a file cut short has no summary to index).
// Run by tests/session_log_test.cpp with NODE_PATH at the npm cache tools/install-deps fills.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { crc32 } = require("@foxglove/crc");
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");

const args = process.argv.slice(2);
const stream = args[0] === "--stream";
const path = stream ? args[1] : args[0];
const bytes = fs.readFileSync(path);
const out = { indexed: false, topics: {}, schemas: {}, errors: [] };

function checkSchema(name, encoding, data) {
  out.schemas[name] = encoding;
  if (encoding !== "jsonschema") out.errors.push(`${name}: encoding ${encoding}`);
  const text = new TextDecoder().decode(data);
  let parsed;
  try {
    parsed = JSON.parse(text);
  } catch (e) {
    out.errors.push(`${name}: schema is not JSON`);
    return;
  }
  if (name.startsWith("foxglove.")) {
    const published = foxgloveSchemas[name.slice("foxglove.".length)];
    if (!published) out.errors.push(`${name}: not in @foxglove/schemas`);
    else if (JSON.stringify(published) !== JSON.stringify(parsed))
      out.errors.push(`${name}: differs from @foxglove/schemas`);
  }
  return parsed;
}

// The JSON Schema keywords @foxglove/schemas uses: type, properties, required, items, oneOf of consts.
function validate(schema, value, where) {
  if (!schema) return;
  const problems = [];
  const type = schema.type;
  const is = {
    object: (v) => v !== null && typeof v === "object" && !Array.isArray(v),
    array: Array.isArray,
    string: (v) => typeof v === "string",
    number: (v) => typeof v === "number",
    integer: Number.isInteger,
    boolean: (v) => typeof v === "boolean",
  };
  if (type && is[type] && !is[type](value)) return [`${where}: not ${type}`];
  if (schema.oneOf && schema.oneOf.every((o) => "const" in o) && !schema.oneOf.some((o) => o.const === value))
    return [`${where}: ${value} not one of the enumeration`];
  if (type === "object") {
    for (const key of schema.required || []) if (!(key in value)) problems.push(`${where}: lacks '${key}'`);
    for (const [key, sub] of Object.entries(schema.properties || {}))
      if (key in value) problems.push(...(validate(sub, value[key], `${where}.${key}`) || []));
  }
  if (type === "array") value.forEach((v, i) => problems.push(...(validate(schema.items, v, `${where}[${i}]`) || [])));
  return problems;
}

function checkMessage(topic, schema, data) {
  const entry = (out.topics[topic] ??= { messages: 0, invalid: 0, first: null });
  ++entry.messages;
  let message;
  try {
    message = JSON.parse(new TextDecoder().decode(data));
  } catch (e) {
    out.errors.push(`${topic}: message is not JSON`);
    return;
  }
  const shown = typeof message.data === "string" ? { ...message, data: `${message.data.length} base64 chars` } : message;
  if (entry.first === null) entry.first = shown;
  entry.last = shown;
  const problems = validate(schema, message, topic) || [];
  if (problems.length && entry.invalid++ === 0) out.errors.push(...problems.slice(0, 3));
}

async function indexed() {
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  const reader = await McapIndexedReader.Initialize({ readable }); // throws "File is not indexed"
  out.indexed = true;
  out.library = reader.header.library; // the writer's name and version (the Header record)
  out.chunks = reader.chunkIndexes.length;
  out.statistics_messages = Number(reader.statistics?.messageCount ?? -1);
  // The data section's CRC (Data End): the indexed reader does not check it, so check it here.
  const dataEnd = Number(reader.footer.summaryStart) - 13;
  const stored = bytes.readUInt32LE(dataEnd + 9);
  out.data_crc_ok = bytes[dataEnd] === 0x0f && stored !== 0 && crc32(bytes.subarray(0, dataEnd)) === stored;
  const parsedSchemas = new Map();
  for (const [id, s] of reader.schemasById) parsedSchemas.set(id, checkSchema(s.name, s.encoding, s.data));
  out.channels = {};
  for (const [, c] of reader.channelsById) {
    const schema = reader.schemasById.get(c.schemaId);
    out.channels[c.topic] = schema ? schema.name : null;
    if (!schema) out.errors.push(`${c.topic}: no schema`);
    if (c.messageEncoding !== "json") out.errors.push(`${c.topic}: encoding ${c.messageEncoding}`);
  }
  let last = -1n;
  out.in_order = true;
  // validateCrcs: every chunk's CRC is checked as it is read (throws on a mismatch).
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    if (m.logTime < last) out.in_order = false;
    last = m.logTime;
    const c = reader.channelsById.get(m.channelId);
    checkMessage(c.topic, parsedSchemas.get(c.schemaId), m.data);
  }
  out.crcs_ok = true; // the summary CRC is checked by Initialize, the chunks' by readMessages
}

function streamed() {
  const reader = new McapStreamReader({ validateCrcs: true });
  reader.append(bytes);
  const channels = new Map(), schemas = new Map();
  let last = -1n;
  out.in_order = true;
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Header") out.library = record.library;
    if (record.type === "Schema") schemas.set(record.id, checkSchema(record.name, record.encoding, record.data));
    if (record.type === "Channel") channels.set(record.id, record);
    if (record.type === "Message") {
      if (record.logTime < last) out.in_order = false;
      last = record.logTime;
      const c = channels.get(record.channelId);
      checkMessage(c.topic, schemas.get(c.schemaId), record.data);
    }
  }
  out.complete = reader.done();
}

(stream ? Promise.resolve().then(streamed) : indexed())
  .catch((e) => out.errors.push(String(e.message || e)))
  .finally(() => {
    process.stdout.write(JSON.stringify(out) + "\n");
  });
