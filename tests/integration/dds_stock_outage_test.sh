#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The outage detector live on stock firmware: cfguard-sim serve --stock (no innovation stream)
# with a nominal vehicle, one whose Lighthouse goes dark at 8 s and one that loses base station 1
# at 8 s while station 0 stays, and one whose Lighthouse deck comes loose at 8 s (its station
# map frozen, only its position variance growing); cfguard-gateway publishes
# each vehicle's lighthouse.bsActive in its state, cfguard-outage watches it as the
# `lighthouse` channel, cfguard-arbiter decides, the gateway lands the dark one with stock
# commands. The outage must come 1.1 s after the last station in use (8.0 s plus the
# firmware's 100 ms map), for the dark vehicle only; the one-station loss is the warning
# station_lost on bs1, 1.1 s after the station's last use, never an outage, and it flies on;
# the lost deck is an outage 1.1 s after its last position although bsActive still says 0b11.
# Usage: dds_stock_outage_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 4 --stock --speed 2 --duration 16 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/outage-hover.json" --scenario "$scenarios/outage-partial-hover.json" \
    --scenario "$scenarios/lighthouse-deck-lost-hover.json"
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "nominal=${uris[0]}" --uri "dark=${uris[1]}" \
    --uri "partial=${uris[2]}" --uri "deckless=${uris[3]}" \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
python3 - "$tmp/sim.out" "$tmp/faults.jsonl" <<'PY' || fail "stock outage checks"
import json, sys
nominal, dark, partial, deckless = [json.loads(l) for l in open(sys.argv[1])]
faults = [json.loads(l) for l in open(sys.argv[2])]
assert all(f["vehicle"] != "nominal" for f in faults), f"a fault for the nominal vehicle: {faults}"
lost = [f for f in faults if f["vehicle"] == "partial"]
assert [(f["kind"], f["channel"], f["active"]) for f in lost] == [("station_lost", "bs1", True)], lost
t = lost[0]["t_us"] / 1e6
assert 9.1 <= t <= 9.4, f"station 1 lost at {t} s, expected 1.1 s after its last use at ~8.1 s"
assert partial["landed_at_s"] is None, f"a warning landed it: {partial}"
print(f"partial: station_lost bs1 at {t:.2f} s, still flying")
lost_deck = [f for f in faults if f["vehicle"] == "deckless" and f["active"]]
assert lost_deck and (lost_deck[0]["kind"], lost_deck[0]["channel"]) == ("scalar_freq", "lighthouse"), lost_deck
t = lost_deck[0]["t_us"] / 1e6
assert 9.0 <= t <= 9.3, f"the lost deck's outage at {t} s, expected 1.1 s after its last position at 8.0 s"
assert deckless["landed_at_s"] is not None, f"deckless did not land: {deckless}"
print(f"deckless: outage at {t:.2f} s with a frozen station map, landed at {deckless['landed_at_s']} s")
faults = [f for f in faults if f["vehicle"] == "dark"]
assert all(f["kind"] != "station_lost" for f in faults), faults
outages = [f for f in faults if f["detector"] == "outage" and f["active"]]
assert outages, f"no outage for dark: {faults}"
first = outages[0]
assert first["channel"] == "lighthouse", first
t = first["t_us"] / 1e6
# 1.1 s after the last logged angle that moved (~8.0 s); bsActive alone would say 8.1 s.
assert 9.0 <= t <= 9.4, f"outage at {t} s, expected 1.1 s after the last position at ~8.0 s"
assert nominal["landed_at_s"] is None and nominal["ground_distance_m"] is None, nominal
# Overridden and down: the outage's descent is the thesis' blind raw-thrust descent, which this
# vehicle ends at about 1 m/s on the extension path too (dds_loop asserts no softness for it).
assert dark["landed_at_s"] is not None and dark["landed_at_s"] < 12.0, f"dark did not land: {dark}"
print(f"dark: outage at {t:.2f} s, landed at {dark['landed_at_s']} s")
PY
grep -q 'dark -> descent (scalar_freq)' "$tmp/arbiter.log" || fail "no descent decided for dark"
