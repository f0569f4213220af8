#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The links of several flying vehicles lost at once are their radio down (docs/fleet.md): three
# simulated vehicles hover through one gateway (their radio: udp://127.0.0.1); the arbiter runs
# with arbiter.fleet.links on and no hold. The gateway is SIGSTOPped for 2.5 s: every vehicle's link status
# falls silent past the link reader's 2 s deadline, the arbiter publishes radio_down on
# udp://127.0.0.1 covering all three and raises it for each (alert, the default); once the
# gateway resumes and their links are up again, the cause clears. Before the stop, nothing.
# Usage: fleet_radio_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

# No hold: a stop of 2.5 s is about all the participants' 3 s lease allows: stopped longer, the
# gateway stops itself to start afresh (docs/dds.md, "A stalled process").
echo '{"arbiter": {"fleet": {"links": true, "hold_ms": 0}}}' >"$tmp/arbiter.json"
serve_vehicles 3 --duration 30 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/hover.json" --scenario "$scenarios/hover.json"
"$bin/cfguard-arbiter" --config "$tmp/arbiter.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fleet >"$tmp/fleet.jsonl" 2>"$tmp/echo_fleet.log" & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "a=${uris[0]}" --uri "b=${uris[1]}" --uri "c=${uris[2]}" \
    >"$tmp/gateway.log" 2>&1 &
gateway=$!
pids+=("$gateway")
wait_for "$tmp/arbiter.log" 'flying ones losing their links on the same radio radio_down (alert)' 10 ||
    fail "the arbiter did not say that lost links are on"
for v in a b c; do
    wait_for "$tmp/gateway.log" "$v: connected" 10 || fail "$v did not connect"
done
sleep 6  # in the air from 2.5 s of their flights, and heard flying by the arbiter
[[ ! -s $tmp/fleet.jsonl ]] || fail "a common cause before the stop: $(cat "$tmp/fleet.jsonl")"
kill -STOP "$gateway"
sleep 2.5
kill -CONT "$gateway"
wait_for "$tmp/fleet.jsonl" '"active":false' 20 || fail "radio_down never cleared: $(cat "$tmp/fleet.jsonl")"
sleep 0.5
python3 - "$tmp/fleet.jsonl" "$tmp/faults.jsonl" <<'PY' || fail "fleet radio checks"
import json, sys
fleet = [json.loads(l) for l in open(sys.argv[1])]
faults = [json.loads(l) for l in open(sys.argv[2])]
assert all((f["kind"], f["subject"]) == ("radio_down", "udp://127.0.0.1") for f in fleet), fleet
raised = [f for f in fleet if f["active"]]
assert raised and not fleet[-1]["active"], fleet
covered = sorted(e["vehicle"] for e in raised[-1]["covered"])
assert covered == ["a", "b", "c"], raised[-1]
assert all(e["kind"] == "link_lost" and e["channel"] == "udp://127.0.0.1" for e in raised[-1]["covered"]), raised[-1]
onsets = [e["onset_ns"] for e in raised[-1]["covered"]]
assert max(onsets) - min(onsets) < 2e9, f"the silences {onsets} were not within the 2 s window"
for v in "abc":
    mine = [(f["kind"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
    assert mine == [("radio_down", "udp://127.0.0.1", True), ("radio_down", "udp://127.0.0.1", False)], (v, mine)
print(f"radio_down udp://127.0.0.1 raised covering {covered}, silences {(max(onsets) - min(onsets)) / 1e6:.0f} ms apart; cleared")
PY
grep -q 'common cause radio_down udp://127.0.0.1 raised: 2 vehicle(s)' "$tmp/arbiter.log" ||
    fail "the arbiter did not log the cause"
for v in a b c; do
    grep -q "$v -> alert (radio_down)" "$tmp/arbiter.log" || fail "no alert decided for $v"
done
echo "PASS"
