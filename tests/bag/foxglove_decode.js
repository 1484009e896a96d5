// Decode MCAP payloads with Foxglove's own ros2msg parser and CDR reader (tests/bag/test_msgdefs.py).
// Input (argv[2]): {"channels": [{"topic", "schemaName", "schema", "messages": [base64, ...]}]}.
// Output (stdout): {topic: {"decoded": [message, ...], "overrun": n} or {"error": text}}, where
// "overrun" counts payloads with more than CDR's 3 bytes of padding left after the message.
"use strict";
const fs = require("fs");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const request = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
const answer = {};
for (const channel of request.channels) {
  try {
    const reader = new MessageReader(parse(channel.schema, { ros2: true }));
    const decoded = [];
    let overrun = 0;
    for (const text of channel.messages) {
      const bytes = Buffer.from(text, "base64");
      decoded.push(reader.readMessage(bytes));
      if (bytes.length - reader.lastReadByteLength() > 3) overrun += 1;
    }
    answer[channel.topic] = { decoded, overrun };
  } catch (err) {
    answer[channel.topic] = { error: String((err && err.message) || err) };
  }
}
process.stdout.write(JSON.stringify(answer, (_key, value) => {
  if (typeof value === "bigint") return Number(value);
  if (ArrayBuffer.isView(value)) return Array.from(value);
  return value;
}));
