#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The loop on stock firmware: cfguard-sim serve --stock (no supervisor extension, so no
# innovation stream and no override packet), cfguard-unbalance (stock vehicles still send their
# IMU), cfguard-arbiter, cfguard-gateway. The unbalance detector is killed: the arbiter raises
# detector_lost, whose levelout_then_descent the gateway must fly by streaming the plan's
# commander setpoints, moving on to the descent when the arbiter does, and hand that descent
# (straight down: it fits) to the vehicle's high-level commander; the vehicle must land softly.
# Usage: dds_stock_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 1 --stock --duration 20 --scenario "$scenarios/hover.json"

"$bin/cfguard-unbalance" >"$tmp/unbalance.log" 2>&1 & pids+=($!); unbalance=$!
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard-gateway" --uri "stock=${uris[0]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

# Flying, and the detector covering the vehicle (its heartbeat names it), before the kill.
sleep 6
kill -9 "$unbalance"
wait "$unbalance" 2>/dev/null || true

wait "$sim" || fail "cfguard-sim serve failed"
python3 - "$tmp/sim.out" <<'PY' || fail "landing check"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
assert len(rows) == 1, rows
r = rows[0]
# Killed at ~6 s: the 500 ms lease, the levelout held for the 3 s transition window, about
# 1-2 s of descent.
assert r["landed_at_s"] is not None and 7.0 < r["landed_at_s"] < 16.0, f"did not land: {r}"
assert not r["crashed"], f"crashed: {r}"
# The planner's landing comes to rest on the floor (a streamed descent arrives at its
# descent_velocity, 0.7 m/s).
assert r["touchdown_mps"] < 0.5, f"landed hard: {r}"
print("landed at", r["landed_at_s"], "touchdown", r["touchdown_mps"])
PY
grep -q 'detector cfguard-unbalance@.* lost' "$tmp/arbiter.log" || fail "detector_lost not raised"
grep -q 'stock: override .* on stock firmware: levelout_then_descent for detector_lost' \
    "$tmp/gateway.log" || fail "the gateway did not stream the override"
grep -q "stock -> levelout_then_descent (detector_lost), phase descent" "$tmp/arbiter.log" \
    || fail "the arbiter never moved the levelout on to the descent"
grep -q "stock: descent handed to the vehicle's high-level commander: LAND_2" "$tmp/gateway.log" \
    || fail "the descent was not handed to the high-level commander"
echo "dds_stock_test: ok"
