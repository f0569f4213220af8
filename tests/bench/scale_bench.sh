#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Scale: N simulated vehicles (every fifth with 8 sigma_R sweep noise from 8 s, the rest
# nominal) through cfguard-sim serve, cfguard-gateway, cfguard-residual, cfguard-outage,
# cfguard-deck and cfguard-arbiter for S seconds on one DDS domain, with cfguard watch reading
# along. Reports CPU (% of one core over the run) and peak RSS per process, and whether every
# noisy vehicle got its fault and its override (no lost fault events) and no nominal one did.
#   tests/bench/scale_bench.sh [BIN_DIR] [VEHICLES] [SECONDS]
# SCALE_SCHED=batch runs the subscribing services with --sched batch (default: theirs, normal).
# SCALE_SECURITY=1 runs the lab and cfguard watch with DDS-Security (cfguard security init).
# SCALE_ALL=1 adds cfguard-unbalance and cfguard-recorder (into the run's temporary directory):
# every service the fleet target counts.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${1:-$root/build/bin}
n=${2:-50}
seconds=${3:-30}
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"' EXIT
export CFGUARD_DOMAIN=${CFGUARD_DOMAIN:-93}
export CFGUARD_PARTICIPANT_PROFILE=${CFGUARD_PARTICIPANT_PROFILE:-cfguard_participant}
python3 - "$root" "$n" "$tmp/lab.json" <<'PY'
import json, os, sys
root, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
vehicles = [{"name": f"v{i:02d}", "scenario": f"{root}/config/scenarios/"
             + ("noise-hover.json" if i % 5 == 4 else "hover.json")} for i in range(n)]
lab = {"domain": 93, "participant_profile": os.environ["CFGUARD_PARTICIPANT_PROFILE"],
       "simulator": {"port": 20100, "vehicles": vehicles},
       "services": [{"name": s, "program": f"cfguard-{s}"}
                    for s in ("residual", "outage", "deck", "arbiter", "gateway")]}
if os.environ.get("SCALE_ALL") == "1":
    lab["services"] += [{"name": "unbalance", "program": "cfguard-unbalance"},
                        {"name": "recorder", "program": "cfguard-recorder",
                         "args": ["--dir", os.path.dirname(out)]}]
sched = os.environ.get("SCALE_SCHED")
for s in lab["services"]:
    if sched and s["name"] != "gateway":
        s["args"] = ["--sched", sched]
if os.environ.get("SCALE_SECURITY") == "1":
    lab["security"] = "sec"  # beside the lab file
json.dump(lab, open(out, "w"))
PY
sed -i "s/\"domain\": 93/\"domain\": $CFGUARD_DOMAIN/" "$tmp/lab.json"
if [[ ${SCALE_SECURITY:-} == 1 ]]; then
    "$bin/cfguard" security init "$tmp/sec" --lab "$tmp/lab.json" >/dev/null
    export CFGUARD_SECURITY_DIR=$tmp/sec  # cfguard watch, as the tools identity
fi
"$bin/cfguard" up --config "$tmp/lab.json" --duration $((seconds + 4)) --no-color >"$tmp/up.log" 2>&1 &
up=$!
sleep 2
"$bin/cfguard" watch --duration "$seconds" --interval 3600 --json "$tmp/summary.json" >/dev/null 2>&1 &
watch=$!
sleep $((seconds - 3))
# CPU since each process started (/proc: user + system ticks over its age) and its peak RSS.
python3 - "$(pgrep -d, -f "$bin/cfguard")" >"$tmp/ps.txt" <<'PY'
import os, sys
hz = os.sysconf("SC_CLK_TCK")
uptime = float(open("/proc/uptime").read().split()[0])
for pid in sys.argv[1].split(","):
    try:
        stat = open(f"/proc/{pid}/stat").read()
        status = open(f"/proc/{pid}/status").read()
    except OSError:
        continue
    comm = stat[stat.index("(") + 1:stat.rindex(")")]
    f = stat[stat.rindex(")") + 2:].split()
    ticks = int(f[11]) + int(f[12])
    age = uptime - int(f[19]) / hz
    hwm = next(int(l.split()[1]) for l in status.splitlines() if l.startswith("VmHWM"))
    print(pid, f"{100.0 * ticks / hz / max(age, 0.01):.1f}", hwm, comm)
PY
wait "$watch" || true
wait "$up" || true
python3 - "$tmp/ps.txt" "$tmp/summary.json" "$n" <<'PY'
import json, os, sys
rows = [l.split() for l in open(sys.argv[1]) if l.strip()]
total = 0.0
print(f"{'process':<18} {'CPU % of a core':>16} {'peak RSS MB':>8}")
for pid, cpu, rss, comm in rows:
    cpu = float(cpu)
    total += cpu if comm != "cfguard-sim" else 0.0
    print(f"{comm:<18} {cpu:>16.1f} {int(rss) / 1024:>8.1f}")
print(f"services and tools, without the simulator: {total:.1f} % of a core")
v = json.load(open(sys.argv[2]))["vehicles"]
n = int(sys.argv[3])
noisy = [f"v{i:02d}" for i in range(n) if i % 5 == 4]
nominal = [f"v{i:02d}" for i in range(n) if i % 5 != 4]
got = [x for x in noisy if "run_test" in v.get(x, {}).get("faults", []) and v[x]["actions"]]
false = [x for x in nominal if v.get(x, {}).get("faults")]
seen = sum(1 for x in nominal + noisy if x in v)
print(f"vehicles seen: {seen}/{n}; noisy with fault and override: {len(got)}/{len(noisy)}; "
      f"nominal with a fault: {len(false)}")
sys.exit(0 if seen == n and len(got) == len(noisy) and not false else 3)
PY
