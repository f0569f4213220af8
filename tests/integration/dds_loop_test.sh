#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The whole loop as separate processes over DDS on one isolated domain: cfguard-sim serve with
# three vehicles (nominal, 8 sigma_R sweep noise from 8 s, total Lighthouse outage from 8 s),
# cfguard-gateway, cfguard-residual, cfguard-outage, cfguard-arbiter. Checks that the faulty
# vehicles are detected, overridden and land, that the nominal one is left alone, and that a
# detector killed with SIGKILL is reported lost by the arbiter within a second.
# Usage: dds_loop_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 3 --speed 2 --duration 15 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/noise-hover.json" --scenario "$scenarios/outage-hover.json"

"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 & pids+=($!); residual=$!
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!); outage=$!
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard-gateway" --uri "nominal=${uris[0]}" --uri "noisy=${uris[1]}" \
    --uri "dark=${uris[2]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
python3 - "$tmp/sim.out" <<'PY' || fail "landing checks"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
assert len(rows) == 3, rows
nominal, noisy, dark = rows
assert nominal["ground_distance_m"] is None, f"the nominal vehicle was overridden: {nominal}"
assert nominal["landed_at_s"] is None, f"the nominal vehicle came down: {nominal}"
for name, r in (("noisy", noisy), ("dark", dark)):
    assert r["ground_distance_m"] is not None, f"{name}: no override reached the vehicle: {r}"
    assert r["landed_at_s"] is not None and r["landed_at_s"] < 14.0, f"{name}: did not land: {r}"
# The arbiter runs the default config, whose fallback base thrust (34 000, 75 % of this
# vehicle's hover) would drop the noisy one at about 2.4 m/s: a soft run-test descent shows the
# gateway's State.thrust reached the arbiter, which took 98.5 % of it.
assert not noisy["crashed"] and noisy["touchdown_mps"] < 1.0, f"noisy fell: {noisy}"
print("landed:", noisy["landed_at_s"], dark["landed_at_s"], "noisy at", noisy["touchdown_mps"])
PY
grep -q 'noisy run_test active on sweep' "$tmp/residual.log" || fail "no run_test fault for noisy"
grep -q 'dark scalar_freq active' "$tmp/outage.log" || fail "no scalar_freq fault for dark"
grep -q 'nominal' "$tmp/residual.log" "$tmp/outage.log" && fail "a fault for the nominal vehicle"
grep -q 'noisy -> descent (run_test)' "$tmp/arbiter.log" || fail "no descent decided for noisy"
grep -q 'noisy -> descent (run_test).* raw descent at [0-9]* (98.5 % of its hover thrust' \
    "$tmp/arbiter.log" || fail "the noisy vehicle's raw descent is not relative to its hover thrust"
grep -q 'absolute base_thrust' "$tmp/arbiter.log" && fail "a descent on the absolute base thrust"
grep -q 'dark -> descent (scalar_freq)' "$tmp/arbiter.log" || fail "no descent decided for dark"
grep -q 'noisy: override .* acked by the vehicle: delivered' "$tmp/gateway.log" \
    || fail "no delivered ack for noisy"

# Stopped cleanly, the outage service says what it processed: samples in time order. States and
# innovations are separate topics; a scheduling stall of the loaded 2-core machine can deliver
# one topic's backlog after the other's, which costs tens of samples (measured over 17 runs: 0
# in most, 30-45 of ~20 500 in three, also with the previous release). An ordering bug
# would reject thousands: the bound is 0.5 % of what was accepted.
kill -TERM "$outage"
wait "$outage" || fail "cfguard-outage did not stop cleanly"
line=$(grep stopping "$tmp/outage.log" || true)
accepted=$(sed -n 's/.*stopping: \([0-9]*\) samples accepted.*, 3 vehicles.*/\1/p' <<<"$line")
rejected=$(sed -n 's/.*samples accepted, \([0-9]*\) rejected.*, 3 vehicles.*/\1/p' <<<"$line")
[[ -n $accepted && -n $rejected && $((rejected * 200)) -le $accepted ]] \
    || fail "samples out of order: $line"

# A detector killed outright: the arbiter sees its heartbeat lease (500 ms) run out and raises
# detector_lost within 1 s. Timed by the arbiter's own log stamp, not by when this loop looks.
killed=$(date +%s%N)
kill -9 "$residual"
for _ in $(seq 60); do
    grep -q 'detector cfguard-residual@.* lost' "$tmp/arbiter.log" && break
    sleep 0.05
done
lost=$(grep -m1 'detector cfguard-residual@.* lost' "$tmp/arbiter.log" || true)
[[ -n $lost ]] || fail "detector_lost not raised"
stamp=$(sed -n 's/^\[\([0-9-]* [0-9:.]*\)\].*/\1/p' <<<"$lost")
logged=$(date -d "$stamp" +%s%N) || fail "no time stamp on: $lost"
ms=$(( (logged - killed) / 1000000 ))
[[ $ms -le 1000 ]] || fail "detector_lost took $ms ms"
wait "$residual" 2>/dev/null || true
echo "dds_loop_test: ok (detector_lost seen within $ms ms of SIGKILL)"
