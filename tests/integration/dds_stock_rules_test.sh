#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# User rules and the deck check live on stock firmware: cfguard-sim serve --stock with three
# vehicles whose fault comes at 8 s: a battery that sags 1 V, a user module whose heartbeat
# (user.counter) stops, and a Flow deck that comes loose. cfguard-gateway logs the rules'
# variables and, for the vehicle with a Flow deck at boot, range.zrange at 10 Hz on
# cfguard/telemetry/values; cfguard-deck evaluates config/examples/user-rules.json and the
# deck's liveness; cfguard-arbiter decides, the gateway lands each with stock commands. Each
# vehicle gets its own fault, at its own time, and no other.
# Usage: dds_stock_rules_test.sh BIN_DIR SCENARIO_DIR CONFIG_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
config=$3/examples/user-rules.json
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 3 --stock --speed 2 --duration 14 --scenario "$scenarios/battery-sag-hover.json" \
    --scenario "$scenarios/user-check-stop-hover.json" \
    --scenario "$scenarios/deck-detach-hover.json"
"$bin/cfguard-deck" --config "$config" >"$tmp/deck.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$config" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard" echo values --count 5 >"$tmp/values.jsonl" 2>"$tmp/echo_values.log" & pids+=($!)
"$bin/cfguard-gateway" --config "$config" --uri "battery=${uris[0]}" --uri "user=${uris[1]}" \
    --uri "deck=${uris[2]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
python3 - "$tmp/sim.out" "$tmp/faults.jsonl" "$tmp/values.jsonl" <<'PY' || fail "stock rule checks"
import json, sys
battery, user, deck = [json.loads(l) for l in open(sys.argv[1])]
faults = [json.loads(l) for l in open(sys.argv[2])]
values = [json.loads(l) for l in open(sys.argv[3])]
assert values and all("values" in v for v in values), values
assert any("pm.vbat" in v["values"] for v in values), values
def first(vehicle):
    active = [f for f in faults if f["vehicle"] == vehicle and f["active"]]
    assert active, f"no fault for {vehicle}: {faults}"
    kinds = {(f["kind"], f["channel"]) for f in active}
    return active[0], kinds
f, kinds = first("battery")
assert kinds == {("user", "low_battery")}, kinds
t = f["t_us"] / 1e6
# The sag at 8.0 s, seen in the next 10 Hz sample.
assert 8.0 <= t <= 8.15, f"low_battery at {t} s"
assert f["statistic"] < 3.2 and f["threshold"] == 3.2, f
f, kinds = first("user")
assert kinds == {("user", "user_alive")}, kinds
t = f["t_us"] / 1e6
# The counter's last step at 8.0 s, a second still (seen by the 20 Hz evaluation or a sample).
assert 8.9 <= t <= 9.15, f"user_alive at {t} s"
f, kinds = first("deck")
assert kinds == {("ow", "range.zrange")}, kinds
assert f["detector"] == "deck", f
t = f["t_us"] / 1e6
# The ranger's last reading before 8.0 s, sampled at 10 Hz, then a second still.
assert 8.8 <= t <= 9.15, f"range.zrange still at {t} s"
for name, v in (("battery", battery), ("user", user), ("deck", deck)):
    assert v["landed_at_s"] is not None and v["landed_at_s"] < 14.0, f"{name} did not land: {v}"
    print(f"{name}: landed at {v['landed_at_s']} s")
PY
grep -q 'battery -> levelout_then_descent (user)' "$tmp/arbiter.log" || fail "no action for battery"
grep -q 'deck -> descent (ow)' "$tmp/arbiter.log" || fail "no descent decided for deck"
