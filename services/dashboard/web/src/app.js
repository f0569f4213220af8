// SPDX-License-Identifier: Apache-2.0
// The page: cards, timeline and detail plots drawn from the model (model.js), kept live over
// /ws; operator requests posted to /api/operator after a confirmation.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import "./style.css";
import { activeFaults, apply, describeFault, newLab, stale, status, summary } from "./model.js";

const lab = newLab();
// What a test or a benchmark reads: every event with the page time it was painted.
const painted = [];
// and, for the benchmark, what arrived: bytes, frames, and each state's age when painted (from
// the gateway's reception of the sample, host clock).
const stateLatencyMs = [];
const dashboardLatencyMs = []; // and from the dashboard's reception of it
window.cfguard = { lab, painted, stateLatencyMs, dashboardLatencyMs, connects: 0, bytes: 0, frames: 0 };

const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
};

// ---- the connection -------------------------------------------------------------------------
let socket = null;
let retryMs = 250;
let waiting = []; // events received but not yet painted
let waitingStates = []; // and the gateway's reception times of the states among them

function connect() {
  const connection = $("connection");
  connection.textContent = "connecting";
  connection.className = "connection";
  socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  socket.onopen = () => {
    window.cfguard.connects++;
    retryMs = 250;
    connection.textContent = "live";
    connection.className = "connection live";
  };
  socket.onmessage = (e) => {
    const now = performance.now();
    window.cfguard.bytes += e.data.length;
    window.cfguard.frames++;
    for (const m of JSON.parse(e.data)) {
      const outcome = apply(lab, m, now);
      if (m.seq !== undefined && m.type !== "snapshot") waiting.push(m);
      else if (m.type === "state" && m.data.received_ns) waitingStates.push([m.data.received_ns, m.at_ns]);
      if (outcome === "resync" || outcome === "dropped") {
        connection.textContent = outcome === "dropped" ? "fell behind; reloading" : "resync";
        socket.close();
        return;
      }
    }
    schedule();
  };
  socket.onclose = () => {
    connection.textContent = "reconnecting";
    connection.className = "connection lost";
    setTimeout(connect, retryMs);
    retryMs = Math.min(retryMs * 2, 5000);
  };
}

// ---- operator requests ----------------------------------------------------------------------
async function request(action, vehicle) {
  const what = vehicle === "*" ? `${action} ALL vehicles` : `${action} ${vehicle}`;
  if (!window.confirm(`Really ${what}? The arbiter orders it with the vehicle's faults.`)) return;
  const res = await fetch("/api/operator", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ action, vehicle, who: $("who").value || "operator", confirm: true }),
  });
  const body = await res.json().catch(() => ({}));
  if (!res.ok) window.alert(`${what}: refused (${res.status}): ${body.error || ""}`);
}

// ---- drawing --------------------------------------------------------------------------------
// An event is painted at the next frame; telemetry alone at most 5 times a second (what a person
// reads, and what keeps 50 cards cheap to draw).
const TELEMETRY_PAINT_MS = 200;
let frame = null; // the next paint: an animation frame, or a timer before one
let lastPaint = 0;
function schedule() {
  const urgent = waiting.length > 0;
  if (frame && (frame.kind === "frame" || !urgent)) return;
  if (frame) clearTimeout(frame.id); // an event does not wait for telemetry's turn
  const wait = urgent ? 0 : Math.max(0, lastPaint + TELEMETRY_PAINT_MS - performance.now());
  frame = wait === 0
    ? { kind: "frame", id: requestAnimationFrame(render) }
    : { kind: "timer", id: setTimeout(() => { frame = { kind: "frame", id: requestAnimationFrame(render) }; }, wait) };
}

function age(v, now) {
  return v.stateAt == null ? "never" : `${((now - v.stateAt) / 1000).toFixed(1)} s ago`;
}

