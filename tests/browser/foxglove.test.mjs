// SPDX-License-Identifier: Apache-2.0
// A Foxglove client (the npm package @foxglove/ws-protocol, over the npm package ws) against
// cfguard-dashboard --foxglove-port while the demo lab runs (dashboard_test.sh): it subscribes
// to every channel, validates every payload against its channel's advertised JSON Schema (ajv),
// and waits for the noisy vehicle's run_test fault.
// node foxglove.test.mjs URL NODE_MODULES SECONDS
import { createRequire } from "node:module";
import { join, resolve } from "node:path";

const [url, nodeModules, seconds] = process.argv.slice(2);
const require = createRequire(join(resolve(nodeModules), "resolver.js"));
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const Ajv2020 = require("ajv/dist/2020").default;

const t0 = Date.now();
const log = (text) => console.log(`${((Date.now() - t0) / 1000).toFixed(1).padStart(5)} s  foxglove: ${text}`);
const ajv = new Ajv2020({ allErrors: true });
const channels = new Map(); // subscription id → { topic, validate }
const counts = new Map();
let invalid = 0;
let fault = null;

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const done = new Promise((resolveDone, reject) => {
  const timer = setTimeout(() => reject(new Error(`no run_test fault of noisy within ${seconds} s`)), Number(seconds) * 1000);
  client.on("error", (e) => reject(e));
  client.on("serverInfo", (info) => log(`server ${info.name}`));
  client.on("status", (s) => log(`status ${s.level}: ${s.message}`));
  client.on("advertise", (list) => {
    for (const c of list) {
      if (c.encoding !== "json" || c.schemaEncoding !== "jsonschema") {
        reject(new Error(`channel ${c.topic}: encoding ${c.encoding}, schema ${c.schemaEncoding}`));
      }
      const validate = ajv.compile(JSON.parse(c.schema));
      channels.set(client.subscribe(c.id), { topic: c.topic, validate });
    }
    log(`subscribed to ${list.map((c) => c.topic).join(", ")}`);
  });
  client.on("message", ({ subscriptionId, data }) => {
    const { topic, validate } = channels.get(subscriptionId);
    const sample = JSON.parse(new TextDecoder().decode(data));
    counts.set(topic, (counts.get(topic) || 0) + 1);
    if (!validate(sample)) {
      invalid++;
      if (invalid <= 3) log(`INVALID on ${topic}: ${ajv.errorsText(validate.errors)} in ${JSON.stringify(sample)}`);
    }
    if (topic === "cfguard/fault/event" && sample.vehicle === "noisy" && sample.kind === "run_test" && sample.active) {
      fault = sample;
      clearTimeout(timer);
      // A little longer, for the override and ack that follow.
      setTimeout(resolveDone, 1500);
    }
  });
});
let failed = false;
try {
  await done;
  const seen = [...counts].map(([t, n]) => `${t} ${n}`).join(", ");
  log(`messages: ${seen}`);
  const check = (ok, text) => { if (!ok) throw new Error(text); log(`ok    ${text}`); };
  check(fault.detector === "residual" && fault.statistic > fault.threshold,
    `noisy's run_test fault: ${fault.detector} on ${fault.channel}, ${fault.statistic} > ${fault.threshold}`);
  check(invalid === 0, `every payload validates against its channel's schema (${[...counts.values()].reduce((a, b) => a + b, 0)} messages)`);
  for (const topic of ["cfguard/telemetry/state", "cfguard/telemetry/link", "cfguard/override/command", "cfguard/override/ack"]) {
    check((counts.get(topic) || 0) > 0, `messages on ${topic}`);
  }
} catch (e) {
  failed = true;
  console.error(`FAIL: foxglove: ${e.message}`);
} finally {
  client.close();
}
process.exit(failed ? 1 : 0);
