// SPDX-License-Identifier: Apache-2.0
// Opens PAGES dashboard pages in headless Chromium for SECONDS and reports what each received
// and how late it painted (dashboard_bench.sh). node dashboard_bench.mjs URL NODE_MODULES PAGES SECONDS
import { createRequire } from "node:module";
import { join, resolve } from "node:path";

const [url, nodeModules, pages, seconds] = process.argv.slice(2);
const { chromium } = createRequire(join(resolve(nodeModules), "resolver.js"))("playwright-core");
const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const opened = [];
for (let i = 0; i < Number(pages); i++) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  await page.goto(url);
  opened.push(page);
}
// Settle, then measure over the window.
await new Promise((r) => setTimeout(r, 3000));
const mark = await Promise.all(opened.map((p) => p.evaluate(() => ({ bytes: window.cfguard.bytes, frames: window.cfguard.frames, n: window.cfguard.stateLatencyMs.length }))));
const start = Date.now();
console.log(JSON.stringify({ window_start_ms: start }));
// Two seconds past the caller's window, which starts a little after this one: the browser's CPU
// is read while it still runs.
await new Promise((r) => setTimeout(r, (Number(seconds) + 2) * 1000));
const span = (Date.now() - start) / 1000;
const results = [];
for (let i = 0; i < opened.length; i++) {
  results.push(await opened[i].evaluate(([m, s]) => {
    const lat = window.cfguard.stateLatencyMs.slice(m.n).sort((a, b) => a - b);
    const dash = window.cfguard.dashboardLatencyMs.slice(m.n).sort((a, b) => a - b);
    const q = (p, l = lat) => l.length ? l[Math.min(l.length - 1, Math.floor(p * l.length))] : null;
    return {
      vehicles: window.cfguard.lab.vehicles.size,
      bytes_per_s: (window.cfguard.bytes - m.bytes) / s,
      frames_per_s: (window.cfguard.frames - m.frames) / s,
      states_painted: lat.length,
      state_to_paint_ms: { p50: q(0.5), p99: q(0.99), max: lat.length ? lat[lat.length - 1] : null },
      dashboard_to_paint_ms: { p50: q(0.5, dash), p99: q(0.99, dash) },
      events_painted: window.cfguard.painted.length,
      // Fault events: from the detector's decision (host clock) to the page's paint.
      fault_to_paint_ms: window.cfguard.painted.filter((e) => e.type === "fault" && e.detected_ns > 0)
        .map((e) => e.at_ms - e.detected_ns / 1e6).sort((a, b) => a - b),
    };
  }, [mark[i], span]));
}
console.log(JSON.stringify({ window_end_ms: Date.now(), pages: results }));
await browser.close();
