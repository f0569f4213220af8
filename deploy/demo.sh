#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed, then runs the main job on the simulated Crazyflie, offline:
#   1. cfguard-sim flies the thesis' Table 5.1 track and 8 sigma_R Lighthouse noise starts at
#      the crossing of y = 1.7 m; cfguard detect watches its telemetry;
#   2. cfguard arbitrate turns the detector's fault events and the vehicle state into actions;
#   3. the simulator flies the same flight again with the arbiter's override at the instant it
#      was decided (the simulator is deterministic, so up to that instant it is the same
#      flight): the vehicle's supervisor executes it and lands;
#   4. cfguard unbalance finds a damaged propeller in a simulated flight.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "${1:-}" in
    -h|--help) echo "usage: deploy/demo.sh   (writes its files to a temporary directory)"; exit 0 ;;
    "") ;;
    *) echo "demo.sh: unknown argument '$1'" >&2; exit 2 ;;
esac
"$root/deploy/bootstrap.sh"
dir=${CFGUARD_BUILD_DIR:-$root/build}
cfguard=$dir/bin/cfguard
sim=$dir/bin/cfguard-sim
scenarios=$root/config/scenarios
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo
echo "== 1. A simulated flight: 0.7 m/s on the Table 5.1 track, 8 sigma_R sweep noise from y = 1.7 m"
"$sim" run --scenario "$scenarios/thesis-5.1-8sigma-default.json" --out "$work/flight" >/dev/null
"$cfguard" detect --input "$work/flight/telemetry.jsonl" --format table
"$cfguard" detect --input "$work/flight/telemetry.jsonl" --output "$work/events.jsonl" 2>/dev/null

echo
echo "== 2. The arbiter's decisions (default config: a run-test fault means descent)"
grep -h '"type":"state"\|"event":"fault"' "$work/flight/telemetry.jsonl" "$work/events.jsonl" |
    sort -s -t: -k2,2n | "$cfguard" arbitrate --output "$work/decisions.jsonl"
sed -E 's/,"levelout":\{.*/, …}/' "$work/decisions.jsonl"
first=$(head -n 1 "$work/decisions.jsonl")
if [ -z "$first" ]; then
    echo "demo.sh: the arbiter decided nothing" >&2
    exit 1
fi
t_us=$(sed -E 's/.*"t_us":([0-9]+).*/\1/' <<<"$first")
action=$(sed -E 's/.*"action":"([a-z_]+)".*/\1/' <<<"$first")
reason=$(sed -E 's/.*"reason":"([a-z_]+)".*/\1/' <<<"$first")
at_s=$(awk -v t="$t_us" 'BEGIN { printf "%.3f", t / 1e6 }')

echo
echo "== 3. The same flight with the arbiter's override ($action, $reason) at ${at_s} s"
"$sim" run --scenario "$scenarios/thesis-5.1-8sigma-default.json" --out "$work/closed" \
    --override-at "$at_s" --override-action "$action" --override-reason "$reason"
echo "   supervisor phases (truth.csv):"
cut -d, -f16 "$work/closed/truth.csv" | tail -n +2 | uniq -c | sed 's/^/   /'

echo
echo "== 4. cfguard unbalance on a simulated flight with a 17 mg tip cut from propeller 2 (374 mg mm)"
"$sim" run --scenario "$scenarios/thesis-5.4-prop2.json" --out "$work/prop2" >/dev/null
"$cfguard" unbalance --input "$work/prop2/telemetry.jsonl"
echo "   (through simulated flights the total is right; which propeller carries it is weakly"
echo "    determined: docs/simulator.md. Synthetic flights with livelier manoeuvres name it:"
"$dir/tests/make_imu_flight" 2 17 30 5 | "$cfguard" unbalance --input - 2>/dev/null
echo "   )"
