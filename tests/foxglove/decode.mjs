// Parses ros2msg schemas with Foxglove's parser (`@foxglove/rosmsg`, `parse(text,
// {ros2: true})`, what Foxglove and Lichtblick run on every schema of an MCAP file) and
// decodes CDR messages with Foxglove's reader (`@foxglove/rosmsg2-serialization`).
//
// Usage: node decode.mjs INPUT.json > OUTPUT.json
//
// INPUT: {"schemas": [{"name": "pkg/msg/Type", "text": "..."}],
//         "messages": [{"schema": "pkg/msg/Type", "data": "<base64 CDR>"}]}
// OUTPUT: {"schemas": [{"name", "error" | null, "types": [type names]}],
//          "messages": [{"error" | null, "value", "read_bytes", "trailing"}]}
// Values are plain JSON: bigints and non-finite floats as strings ("123", "NaN"),
// typed arrays as arrays. A failure is reported per schema or message, never thrown,
// so that the caller names every one that fails.

import { readFileSync } from "node:fs";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

function plain(v) {
  if (typeof v === "bigint") return v.toString();
  if (typeof v === "number") return Number.isFinite(v) ? v : String(v);
  if (ArrayBuffer.isView(v)) return Array.from(v, plain);
  if (Array.isArray(v)) return v.map(plain);
  if (v !== null && typeof v === "object") {
    const o = {};
    for (const [k, x] of Object.entries(v)) o[k] = plain(x);
    return o;
  }
  return v;
}

const input = JSON.parse(readFileSync(process.argv[2], "utf8"));
const readers = new Map();
const schemas = input.schemas.map(({ name, text }) => {
  try {
    const defs = parse(text, { ros2: true });
    readers.set(name, new MessageReader(defs));
    return { name, error: null, types: defs.map((d) => d.name ?? "") };
  } catch (e) {
    return { name, error: String(e?.message ?? e), types: [] };
  }
});
const messages = input.messages.map(({ schema, data }) => {
  const reader = readers.get(schema);
  if (reader === undefined) return { error: `schema ${schema} did not parse`, value: null };
  const bytes = Buffer.from(data, "base64");
  try {
    const value = reader.readMessage(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.length));
    return {
      error: null,
      value: plain(value),
      read_bytes: reader.lastReadByteLength(),
      trailing: reader.lastReadHadTrailingBytes(),
    };
  } catch (e) {
    return { error: String(e?.message ?? e), value: null };
  }
});
process.stdout.write(JSON.stringify({ schemas, messages }));
