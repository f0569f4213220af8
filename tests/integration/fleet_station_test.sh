#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A base station of the room fails for every vehicle at once (docs/fleet.md): five vehicles
# hover, three (a, b, c) under both stations and two (d, e) that station 1 never
# reaches; `cfguard-sim serve --station-down 1@10` turns station 1 off at 10 s. Each of a, b
# and c loses it on its own (station_lost on bs1, 1.1 s after its last use, a warning); the
# arbiter correlates them into the common cause station_down bs1 on cfguard/fault/fleet once it
# has held 3 s, covering exactly a, b and c, raises station_down for each of them, and they land
# (its default action, descent). No vehicle gets a fault otherwise.
# FIRMWARE is stock (the evidence from lighthouse.bsActive; d and e see nothing of it and hover
# on) or extension (from the stations of the innovation stream's updates; the arbiter has
# arbiter.fleet.others_hold on, so d and e hold, fleet_hold, while the cause is active, and are
# released to hover on once it clears).
# Usage: fleet_station_test.sh BIN_DIR SCENARIO_DIR FIRMWARE  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
case ${3:-} in
    stock) firmware=(--stock) ;;
    extension) firmware=() ;;
    *) echo "usage: fleet_station_test.sh BIN_DIR SCENARIO_DIR stock|extension" >&2; exit 2 ;;
esac
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
others_hold=$([ "${3}" = extension ] && echo true || echo false)
echo "{\"arbiter\": {\"fleet\": {\"others_hold\": $others_hold}}}" >"$tmp/arbiter.json"

both=$scenarios/hover.json
one=$scenarios/hover-station0-only.json
serve_vehicles 5 "${firmware[@]}" --speed 2 --duration 28 --station-down 1@10 \
    --scenario "$both" --scenario "$both" --scenario "$both" --scenario "$one" --scenario "$one"
