#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The dashboard at scale: N simulated vehicles (every fifth with 8 sigma_R sweep noise from 8 s)
# through cfguard-sim serve, the gateway, the detectors and the arbiter, with cfguard-dashboard
# and PAGES pages of it open in headless Chromium for S seconds. Reports, over the measuring
# window: the dashboard's CPU (% of one core) and peak RSS, WebSocket bytes per second per page,
# the DDS state sample's age when its page painted it (from the gateway's reception, p50/p99),
# and the CPU of every Chromium process together.
#   tests/bench/dashboard_bench.sh [BIN_DIR] [VEHICLES] [SECONDS] [PAGES]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${1:-$root/build/bin}
n=${2:-50}
seconds=${3:-30}
pages=${4:-1}
build=$(dirname "$bin")
node_modules=$build/dashboard-npm/node_modules
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"' EXIT
export CFGUARD_DOMAIN=${CFGUARD_DOMAIN:-94}
port=${DASHBOARD_BENCH_PORT:-29680}
python3 - "$root" "$n" "$tmp/lab.json" "$CFGUARD_DOMAIN" "$port" <<'PY'
import json, sys
root, n, out, domain, port = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), sys.argv[5]
vehicles = [{"name": f"v{i:02d}", "scenario": f"{root}/config/scenarios/"
             + ("noise-hover.json" if i % 5 == 4 else "hover.json")} for i in range(n)]
services = [{"name": s, "program": f"cfguard-{s}"}
            for s in ("residual", "outage", "deck", "arbiter", "gateway")]
services.append({"name": "dashboard", "program": "cfguard-dashboard", "args": ["--port", port]})
json.dump({"domain": domain, "simulator": {"port": 20300, "vehicles": vehicles},
           "services": services}, open(out, "w"))
PY
"$bin/cfguard" up --config "$tmp/lab.json" --duration $((seconds + 20)) --no-color >"$tmp/up.log" 2>&1 &
for _ in $(seq 200); do grep -q "serving http://127.0.0.1:$port/" "$tmp/up.log" && break; sleep 0.1; done
grep -q "serving http://127.0.0.1:$port/" "$tmp/up.log" || { tail "$tmp/up.log"; exit 1; }
sleep 3
ticks() {  # ticks PID...: "pid:ticks" (user + system) for each that still runs
    local p f
    for p in "$@"; do
        f=$(cut -d')' -f2- "/proc/$p/stat" 2>/dev/null) || continue
        echo -n "$p:$(awk '{print $12 + $13}' <<<"$f") "
    done
}
dashboard=$(pgrep -f "$bin/cfguard-dashboard" | head -1)
node "$root/tests/bench/dashboard_bench.mjs" "http://127.0.0.1:$port/" "$node_modules" "$pages" \
    "$seconds" >"$tmp/pages.jsonl" 2>"$tmp/node.log" &
node=$!
for _ in $(seq 300); do grep -q window_start "$tmp/pages.jsonl" 2>/dev/null && break; sleep 0.1; done
chromium_pids() { pgrep -f '/usr/lib/chromium/chromium' | tr '\n' ' '; }
d0=$(ticks "$dashboard"); c0=$(ticks $(chromium_pids)); t0=$(date +%s.%N)
sleep "$seconds"
d1=$(ticks "$dashboard"); c1=$(ticks $(chromium_pids)); t1=$(date +%s.%N)
hwm=$(awk '/VmHWM/ {print $2}' "/proc/$dashboard/status")
wait "$node" || { cat "$tmp/node.log"; exit 1; }
python3 - "$tmp/pages.jsonl" "$n" "$pages" "$d0" "$d1" "$c0" "$c1" "$t0" "$t1" "$hwm" <<'PY'
import json, os, sys
lines = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
n, pages = int(sys.argv[2]), int(sys.argv[3])
def ticks(a, b):
    # Per process: the difference for one that ran throughout, all of it for one that started
    # in the window (one that ended in it is not counted).
    before = dict(x.split(":") for x in a.split())
    return sum(int(t) - int(before.get(p, 0)) for p, t in (x.split(":") for x in b.split()))
d0, d1 = 0, ticks(sys.argv[4], sys.argv[5])
c0, c1 = 0, ticks(sys.argv[6], sys.argv[7])
t0, t1, hwm = float(sys.argv[8]), float(sys.argv[9]), int(sys.argv[10])
hz, dt = os.sysconf("SC_CLK_TCK"), t1 - t0
result = next(l for l in lines if "pages" in l)["pages"]
print(f"dashboard bench: {n} vehicles, {pages} page(s), {dt:.1f} s window")
print(f"  cfguard-dashboard CPU {100.0 * (d1 - d0) / hz / dt:.1f} % of one core, peak RSS {hwm / 1024:.1f} MiB")
print(f"  Chromium (all its processes) CPU {100.0 * (c1 - c0) / hz / dt:.1f} % of one core")
for i, p in enumerate(result):
    l = p["state_to_paint_ms"]
    print(f"  page {i}: {p['vehicles']} vehicles, {p['bytes_per_s'] / 1024:.0f} KiB/s over its WebSocket "
          f"({p['frames_per_s']:.0f} frames/s), {p['states_painted']} states painted, "
          f"gateway reception to paint p50 {l['p50']:.1f} ms, p99 {l['p99']:.1f} ms, max {l['max']:.1f} ms; "
          f"dashboard reception to paint p50 {p['dashboard_to_paint_ms']['p50']:.1f} ms, "
          f"p99 {p['dashboard_to_paint_ms']['p99']:.1f} ms")
    f = p["fault_to_paint_ms"]
    if f:
        print(f"  page {i}: {len(f)} fault events, detector's decision to paint "
              f"median {f[len(f) // 2]:.1f} ms, max {f[-1]:.1f} ms")
PY
