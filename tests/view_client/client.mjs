// An independent Foxglove WebSocket client for Parapose's live-view tests: Foxglove's own
// protocol client (@foxglove/ws-protocol) over `ws`, protobuf decoded by protobufjs from the
// schemas the server advertises (FileDescriptorSet), JSON parsed as JSON.
//
//   node client.mjs --url ws://127.0.0.1:PORT --mode MODE [--topics a,b] [--seconds S]
//
// MODE: `subscribe` (the topics given, or every advertised one with `--topics all`), `nothing`
// (connect, subscribe to none), `churn` (connect and disconnect at random for S seconds),
// `slow` (subscribe to everything, then stop reading the socket for S seconds).
// Prints one JSON object: per topic the count and the first and last decoded messages.
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

function argument(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1] : fallback;
}

const url = argument("url", "ws://127.0.0.1:8765");
const mode = argument("mode", "subscribe");
const topicsArg = argument("topics", "all");
const seconds = Number(argument("seconds", "3"));
const minCount = Number(argument("min-count", "1"));

function decoderOf(channel) {
  if (channel.encoding === "json") {
    const text = new TextDecoder();
    return (bytes) => JSON.parse(text.decode(bytes));
  }
  if (channel.encoding === "protobuf") {
    const set = Buffer.from(channel.schema, "base64");
    const root = protobuf.Root.fromDescriptor(set, { keepCase: true });
    const type = root.lookupType(channel.schemaName);
    return (bytes) => type.toObject(type.decode(bytes), { longs: Number, enums: String, defaults: true });
  }
  throw new Error(`unexpected encoding ${channel.encoding} on ${channel.topic}`);
}

// The Foxglove SDK's server names the protocol `foxglove.sdk.v1` (the ws-protocol spec's
// `foxglove.websocket.v1` messages, schemas inline); the client speaks those messages.
const SUBPROTOCOL = "foxglove.sdk.v1";

function connect() {
  const ws = new WebSocket(url, [SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  return { ws, client };
}

function sleep(ms) {
  return new Promise((resolve) => setTimeout(resolve, ms));
}

async function churn() {
  const deadline = Date.now() + seconds * 1000;
  let connections = 0;
  while (Date.now() < deadline) {
    const { ws, client } = connect();
    connections += 1;
    client.on("advertise", (channels) => {
      for (const channel of channels) {
        if (Math.random() < 0.5) client.subscribe(channel.id);
      }
    });
    client.on("error", () => {});
    await sleep(Math.random() * 150);
    if (Math.random() < 0.5) ws.terminate();
    else client.close();
  }
  return { mode, connections };
}

async function subscribe() {
  const { ws, client } = connect();
  const wanted = topicsArg === "all" ? null : new Set(topicsArg.split(","));
  const decoders = new Map();
  const topics = {};
  const errors = [];
  let advertised = [];
  const schemas = {};
  client.on("error", (error) => errors.push(String(error)));
  client.on("advertise", (channels) => {
    advertised = advertised.concat(channels.map((c) => c.topic));
    for (const c of channels) schemas[c.topic] = c.encoding === "json" ? JSON.parse(c.schema) : c.schemaName;
    if (mode === "nothing") return;
    for (const channel of channels) {
      if (wanted && !wanted.has(channel.topic)) continue;
      const subscription = client.subscribe(channel.id);
      decoders.set(subscription, { topic: channel.topic, decode: decoderOf(channel), schema: channel.schemaName });
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const entry = decoders.get(subscriptionId);
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    const message = entry.decode(bytes);
    const seen = (topics[entry.topic] ??= { schema: entry.schema, count: 0, first: message, last: message });
    seen.count += 1;
    seen.last = message;
  });
  await new Promise((resolve, reject) => {
    ws.once("open", resolve);
    ws.once("error", reject);
  });
  if (mode === "slow") {
    await sleep(300);
    ws._socket.pause();
    await sleep(seconds * 1000);
    ws._socket.resume();
    await sleep(300);
  } else {
    const deadline = Date.now() + seconds * 1000;
    while (Date.now() < deadline) {
      await sleep(50);
      const target = wanted ? [...wanted] : advertised;
      if (mode !== "nothing" && target.length > 0 && target.every((t) => (topics[t]?.count ?? 0) >= minCount)) break;
    }
  }
  client.close();
  return { mode, advertised, schemas, topics, errors };
}

const result = mode === "churn" ? await churn() : await subscribe();
process.stdout.write(JSON.stringify(result) + "\n");
process.exit(0);
