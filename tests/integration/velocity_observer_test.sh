#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The velocity correction live, over DDS: a vehicle flying the 2 m/s circle of thesis 5.2 loses
# every Lighthouse measurement; cfguard-outage detects it, cfguard-arbiter descends it, and
# cfguard-gateway corrects the running plan's x-y velocity with the accelerometer's drag
# (docs/arbiter.md). Flown twice, with the correction and without it (--config turning the
# observer off): corrected, the vehicle lands within 1 m of where the override found it; on the
# drifting estimate it travels metres (evaluate: 0.08 against 4.6 m).
# Usage: velocity_observer_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

# The thesis' scenario without its scripted override: the services decide here.
python3 - "$scenarios/thesis-5.3-circle-2ms.json" "$tmp/circle.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["faults"] = [f for f in s["faults"] if f["type"] != "override"]
json.dump(s, open(sys.argv[2], "w"))
PY
echo '{"arbiter": {"velocity_observer": {"enabled": false}}}' >"$tmp/off.json"

fly() {  # fly NAME [GATEWAY ARGS...]: one flight; its simulator summary in $tmp/NAME.out
    local name=$1
    shift
    serve_vehicles 1 --speed 2 --duration 19 --scenario "$tmp/circle.json"
    local run=()
    "$bin/cfguard-outage" >"$tmp/$name-outage.log" 2>&1 & run+=($!)
    "$bin/cfguard-arbiter" --config "$scenarios/../arbiter-sim.json" \
        >"$tmp/$name-arbiter.log" 2>&1 & run+=($!)
    "$bin/cfguard-gateway" --uri "cf1=${uris[0]}" "$@" >"$tmp/$name-gateway.log" 2>&1 & run+=($!)
    pids+=("${run[@]}")
    wait "$sim" || fail "cfguard-sim serve failed ($name)"
    kill -TERM "${run[@]}"
    wait "${run[@]}" || true
    mv "$tmp/sim.out" "$tmp/$name.out"
}
fly corrected
fly drifting --config "$tmp/off.json"

grep -q 'cf1 scalar_freq active' "$tmp/corrected-outage.log" || fail "no outage detected"
grep -q 'cf1: positions lost during the override: correcting' "$tmp/corrected-gateway.log" \
    || fail "the gateway did not correct the plan"
grep -q 'correcting' "$tmp/drifting-gateway.log" && fail "corrected with the observer off"
python3 - "$tmp/corrected.out" "$tmp/drifting.out" <<'PY' || fail "ground distances"
import json, sys
corrected, drifting = (json.loads(open(f).read().splitlines()[0]) for f in sys.argv[1:3])
for name, r in (("corrected", corrected), ("drifting", drifting)):
    assert r["ground_distance_m"] is not None and r["landed_at_s"] is not None, f"{name}: {r}"
    assert not r["crashed"], f"{name} crashed: {r}"
assert corrected["ground_distance_m"] < 1.0, corrected
assert drifting["ground_distance_m"] > 2.0, drifting
print("ground distance corrected", corrected["ground_distance_m"], "m, drifting",
      drifting["ground_distance_m"], "m")
PY
echo "velocity_observer_test: ok"