function card(v, now) {
  const faults = Object.values(v.faults);
  const active = activeFaults(v);
  const o = v.override;
  const s = v.state;
  const word = status(v);
  const classes = ["card"];
  if (active.length > 0) classes.push(active.some((f) => f.kind !== "station_lost" && f.kind !== "unbalance") ? "fault" : "alert");
  if (v.silent) classes.push("silent");
  if (stale(v, now)) classes.push("stale");
  const ageText = age(v, now);
  const quality = v.link && v.link.quality >= 0 ? `${Math.round(v.link.quality * 100)} %` : v.link ? (v.link.connected ? "up (UDP)" : "down") : "?";
  const operatorActive = active.some((f) => f.detector === "operator");
  return el("article", { class: classes.join(" "), "data-vehicle": v.name, "data-status": word },
    el("h3", {}, el("span", { class: "name" }, v.name),
      el("span", { class: `badge${v.silent ? " silent" : ""}`, "data-testid": "status" }, word)),
    el("dl", {},
      el("dt", {}, "position"), el("dd", {}, s ? `z ${s.pos_m[2].toFixed(2)} m at (${s.pos_m[0].toFixed(2)}, ${s.pos_m[1].toFixed(2)})` : "-"),
      el("dt", {}, "battery"), el("dd", {}, s ? `${s.vbat_v.toFixed(2)} V` : "-"),
      el("dt", {}, "link"), el("dd", {}, quality),
      el("dt", {}, "telemetry"), el("dd", { "data-testid": "age" }, ageText),
      el("dt", {}, "action"), el("dd", { "data-testid": "action" }, o ? `${o.action} (${o.phase})${o.reason ? ` for ${o.reason}` : ""}${o.rule ? ` by ${o.rule}` : ""}${v.ack ? `, ${v.ack.status} via ${v.ack.via}` : ""}` : "none")),
    el("ul", { class: "faults", "data-testid": "faults" },
      ...faults.map((f) => el("li", { class: f.active ? "active" : "cleared", "data-kind": f.kind, "data-channel": f.channel }, describeFault(f)))),
    el("div", { class: "actions" },
      el("button", { class: "danger", "data-request": "land" }, "Land"),
      el("button", { class: "danger", "data-request": "stop" }, "Stop"),
      ...(operatorActive ? [el("button", { "data-request": "release" }, "Release")] : [])));
}

function timelineEntry(m) {
  const d = m.data;
  let text;
  switch (m.type) {
    case "fault": text = `${d.active ? "fault" : "cleared"} ${describeFault(d)}`; break;
    case "override": text = `action ${d.action} (${d.reason || "no fault"}), phase ${d.phase}${d.shadow ? " [shadow]" : ""}`; break;
    case "ack": text = `override ${d.seq} ${d.status} via ${d.via}${d.detail ? `: ${d.detail}` : ""}`; break;
    case "silence": text = d.silent ? "SILENT: no link status within the deadline" : "heard again"; break;
    case "capability": text = `connected: ${d.device || "device"}, firmware ${d.firmware || "?"}, ${d.extension > 0 ? "extension" : "stock firmware"}`; break;
    default: text = m.type;
  }
  const t = d && d.t_us !== undefined ? `${(d.t_us / 1e6).toFixed(2)} s` : "";
  return el("li", { class: m.type, "data-seq": m.seq }, `#${m.seq} ${m.vehicle} ${t} ${text}`);
}

let detailName = null;
const plots = {};

function showDetail(name) {
  detailName = name;
  $("detail").hidden = false;
  $("detail-title").textContent = name;
  for (const p of Object.values(plots)) if (p && p.destroy) p.destroy();
  for (const k of Object.keys(plots)) delete plots[k];
  const width = Math.max(320, $("plot-nis").parentElement.clientWidth - 8);
  const opts = (series) => ({ width, height: 180, scales: { x: { time: false } }, series: [{ label: "t [s]" }, ...series] });
  plots.nis = new uPlot(opts([{ label: "NIS", stroke: "#b3261e", points: { show: false } }]), [[], []], $("plot-nis"));
  plots.vel = new uPlot(opts([{ label: "vx", stroke: "#0b57d0" }, { label: "vy", stroke: "#1b7f3b" }, { label: "vz", stroke: "#b36b00" }]), [[], [], [], []], $("plot-vel"));
  plots.unbalance = null;
  plots.cusum = null;
  plots.cusumChannels = "";
}

