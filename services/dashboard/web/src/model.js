// SPDX-License-Identifier: Apache-2.0
// What the page knows, from the server's messages (docs/dashboard.md): no DOM, time passed in,
// so that `node --test` checks it as it is.

export const STALE_MS = 1000; // a card is greyed when its telemetry is older than this
const HISTORY_S = 30; // what the detail plots keep

export function newLab() {
  return { vehicles: new Map(), events: [], seq: 0, synced: false };
}

function vehicle(lab, name) {
  let v = lab.vehicles.get(name);
  if (!v) {
    v = { name, faults: {}, silent: false, stateAt: null, history: { t: [], vel: [[], [], []], nisT: [], nis: [], uT: [], u: [], cT: [], c: new Map() } };
    lab.vehicles.set(name, v);
  }
  return v;
}

// Drops the points older than `since` (the arrays are in time order).
function trim(times, arrays, since) {
  let drop = 0;
  while (drop < times.length && times[drop] < since) drop++;
  if (drop > 0) {
    times.splice(0, drop);
    for (const a of arrays) a.splice(0, drop);
  }
}

function applyEvent(lab, m) {
  const v = vehicle(lab, m.vehicle);
  switch (m.type) {
    case "fault": v.faults[`${m.data.kind}/${m.data.channel}`] = m.data; break;
    case "override": v.override = m.data; break;
    case "ack": v.ack = m.data; break;
    case "silence": v.silent = m.data.silent; break;
    case "capability": v.capability = m.data; break;
  }
  lab.events.push(m);
  if (lab.events.length > 500) lab.events.shift();
}

/// Applies one message at page time `now` (ms). Returns "resync" when an event is missing (the
/// page must reconnect for a new snapshot), "dropped" when the server dropped the page, else "".
export function apply(lab, m, now) {
  switch (m.type) {
    case "snapshot": {
      lab.vehicles.clear();
      for (const card of m.vehicles) {
        const v = vehicle(lab, card.vehicle);
        v.faults = card.faults || {};
        v.silent = !!card.silent;
        v.state = card.state;
        v.flew = !!card.flew;
        v.link = card.link;
        v.override = card.override;
        v.ack = card.ack;
        v.capability = card.capability;
        v.unbalance = card.unbalance;
        v.stateAt = card.age_ms == null ? null : now - card.age_ms;
      }
      lab.events = [];
      for (const e of m.events) {
        lab.events.push(e);
      }
      lab.seq = m.seq;
      lab.synced = true;
      return "";
    }
    case "dropped":
      lab.synced = false;
      return "dropped";
  }
  if (m.seq !== undefined) {
    if (!lab.synced || m.seq <= lab.seq) return ""; // before the snapshot, or already had
    if (m.seq !== lab.seq + 1) {
      lab.synced = false;
      return "resync";
    }
    lab.seq = m.seq;
    applyEvent(lab, m);
    return "";
  }
  const v = vehicle(lab, m.vehicle);
  const h = v.history;
  switch (m.type) {
    case "state":
      v.state = m.data;
      v.stateAt = now;
      v.flew = v.flew || m.data.flying;
      h.t.push(m.data.t_us / 1e6);
      for (let i = 0; i < 3; i++) h.vel[i].push(m.data.vel_mps[i]);
      trim(h.t, h.vel, m.data.t_us / 1e6 - HISTORY_S);
      break;
    case "link": v.link = m.data; break;
    case "unbalance": {
      v.unbalance = m.data;
      const mr = m.data.mr_mg_mm || [];
      while (h.u.length < mr.length) h.u.push(h.uT.map(() => null));
      h.uT.push(m.data.t_us / 1e6);
      h.u.forEach((series, i) => series.push(i < mr.length ? mr[i] : null));
      trim(h.uT, h.u, m.data.t_us / 1e6 - HISTORY_S);
      break;
    }
    case "cusum": {
      // One g and one h series per channel, aligned on the message times.
      const t = m.data.t_us / 1e6;
      if (h.cT.length > 0 && t < h.cT[h.cT.length - 1]) break; // a reboot's old time
      h.cT.push(t);
      for (const c of m.data.channels) {
        if (!h.c.has(c.channel)) h.c.set(c.channel, { g: h.cT.slice(0, -1).map(() => null), h: h.cT.slice(0, -1).map(() => null) });
      }
      for (const [name, series] of h.c) {
        const c = m.data.channels.find((x) => x.channel === name);
        series.g.push(c ? c.g : null);
        series.h.push(c ? c.h : null);
      }
      trim(h.cT, [...h.c.values()].flatMap((s) => [s.g, s.h]), t - HISTORY_S);
      break;
    }
    case "nis":
      for (let i = 0; i < m.data.t_us.length; i++) {
        h.nisT.push(m.data.t_us[i] / 1e6);
        h.nis.push(m.data.nis[i]);
      }
      if (h.nisT.length > 0) trim(h.nisT, [h.nis], h.nisT[h.nisT.length - 1] - HISTORY_S);
      break;
  }
  return "";
}

export function activeFaults(v) {
  return Object.values(v.faults).filter((f) => f.active);
}

/// The card's status word: SILENT exactly when the server's link deadline says so (as
/// `cfguard watch`), else the link, then the supervisor's phase.
export function status(v) {
  if (v.silent) return "SILENT";
  if (v.link && !v.link.connected) return "no-link";
  if (!v.state) return "no telemetry";
  // On the floor after a flight the supervisor says armed or ready; a person says landed.
  return !v.state.flying && v.flew && !v.state.tumbled ? "landed" : v.state.phase;
}

export function stale(v, now) {
  return v.stateAt == null || now - v.stateAt > STALE_MS;
}

export function describeFault(f) {
  if (f.detector === "operator") return `${f.kind}: asked by ${f.channel}`;
  const arl = f.arl0_s > 0 ? `, ARL₀ ${fmt(f.arl0_s)} s` : "";
  return `${f.kind}: ${f.detector} on ${f.channel}, ${fmt(f.statistic)} vs ${fmt(f.threshold)}${arl}`;
}

export function fmt(x) {
  if (typeof x !== "number" || !isFinite(x)) return String(x);
  const a = Math.abs(x);
  return a !== 0 && (a < 0.01 || a >= 1e5) ? x.toExponential(2) : String(Math.round(x * 100) / 100);
}

export function summary(lab, now) {
  let faulty = 0, silent = 0, acting = 0;
  for (const v of lab.vehicles.values()) {
    if (activeFaults(v).length > 0) faulty++;
    if (v.silent) silent++;
    if (v.override && v.override.action !== "none") acting++;
  }
  const n = lab.vehicles.size;
  return `${n} vehicle${n === 1 ? "" : "s"} · ${faulty} with faults · ${acting} with an action · ${silent} silent`;
}
