// SPDX-License-Identifier: Apache-2.0
// Drives the dashboard page in headless Chromium while the demo lab runs (dashboard_test.sh).
// node dashboard.test.mjs URL NODE_MODULES ARTEFACT_DIR FAULTS_JSONL
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { join, resolve } from "node:path";

const [url, nodeModules, artefacts, faultsFile] = process.argv.slice(2);
const { chromium } = createRequire(join(resolve(nodeModules), "resolver.js"))("playwright-core");

const t0 = Date.now();
const log = (text) => console.log(`${((Date.now() - t0) / 1000).toFixed(1).padStart(5)} s  ${text}`);
function check(ok, text) {
  if (!ok) throw new Error(text);
  log(`ok    ${text}`);
}

// The fault events on DDS, as `cfguard echo fault` printed them.
function witnessed(vehicle, kind) {
  return readFileSync(faultsFile, "utf8").split("\n").filter(Boolean).map((l) => JSON.parse(l))
    .filter((f) => f.vehicle === vehicle && f.kind === kind && f.active);
}

log("launching Chromium");
const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  // As root, without a sandbox; none of Chromium's own network traffic (the machine is closed).
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const errors = [];
let failed = false;
const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
try {
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("dialog", (d) => d.accept()); // the operator confirms
  // Started before the lab, so that Chromium's start is not in the race with the first fault:
  // the page opens as soon as the dashboard answers.
  const deadline = Date.now() + 30000;
  for (;;) {
    const up = await fetch(url).then((r) => r.ok, () => false);
    if (up) break;
    if (Date.now() > deadline) throw new Error(`${url} did not answer within 30 s`);
    await new Promise((r) => setTimeout(r, 100));
  }
  await page.goto(url);
  await page.waitForFunction(() => window.cfguard && window.cfguard.lab.synced, null, { timeout: 10000 });
  log("the page is open");
  const early = await page.evaluate(() => window.cfguard.lab.events
    .filter((e) => e.type === "fault" && e.data.active && (e.data.kind === "run_test" || e.data.kind === "scalar_freq"))
    .map((e) => `${e.vehicle} ${e.data.kind} at ${(e.data.t_us / 1e6).toFixed(2)} s`));
  check(early.length === 0, `the page is live before the injected faults${early.length ? ` (already: ${early.join(", ")})` : ""}`);
  // The nominal vehicle, watched from then on (again after a reload): its status word and
  // active faults every 100 ms.
  const watchNominal = () => page.evaluate(() => {
    window.nominalSeen = { statuses: new Set(), faults: new Set(), samples: 0 };
    setInterval(() => {
      const c = document.querySelector('article[data-vehicle="nominal"]');
      if (!c) return;
      window.nominalSeen.samples++;
      window.nominalSeen.statuses.add(c.dataset.status);
      for (const li of c.querySelectorAll("li.active")) window.nominalSeen.faults.add(li.dataset.kind);
    }, 100);
  });

  // The three vehicles' cards, with their names.
  const names = ["dark", "noisy", "nominal"];
  await page.waitForFunction((n) => n.every((v) => document.querySelector(`article[data-vehicle="${v}"]`)), names, { timeout: 20000 });
  const shown = await page.$$eval("article.card h3 .name", (els) => els.map((e) => e.textContent).sort());
  check(JSON.stringify(shown) === JSON.stringify(names), `three cards named ${shown.join(", ")}`);

  await watchNominal();

  // A fault on the card within 2 s of its event on DDS (the detector's decision, host time),
  // with its cause: the same event the DDS witness received.
  async function faultShown(vehicle, kind, detector) {
    const selector = `article[data-vehicle="${vehicle}"] li.active[data-kind="${kind}"]`;
    await page.waitForSelector(selector, { timeout: 50000 });
    const text = await page.textContent(selector);
    const p = await page.evaluate(([v, k]) => {
      const events = new Map(window.cfguard.lab.events.map((e) => [e.seq, e]));
      const hit = window.cfguard.painted.find((x) => x.vehicle === v && x.type === "fault" &&
        events.get(x.seq)?.data.kind === k && events.get(x.seq)?.data.active);
      return hit ? { ...hit, data: events.get(hit.seq).data } : null;
    }, [vehicle, kind]);
    check(p !== null, `${vehicle}: ${kind} painted as it came ("${text}")`);
    const shownCause = await page.$$eval(selector, (els) => els.map((e) => e.textContent));
    check(shownCause.some((t) => t.startsWith(`${kind}: ${detector} on ${p.data.channel}, `)) &&
      p.data.statistic >= p.data.threshold,
      `${vehicle}: the cause: ${detector} on ${p.data.channel}, statistic ${p.data.statistic} >= threshold ${p.data.threshold}`);
    const latency = p.at_ms - p.detected_ns / 1e6;
    check(latency >= 0 && latency <= 2000, `${vehicle}: ${kind} on the card ${latency.toFixed(0)} ms after the detector's event (<= 2000)`);
    const w = witnessed(vehicle, kind);
    check(w.some((f) => f.hops.detected_ns === p.detected_ns && f.statistic === p.data.statistic),
      `${vehicle}: the event the page shows is the one on DDS (${w.length} witnessed)`);
    return latency;
  }
  await faultShown("noisy", "run_test", "residual");
  await faultShown("dark", "scalar_freq", "outage");
  await page.screenshot({ path: join(artefacts, "dashboard-faults.png"), fullPage: true });

  // The noisy vehicle's detail: its sweep channel's CUSUM g against h, from cfguard-residual.
  await page.click('article[data-vehicle="noisy"] h3');
  await page.waitForSelector("#plot-cusum canvas", { timeout: 5000 });
  const cusum = await page.evaluate(() => {
    const c = window.cfguard.lab.vehicles.get("noisy").history.c.get("sweep");
    return c ? { n: c.g.length, gmax: Math.max(...c.g.filter((x) => x !== null)), h: c.h[c.h.length - 1] } : null;
  });
  check(cusum !== null && cusum.n > 10 && cusum.h > 0 && cusum.gmax >= 0,
    `noisy: the sweep CUSUM plotted (${cusum && cusum.n} points, g up to ${cusum && cusum.gmax.toFixed(1)}, h ${cusum && cusum.h.toFixed(1)})`);
  await page.screenshot({ path: join(artefacts, "dashboard-detail.png"), fullPage: true });
  await page.click("#detail-close");

  const before = await page.evaluate(() => ({ faults: [...window.nominalSeen.faults], statuses: [...window.nominalSeen.statuses], samples: window.nominalSeen.samples }));
  check(before.faults.length === 0, `nominal: no fault on its card (${before.samples} looks)`);

  // A reconnecting page (a reload): the history and every card's state come first.
  const seqs = await page.evaluate(() => window.cfguard.lab.events.filter((e) => e.type === "fault" && e.data.active &&
    ((e.vehicle === "noisy" && e.data.kind === "run_test") || (e.vehicle === "dark" && e.data.kind === "scalar_freq"))).map((e) => e.seq));
  await page.reload();
  await page.waitForFunction(() => window.cfguard && window.cfguard.lab.synced, null, { timeout: 10000 });
  await page.waitForSelector('article[data-vehicle="noisy"] li[data-kind="run_test"]', { timeout: 5000 });
  await page.waitForSelector('article[data-vehicle="dark"] li[data-kind="scalar_freq"]', { timeout: 5000 });
  const history = await page.$$eval("#timeline li", (els) => els.map((e) => Number(e.dataset.seq)));
  check(seqs.length >= 2 && seqs.every((s) => history.includes(s)), `after a reload, the timeline has the fault events #${seqs.join(", #")}`);
  await watchNominal();

  // "Land" on the nominal vehicle, confirmed: the arbiter's override, then on the floor.
  await page.locator('article[data-vehicle="nominal"] button', { hasText: "Land" }).click();
  // On the card, as painted (the model has it a frame earlier).
  await page.waitForFunction(() => {
    const d = document.querySelector('article[data-vehicle="nominal"] [data-testid="action"]');
    return d && d.textContent.includes("operator_land");
  }, null, { timeout: 10000 });
  const action = await page.textContent('article[data-vehicle="nominal"] [data-testid="action"]');
  check(action.includes("operator_land"), `nominal: the arbiter's action for the operator: "${action}"`);
  await page.waitForFunction(() => {
    const s = window.cfguard.lab.vehicles.get("nominal").state;
    return s && !s.flying && s.pos_m[2] < 0.15;
  }, null, { timeout: 20000 });
  const z = await page.evaluate(() => window.cfguard.lab.vehicles.get("nominal").state.pos_m[2]);
  check(z < 0.15, `nominal: landed (z ${z.toFixed(3)} m, not flying)`);
  await page.screenshot({ path: join(artefacts, "dashboard-landed.png"), fullPage: true });
  const after = await page.evaluate(() => ({ statuses: [...window.nominalSeen.statuses] }));
  const statuses = [...new Set([...before.statuses, ...after.statuses])];
  check(!statuses.includes("SILENT"), `nominal: never SILENT (statuses seen: ${statuses.join(", ")})`);
  check(errors.length === 0, `no error in the page${errors.length ? ": " + errors.join("; ") : ""}`);
} catch (e) {
  failed = true;
  console.error(`FAIL: ${e.message}`);
  await page.screenshot({ path: join(artefacts, "dashboard-failure.png"), fullPage: true }).catch(() => {});
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