grep -q 'base station 1 goes down for every vehicle at 10 s' "$tmp/sim.log" ||
    fail "cfguard-sim did not announce the room's station failure"
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$tmp/arbiter.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard" echo override >"$tmp/overrides.jsonl" 2>"$tmp/echo_override.log" & pids+=($!)
"$bin/cfguard" echo fleet >"$tmp/fleet.jsonl" 2>"$tmp/echo_fleet.log" & pids+=($!)
"$bin/cfguard" echo fleet --vehicle d >"$tmp/fleet_d.jsonl" 2>"$tmp/echo_fleet_d.log" & pids+=($!)
"$bin/cfguard" echo fleet --vehicle c >"$tmp/fleet_c.jsonl" 2>"$tmp/echo_fleet_c.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "a=${uris[0]}" --uri "b=${uris[1]}" --uri "c=${uris[2]}" \
    --uri "d=${uris[3]}" --uri "e=${uris[4]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
grep -q 'common causes on: 2 or more vehicles losing the same base station within 2000 ms, still lost 3000 ms later, raise station_down (descent); with noisy updates of the same base station within 2000 ms, still noisy 1000 ms later, raise station_degraded (alert); lost links off (arbiter.fleet.links)' \
    "$tmp/arbiter.log" || fail "the arbiter did not say that it correlates common causes"
if [ "$others_hold" = true ]; then
    grep -q 'others hold: while a common cause is active, every flying vehicle it does not cover raises fleet_hold (levelout)' \
        "$tmp/arbiter.log" || fail "the arbiter did not say that the others hold"
    for v in d e; do
        grep -q "$v holds while the common cause on bs1 is active" "$tmp/arbiter.log" &&
            grep -q "$v no longer holds for bs1" "$tmp/arbiter.log" ||
            fail "the arbiter did not log $v held and released"
    done
elif grep -q 'others hold' "$tmp/arbiter.log"; then
    fail "others_hold is off, yet the arbiter says the others hold"
fi
python3 - "$tmp/sim.out" "$tmp/faults.jsonl" "$tmp/fleet.jsonl" "$tmp/overrides.jsonl" \
    "$others_hold" <<'PY' || fail "fleet station checks"
import json, sys
flights = dict(zip("abcde", [json.loads(l) for l in open(sys.argv[1])]))
faults = [json.loads(l) for l in open(sys.argv[2])]
fleet = [json.loads(l) for l in open(sys.argv[3])]
overrides = [json.loads(l) for l in open(sys.argv[4])]
others_hold = sys.argv[5] == "true"
under, spared = ["a", "b", "c"], ["d", "e"]

raised_at = next((f["t_ns"] for f in fleet if f["active"]), None)
cleared_at = next((f["t_ns"] for f in fleet if not f["active"]), None)
for v in spared:
    mine = [(f["kind"], f["detector"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
    acts = [(o["action"], o["reason"]) for o in overrides if o["vehicle"] == v]
    if others_hold:
        # Held from the cause's raise to its clear, then given its own plan back.
        assert mine == [("fleet_hold", "fleet", "bs1", True), ("fleet_hold", "fleet", "bs1", False)], \
            f"{v}: {mine}"
        hold = [f for f in faults if f["vehicle"] == v]
        assert [f["hops"]["detected_ns"] for f in hold] == [raised_at, cleared_at], (hold, fleet)
        assert hold[0]["statistic"] == 3 and hold[0]["threshold"] == 2, hold[0]
        assert acts[0] == ("levelout", "fleet_hold") and acts[-1][0] == "none", f"{v}: {acts}"
        print(f"{v}: held (fleet_hold) from {hold[0]['t_us'] / 1e6:.2f} to {hold[1]['t_us'] / 1e6:.2f} s "
              "while station_down bs1 was active, then released")
    else:
        assert mine == [], f"a fault for {v}: {mine}"
        assert acts == [], f"an override for {v}: {acts}"
    assert flights[v]["landed_at_s"] is None, f"{v} landed: {flights[v]}"
for v in under:
    mine = [(f["kind"], f["detector"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
    # Its own loss first, then the room's cause; landed, its station monitor clears, and once
    # all three have, so does the cause.
    assert mine[0] == ("station_lost", "outage", "bs1", True), mine
    assert ("station_down", "fleet", "bs1", False) in mine, f"{v}: station_down never cleared: {mine}"
    lost = next(f for f in faults if f["vehicle"] == v and f["kind"] == "station_lost")
    t = lost["t_us"] / 1e6
    assert 11.0 <= t <= 11.5, f"{v} lost station 1 at {t} s, expected 1.1 s after its last use at ~10.1 s"
    down = [f for f in faults if f["vehicle"] == v and f["kind"] == "station_down" and f["active"]]
    assert len(down) == 1, f"{v}: station_down {down}"
    assert down[0]["threshold"] == 2 and down[0]["statistic"] >= 2, down[0]
    # The cause held 3 s of host time: 6 s of these flights at twice real time.
    assert flights[v]["landed_at_s"] is not None and 17.0 < flights[v]["landed_at_s"] < 22.0, \
        f"{v} under the lost station did not land: {flights[v]}"
    print(f"{v}: station_lost bs1 at {t:.2f} s, station_down, landed at {flights[v]['landed_at_s']} s")

raised = [f for f in fleet if f["active"]]
assert raised, f"no common cause published: {fleet}"
assert all((f["kind"], f["subject"]) == ("station_down", "bs1") for f in fleet), fleet
assert [f["seq"] for f in fleet] == list(range(1, len(fleet) + 1)), fleet
# Raised once held, 3 s after the later of the first two losses: by then all three had it.
assert len(raised) == 1, raised
last = raised[-1]
assert sorted(e["vehicle"] for e in last["covered"]) == under, last
assert all((e["kind"], e["channel"]) == ("station_lost", "bs1") for e in last["covered"]), last
assert not fleet[-1]["active"] and sorted(e["vehicle"] for e in fleet[-1]["covered"]) == under, \
    f"the cause did not clear once the vehicles under it had landed: {fleet[-1]}"
onsets = [e["onset_ns"] for e in last["covered"]]
assert onsets == sorted(onsets) and onsets[-1] - onsets[0] < 2e9, onsets
held = (last["t_ns"] - sorted(onsets)[1]) / 1e9
assert 2.99 <= held <= 3.1, f"raised {held:.3f} s after the second loss, expected the 3 s hold"
print(f"fleet: station_down bs1 raised {held:.2f} s after the second loss covering "
      f"{[e['vehicle'] for e in last['covered']]}; {len(fleet)} fleet fault(s)")
PY
for v in a b c; do
    grep -q "$v -> descent (station_down)" "$tmp/arbiter.log" || fail "no descent decided for $v"
done
# echo --vehicle: exactly the samples of the causes that cover it.
python3 - "$tmp/fleet.jsonl" "$tmp/fleet_c.jsonl" "$tmp/fleet_d.jsonl" <<'PY' || fail "echo fleet --vehicle"
import json, sys
fleet, c, d = ([json.loads(l) for l in open(f)] for f in sys.argv[1:])
assert d == [], d
assert c == [f for f in fleet if "c" in [e["vehicle"] for e in f["covered"]]], c
PY
grep -q 'common cause station_down bs1 raised: 3 vehicle(s)' "$tmp/arbiter.log" &&
    grep -q 'common cause station_down bs1 cleared: 3 vehicle(s)' "$tmp/arbiter.log" ||
    fail "the arbiter did not log the cause raised and cleared"
echo "PASS"
