#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Neighbours that make room (docs/fleet.md): five simulated vehicles in one room. `dark` hovers
# at the origin and loses its positioning at 8 s (a total Lighthouse outage): the outage
# detector raises scalar_freq and the arbiter lands it. `n1` and `n2` hover 1.6 m either side
# of it and from 8 s fly straight at it at 0.5 m/s: their own plans take them within 0.4 m of
# it while it is still in the air. With arbiter.make_room on (radius 1.2 m), each of them holds
# (make_room, levelout) once within the radius of dark's path, none comes closer than 0.8 m to
# it while it descends, and each is released after dark has been on the ground for the settle
# time (1 s) and flies its plan again. `f1` and `f2`, 2.1 m away, are never touched.
# Distances are the vehicles' own estimates (cfguard/telemetry/state), what the arbiter sees:
# dark's drifts by a few centimetres without positions.
# Usage: fleet_room_test.sh BIN_DIR CONFIG_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
config=$(cd "$2" && pwd)
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

# The shipped lab's scenarios (config/lab-sim-room.json shows the same) and arbiter.
sc=$config/scenarios

serve_vehicles 5 --duration 16 --scenario "$sc/outage-hover.json" \
    --scenario "$sc/room-approach-east.json" --scenario "$sc/room-approach-west.json" \
    --scenario "$sc/room-far-southeast.json" --scenario "$sc/room-far-northwest.json"
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$config/arbiter-sim-room.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard" echo state >"$tmp/states.jsonl" 2>"$tmp/echo_state.log" & pids+=($!)
"$bin/cfguard" echo override >"$tmp/overrides.jsonl" 2>"$tmp/echo_override.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "dark=${uris[0]}" --uri "n1=${uris[1]}" --uri "n2=${uris[2]}" \
    --uri "f1=${uris[3]}" --uri "f2=${uris[4]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
grep -q 'make room on: a flying vehicle within 1.20 m of the path of one that descends or falls raises make_room (levelout) until it has been on the ground 1000 ms' \
    "$tmp/arbiter.log" || fail "the arbiter did not say that neighbours make room"
python3 - "$tmp/sim.out" "$tmp/faults.jsonl" "$tmp/states.jsonl" "$tmp/overrides.jsonl" \
    "$sc/room-approach-east.json" <<'PY' || fail "make room checks"
import json, math, sys
names = ["dark", "n1", "n2", "f1", "f2"]
flights = dict(zip(names, [json.loads(l) for l in open(sys.argv[1])]))
faults = [json.loads(l) for l in open(sys.argv[2])]
states = [json.loads(l) for l in open(sys.argv[3])]
overrides = [json.loads(l) for l in open(sys.argv[4])]
n1_plan = json.load(open(sys.argv[5]))["trajectory"]["points"]

assert flights["dark"]["landed_at_s"] is not None and not flights["dark"]["crashed"], flights["dark"]
landed = flights["dark"]["landed_at_s"]
for v in ("f1", "f2"):
    assert all(f["vehicle"] != v for f in faults), f"a fault for {v}"
    assert all(o["vehicle"] != v for o in overrides), f"an override for {v}"
# Without holding, n1's plan (0.5 m/s from 1.6 m at 8 s) is 0.4 m from dark at 10.4 s, before
# dark is down: the hold is what keeps the distance.
(t0, b), (t1, c) = [(p["t_s"] + 2.5, p["pos"][0]) for p in n1_plan[2:]]
planned = lambda t: b + (c - b) * min(max((t - t0) / (t1 - t0), 0.0), 1.0)
assert planned(landed - 0.3) < 0.8, f"n1's plan stays {planned(landed - 0.3):.2f} m away: no test"

for v in ("n1", "n2"):
    mine = [(f["kind"], f["detector"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
    assert mine == [("make_room", "fleet", "dark", True), ("make_room", "fleet", "dark", False)], \
        f"{v}: {mine}"
    held = next(f for f in faults if f["vehicle"] == v and f["active"])
    assert held["statistic"] <= 1.2 and held["threshold"] == 1.2, held
    mine = [(o["action"], o["reason"]) for o in overrides if o["vehicle"] == v]
    assert mine[0] == ("levelout", "make_room") and mine[-1][0] == "none", f"{v}: {mine}"

# The closest each neighbour came to dark from its fault until it was down (dark's states
# flying): before, they all took off from the origin together.
down_from = next(f["t_us"] for f in faults if f["vehicle"] == "dark" and f["active"])
latest, closest = {}, {"n1": math.inf, "n2": math.inf}
for s in states:
    latest[s["vehicle"]] = s
    if s["vehicle"] != "dark" or s["t_us"] < down_from or not s["flying"]:
        continue
    for v in closest:
        if v in latest:
            p, q = s["pos_m"], latest[v]["pos_m"]
            closest[v] = min(closest[v], math.hypot(p[0] - q[0], p[1] - q[1]))
for v, d in closest.items():
    assert d >= 0.8, f"{v} came {d:.2f} m from dark while it was in the air"
    print(f"{v}: closest to dark while it descended {d:.2f} m")
# Released, n1 flies its plan again: it ends near (0, 0), well inside where it held.
end = [s for s in states if s["vehicle"] == "n1"][-1]["pos_m"]
assert abs(end[0]) < 0.3, f"n1 did not fly on after its release: {end}"
print(f"dark landed at {landed} s; n1 ended at x {end[0]:.2f} m")
PY
for v in n1 n2; do
    grep -q "$v makes room: dark comes down" "$tmp/arbiter.log" &&
        grep -q "$v no longer makes room for dark" "$tmp/arbiter.log" ||
        fail "the arbiter did not log $v making room and released"
done
echo "PASS"
