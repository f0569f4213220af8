#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The figures of docs/real-flights.md from the shared real flights:
#   tests/tools/real_flights_table.sh BIN_DIR [DATA_DIR]
# BIN_DIR holds cfguard; DATA_DIR defaults to $CFGUARD_REAL_FLIGHTS or ../shared/data/real-flights
# beside the source tree. Prints, per flight: the sweep and heading NIS, the run-test and outage
# faults of the defaults, and then the detection delays of 4, 6 and 8 sigma_R sweep noise added
# from several instants, and of 2 s total outages put in with --drop; then the drag observer in
# 3 s drops against the full estimate and, where the flight has one, against its mocap.
set -euo pipefail

bin=${1:?usage: real_flights_table.sh BIN_DIR [DATA_DIR]}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
data=${2:-${CFGUARD_REAL_FLIGHTS:-$root/../shared/data/real-flights}}
[ -d "$data" ] || { echo "real_flights_table.sh: no data in $data" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# name  log  geometry  noise/drop instants [s of log time, in flight]  (mocap: CSV in the Lighthouse
# frame, or .npy in its own)
flights=(
    "log19 fw-kalman-core/log19 fw-kalman-core/geometry.yaml 42,47,55,65,80 fw-kalman-core/pose_data11.csv"
    "log30 fw-kalman-core/log30 fw-kalman-core/geometry.yaml 35,45,50,66,75 fw-kalman-core/pose_data30.csv"
    "flight01 positioning-dataset/lh2_kalman_flight/log01 positioning-dataset/lh2_kalman_flight/system-config.yaml 25,32,40,48,55 positioning-dataset/lh2_kalman_flight/mocap01.npy"
    "jitter00 positioning-dataset/lh2_kalman_jitter/log00 positioning-dataset/lh2_kalman_jitter/system-config.yaml -"
)

# EVENTS KIND CHANNEL FROM_S [SENSORS]: seconds to the first such fault start at or after FROM_S,
# counted from FROM_S or, with SENSORS, from the last sweep before it; "active" when a fault of
# that kind was already active then (a false alarm), "-" when none came.
first_fault() {
    python3 - "$@" <<'PY'
import json, sys
path, kind, channel, start = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
origin = start
if len(sys.argv) > 5:
    for line in open(sys.argv[5]):
        j = json.loads(line)
        if j["type"] == "sweep" and j["t_us"] / 1e6 < start:
            origin = j["t_us"] / 1e6
active = False
for line in open(path):
    j = json.loads(line)
    if j.get("event") != "fault" or j.get("kind") != kind or j.get("channel") != channel:
        continue
    if j["t_us"] / 1e6 < start:
        active = j["active"]
    elif j["active"]:
        print("active" if active else f"{j['t_us'] / 1e6 - origin:.3f}")
        break
else:
    print("active" if active else "-")
PY
}

echo "| flight | channel | updates | NIS mean | p50 | p90 | p99 | > 6.63 | run-test faults | outage faults |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for f in "${flights[@]}"; do
    read -r name log geo _ <<<"$f"
    "$bin/cfguard" import usdlog "$data/$log" --vehicle "$name" --sensors-only \
        --output "$tmp/$name.sensors" 2>/dev/null
    "$bin/cfguard" estimate --input "$tmp/$name.sensors" --geometry "$data/$geo" \
        --output "$tmp/$name.est" 2>/dev/null
    "$bin/cfguard" detect --input "$tmp/$name.est" --output "$tmp/$name.events" 2>/dev/null
    python3 - "$tmp/$name.est" "$tmp/$name.events" "$name" <<'PY'
import json, sys
est, events, name = sys.argv[1:]
nis = {"sweep": [], "heading": []}
for line in open(est):
    j = json.loads(line)
    if j["type"] == "update":
        nis[j["channel"]].append(j["innovation"] ** 2 / j["variance"])
faults = {}
for line in open(events):
    j = json.loads(line)
    if j.get("event") == "fault" and j.get("active"):
        key = (j["kind"], j["channel"])
        faults[key] = faults.get(key, 0) + 1
for ch, v in nis.items():
    v.sort()
    n = len(v)
    q = lambda p: v[min(n - 1, int(p * n))]
    above = 100.0 * sum(x > 6.63 for x in v) / n
    rt = faults.get(("run_test", ch), 0)
    out = faults.get(("scalar_freq", ch), 0)
    print(f"| {name} | {ch} | {n} | {sum(v) / n:.2f} | {q(.5):.3f} | {q(.9):.2f} | {q(.99):.1f} "
          f"| {above:.1f} % | {rt} | {out} |")
PY
done

echo
echo "| flight | from [s] | 4 sigma_R [s] | 6 sigma_R [s] | 8 sigma_R [s] | 2 s drop: outage fault after the last sweep [s] |"
echo "|---|---|---|---|---|---|"
for f in "${flights[@]}"; do
    read -r name log geo instants _ <<<"$f"
    [ "$instants" = "-" ] && continue
    for at in ${instants//,/ }; do
        row="| $name | $at |"
        for k in 4 6 8; do
            "$bin/cfguard" estimate --input "$tmp/$name.sensors" --geometry "$data/$geo" \
                --sweep-noise "$k:$at" 2>/dev/null |
                "$bin/cfguard" detect --output "$tmp/noise.events" 2>/dev/null
            row+=" $(first_fault "$tmp/noise.events" run_test sweep "$at") |"
        done
        "$bin/cfguard" estimate --input "$tmp/$name.sensors" --geometry "$data/$geo" \
            --drop "$at:$(python3 -c "print($at + 2)")" 2>/dev/null |
            "$bin/cfguard" detect --output "$tmp/drop.events" 2>/dev/null
        row+=" $(first_fault "$tmp/drop.events" scalar_freq sweep "$at" "$tmp/$name.sensors") |"
        echo "$row"
    done
done

echo
echo "| flight | drop [s] | drag fit x / y at the log's end | 1.1 s: dead reckoning / corrected [m/s] | 2 s | 3 s | RMS over the drop |"
echo "|---|---|---|---|---|---|---|"
: >"$tmp/mocap.rows"
for f in "${flights[@]}"; do
    read -r name log geo instants mocap <<<"$f"
    [ "$instants" = "-" ] && continue
    "$bin/cfguard" estimate --input "$tmp/$name.sensors" --geometry "$data/$geo" \
        --drag-observer --output "$tmp/$name.ref" 2>/dev/null
    truth=-
    if [ -n "${mocap:-}" ]; then
        truth=$tmp/$name.truth
        "$bin/cfguard" truth --input "$tmp/$name.sensors" --geometry "$data/$geo" \
            --mocap "$data/$mocap" --output "$truth" 2>/dev/null
    fi
    for at in ${instants//,/ }; do
        "$bin/cfguard" estimate --input "$tmp/$name.sensors" --geometry "$data/$geo" \
            --drag-observer --drop "$at:$(python3 -c "print($at + 3)")" \
            --output "$tmp/drag.est" 2>"$tmp/drag.err"
        # The reference: the same flight's estimate with every position; and where the flight
        # has one, the mocap's velocity (cfguard truth), rows kept for the next table.
        python3 - "$tmp/$name.ref" "$tmp/drag.est" "$name" "$at" "$tmp/drag.err" "$truth" \
            "$tmp/mocap.rows" <<'PY'
import bisect, json, math, re, sys
ref_path, est_path, name, at, log, truth_path, rows = sys.argv[1:8]
at = float(at)
def states(path):
    out = {}
    for line in open(path):
        j = json.loads(line)
        if j["type"] == "state":
            out[j["t_us"]] = j
    return out
ref, est = states(ref_path), states(est_path)
fit = re.search(r"drag fit x ([0-9.]+) 1/s .*, y ([0-9.]+) 1/s", open(log).read())
fit = f"{float(fit.group(1)):.2f} / {float(fit.group(2)):.2f} 1/s" if fit else "none"
def cell(a, b):
    return f"{a:.2f} / {b:.2f}" if a is not None and b is not None else (f"{a:.2f} / -" if a is not None else "-")
times = sorted(t for t in est if at * 1e6 <= t < (at + 3) * 1e6)
rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
def row(reference, lead):
    def err(t, key):
        v, r = est[t].get(key), reference(t)
        return math.hypot(v[0] - r[0], v[1] - r[1]) if v and r else None
    out = lead
    for k in (1.1, 2.0, 3.0):
        t = min(times, key=lambda x: abs(x - (at + k) * 1e6))
        out += f" {cell(err(t, 'vel'), err(t, 'vel_corrected'))} |"
    # Over the instants the reference covers (the mocap loses the body now and then).
    covered = [t for t in times if reference(t)]
    u = [err(t, "vel") for t in covered]
    c = [err(t, "vel_corrected") for t in covered]
    ok = lambda v: v and all(x is not None for x in v)
    out += f" {cell(rms(u) if ok(u) else None, rms(c) if ok(c) else None)} |"
    return out
print(row(lambda t: ref[t]["vel"], f"| {name} | {at:g}-{at + 3:g} | {fit} |"))
if truth_path != "-":
    tt, tv = [], []
    for line in open(truth_path):
        j = json.loads(line)
        if "vel" in j:
            tt.append(j["t_us"])
            tv.append(j["vel"])
    def mocap(t):
        i = bisect.bisect_left(tt, t)
        near = [k for k in (i - 1, i) if 0 <= k < len(tt) and abs(tt[k] - t) <= 10000]
        return tv[min(near, key=lambda k: abs(tt[k] - t))] if near else None
    # How far the reference itself is from the mocap, RMS over the same 3 s.
    r = [math.hypot(ref[t]["vel"][0] - m[0], ref[t]["vel"][1] - m[1])
         for t in times if (m := mocap(t))]
    with open(rows, "a") as f:
        f.write(row(mocap, f"| {name} | {at:g}-{at + 3:g} |") + f" {rms(r):.2f} |\n")
PY
    done
done

echo
echo "| flight | drop [s] | 1.1 s: dead reckoning / corrected vs mocap [m/s] | 2 s | 3 s | RMS over the drop | the reference vs mocap, RMS |"
echo "|---|---|---|---|---|---|---|"
cat "$tmp/mocap.rows"
