#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# One base station's light goes bad for several vehicles at once (docs/fleet.md, a reflection
# or a misaligned station): five vehicles hover; a, b and c fly where station 1's sweeps turn
# noisy at 10 s (8 sigma_R on its angles alone), d and e fly nominal. cfguard-residual runs
# the sweep channel one station at a time: each of a, b and c reports station_noise on bs1
# (and its whole sweep channel its own run_test, which lands it); the arbiter correlates them
# into station_degraded bs1 on cfguard/fault/fleet once held 1 s (noise_hold_ms), covering
# exactly a, b and c, and raises it for each (alert, its default). d and e get no fault.
# FIRMWARE is extension (the innovation stream's updates, stations 0 and 1) or stock (the
# gateway's host residual of the logged angles of stations 0 and 1). On stock the station's
# evidence comes about 0.7 s after the whole channel's run_test, and a vehicle that descends on
# it stops giving evidence once landed: there the arbiter alerts on run_test, so that the
# vehicles fly on and the room's cause is what is tested (docs/fleet.md).
# Usage: fleet_noise_test.sh BIN_DIR SCENARIO_DIR FIRMWARE  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
case ${3:-} in
    stock) firmware=(--stock); actions='{"run_test": "alert"}' ;;
    extension) firmware=(); actions='{}' ;;
    *) echo "usage: fleet_noise_test.sh BIN_DIR SCENARIO_DIR stock|extension" >&2; exit 2 ;;
esac
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
echo "{\"arbiter\": {\"actions\": $actions}}" >"$tmp/arbiter.json"

noisy=$scenarios/hover-station1-noisy.json
nominal=$scenarios/hover.json
serve_vehicles 5 "${firmware[@]}" --speed 2 --duration 20 \
    --scenario "$noisy" --scenario "$noisy" --scenario "$noisy" \
    --scenario "$nominal" --scenario "$nominal"
"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$tmp/arbiter.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard" echo fleet >"$tmp/fleet.jsonl" 2>"$tmp/echo_fleet.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "a=${uris[0]}" --uri "b=${uris[1]}" --uri "c=${uris[2]}" \
    --uri "d=${uris[3]}" --uri "e=${uris[4]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
grep -q "with noisy updates of the same base station within 2000 ms, still noisy 1000 ms later, raise station_degraded (alert)" \
    "$tmp/arbiter.log" || fail "the arbiter did not say that it correlates noisy stations"
python3 - "$tmp/faults.jsonl" "$tmp/fleet.jsonl" <<'PY' || fail "fleet noise checks"
import json, sys
faults = [json.loads(l) for l in open(sys.argv[1])]
fleet = [json.loads(l) for l in open(sys.argv[2])]
under, spared = ["a", "b", "c"], ["d", "e"]

for v in spared:
    mine = [(f["kind"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
    assert mine == [], f"a fault for {v}: {mine}"
for v in under:
    noise = [f for f in faults if f["vehicle"] == v and f["kind"] == "station_noise" and f["active"]]
    assert noise, f"{v}: no station_noise: {[(f['kind'], f['channel']) for f in faults if f['vehicle'] == v]}"
    assert all(f["channel"] == "bs1" and f["detector"] == "residual" for f in noise), \
        f"{v}: station_noise off station 1: {noise}"
    t = noise[0]["t_us"] / 1e6
    assert 10.0 <= t <= 11.5, f"{v}: station_noise at {t} s, the noise began at 10 s"
    degraded = [f for f in faults if f["vehicle"] == v and f["kind"] == "station_degraded" and f["active"]]
    assert len(degraded) == 1 and degraded[0]["detector"] == "fleet" and degraded[0]["channel"] == "bs1", \
        f"{v}: station_degraded {degraded}"
    print(f"{v}: station_noise bs1 at {t:.2f} s, then station_degraded bs1")
raised = [f for f in fleet if f["active"]]
assert raised, f"no common cause published: {fleet}"
assert all((f["kind"], f["subject"]) == ("station_degraded", "bs1") for f in fleet), fleet
first = raised[0]
covered = sorted(e["vehicle"] for e in raised[-1]["covered"])
assert covered == under, f"station_degraded covers {covered}"
assert all(e["kind"] == "station_noise" for e in raised[-1]["covered"]), raised[-1]
onsets = sorted(e["onset_ns"] for e in first["covered"])
held = (first["t_ns"] - onsets[1]) / 1e9
assert 0.99 <= held <= 1.1, f"raised {held:.3f} s after the second vehicle's noise, expected the 1 s hold"
print(f"fleet: station_degraded bs1 raised {held:.2f} s after the second onset, covering {covered}")
PY
grep -q 'common cause station_degraded bs1 raised' "$tmp/arbiter.log" ||
    fail "the arbiter did not log the cause raised"
echo "PASS"