function drawDetail() {
  const v = detailName && lab.vehicles.get(detailName);
  if (!v) return;
  const h = v.history;
  plots.nis.setData([h.nisT, h.nis]);
  plots.vel.setData([h.t, ...h.vel]);
  const channels = [...h.c.keys()];
  if (channels.length > 0 && plots.cusumChannels !== channels.join(",")) {
    if (plots.cusum) plots.cusum.destroy();
    const colors = ["#b3261e", "#0b57d0", "#1b7f3b", "#b36b00"];
    plots.cusum = new uPlot({ width: plots.vel.width, height: 180, scales: { x: { time: false } }, series: [{ label: "t [s]" },
      ...channels.flatMap((name, i) => [{ label: `${name} g`, stroke: colors[i % 4] }, { label: `${name} h`, stroke: colors[i % 4], dash: [6, 4] }])] },
      [h.cT, ...channels.flatMap((name) => [h.c.get(name).g, h.c.get(name).h])], $("plot-cusum"));
    plots.cusumChannels = channels.join(",");
  } else if (plots.cusum) {
    plots.cusum.setData([h.cT, ...channels.flatMap((name) => [h.c.get(name).g, h.c.get(name).h])]);
  }
  if (h.u.length > 0 && !plots.unbalance) {
    const width = plots.vel.width;
    plots.unbalance = new uPlot({ width, height: 180, scales: { x: { time: false } }, series: [{ label: "t [s]" }, ...h.u.map((_, i) => ({ label: `propeller ${i + 1}`, stroke: ["#0b57d0", "#1b7f3b", "#b36b00", "#b3261e"][i % 4] }))] }, [h.uT, ...h.u], $("plot-unbalance"));
  } else if (plots.unbalance) {
    plots.unbalance.setData([h.uT, ...h.u]);
  }
}

// What a card shows but its age: a card is rebuilt only when that changes.
function signature(v, now) {
  const s = v.state;
  return JSON.stringify([status(v), stale(v, now), v.silent, v.faults, v.override, v.ack, v.link,
    s && [s.pos_m.map((x) => x.toFixed(2)), s.vbat_v.toFixed(2)]]);
}
const drawn = new Map(); // vehicle → { element, signature }
let drawnSeq = -1;
let drawnEvents = 0;

function render() {
  frame = null;
  const now = performance.now();
  lastPaint = now;
  $("summary").textContent = summary(lab, now);
  const cards = $("cards");
  for (const name of drawn.keys()) {
    if (!lab.vehicles.has(name)) {
      drawn.get(name).element.remove();
      drawn.delete(name);
    }
  }
  const names = [...lab.vehicles.keys()].sort();
  names.forEach((name, i) => {
    const v = lab.vehicles.get(name);
    const sig = signature(v, now);
    let d = drawn.get(name);
    if (!d || d.signature !== sig) {
      const element = card(v, now);
      if (d) d.element.replaceWith(element);
      d = { element, signature: sig };
      drawn.set(name, d);
    } else {
      d.element.querySelector('[data-testid="age"]').textContent = age(v, now);
    }
    if (cards.children[i] !== d.element) cards.insertBefore(d.element, cards.children[i] || null);
  });
  if (lab.seq !== drawnSeq || lab.events.length !== drawnEvents) {
    drawnSeq = lab.seq;
    drawnEvents = lab.events.length;
    $("timeline").replaceChildren(...lab.events.slice(-200).reverse().map(timelineEntry));
  }
  drawDetail();
  const paintedAt = Date.now();
  for (const m of waiting) painted.push({ seq: m.seq, type: m.type, vehicle: m.vehicle, at_ms: paintedAt, detected_ns: m.data && m.data.hops ? m.data.hops.detected_ns : 0 });
  waiting = [];
  if (painted.length > 5000) painted.splice(0, painted.length - 5000);
  for (const [gateway, dashboard] of waitingStates) {
    stateLatencyMs.push(paintedAt - gateway / 1e6);
    dashboardLatencyMs.push(paintedAt - dashboard / 1e6);
  }
  if (dashboardLatencyMs.length > 100000) dashboardLatencyMs.splice(0, dashboardLatencyMs.length - 100000);
  waitingStates = [];
  if (stateLatencyMs.length > 100000) stateLatencyMs.splice(0, stateLatencyMs.length - 100000);
}

$("land-all").addEventListener("click", () => request("land", "*"));
// One listener for every card: a card is rebuilt when what it shows changes, and a click must
// not be lost on the one it replaced.
$("cards").addEventListener("click", (e) => {
  const article = e.target.closest("article[data-vehicle]");
  if (!article) return;
  const button = e.target.closest("button[data-request]");
  if (button) request(button.dataset.request, article.dataset.vehicle);
  else if (e.target.closest("h3")) showDetail(article.dataset.vehicle);
});
$("detail-close").addEventListener("click", () => { $("detail").hidden = true; detailName = null; });
setInterval(schedule, 250); // ages and greying advance without messages too
connect();
