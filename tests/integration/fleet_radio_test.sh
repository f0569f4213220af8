#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The links of several flying vehicles lost at once name what they share (docs/fleet.md): three
# simulated vehicles hover through one gateway (their radio: udp://127.0.0.1); the arbiter runs
# with arbiter.fleet.links on and no hold. First the gateway is SIGSTOPped for 2.5 s: every
# vehicle's link status falls silent past the link reader's 2 s deadline, and the arbiter
# publishes gateway_down on the gateway (its participant, cfguard-gateway@host) covering all
# three and raises it for each (alert, the default); once the gateway resumes, the cause clears,
# and no radio was lost. Then the simulator is SIGSTOPped for 3 s: the gateway, still talking,
# reports the three links lost, the arbiter publishes radio_down on udp://127.0.0.1 covering
# them, and it clears once they are up again. Before the stops, nothing.
# Usage: fleet_radio_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

# No hold: a stop of 2.5 s is about all the participants' 3 s lease allows: stopped longer, the
# gateway stops itself to start afresh (docs/dds.md, "A stalled process").
echo '{"arbiter": {"fleet": {"links": true, "hold_ms": 0}}}' >"$tmp/arbiter.json"
serve_vehicles 3 --duration 40 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/hover.json" --scenario "$scenarios/hover.json"
"$bin/cfguard-arbiter" --config "$tmp/arbiter.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fleet >"$tmp/fleet.jsonl" 2>"$tmp/echo_fleet.log" & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "a=${uris[0]}" --uri "b=${uris[1]}" --uri "c=${uris[2]}" \
    >"$tmp/gateway.log" 2>&1 &
gateway=$!
pids+=("$gateway")
wait_for "$tmp/arbiter.log" 'on the same radio radio_down (alert), their link statuses from the same gateway gateway_down (alert)' 10 ||
    fail "the arbiter did not say that lost links are on"
for v in a b c; do
    wait_for "$tmp/gateway.log" "$v: connected" 10 || fail "$v did not connect"
done
sleep 6  # in the air from 2.5 s of their flights, and heard flying by the arbiter
[[ ! -s $tmp/fleet.jsonl ]] || fail "a common cause before the stop: $(cat "$tmp/fleet.jsonl")"
# The gateway stops, within the lease: stopped longer it would stop itself to start afresh.
kill -STOP "$gateway"
sleep 2.5
kill -CONT "$gateway"
wait_for "$tmp/fleet.jsonl" '"active":false' 20 ||
    fail "gateway_down never cleared: $(cat "$tmp/fleet.jsonl")"
sleep 3  # the vehicles' blocks set up again (they dropped them): no radio lost meanwhile
cp "$tmp/fleet.jsonl" "$tmp/fleet-gateway.jsonl"
cp "$tmp/faults.jsonl" "$tmp/faults-gateway.jsonl"
# The simulator stops: the gateway reports the links lost, the radio they share.
kill -STOP "$sim"
sleep 3
kill -CONT "$sim"
wait_count "$tmp/fleet.jsonl" '"active":false' 2 30 ||
    fail "radio_down never cleared: $(cat "$tmp/fleet.jsonl")"
sleep 0.5
python3 - "$tmp/fleet-gateway.jsonl" "$tmp/faults-gateway.jsonl" "$tmp/fleet.jsonl" \
    "$tmp/faults.jsonl" <<'PY' || fail "fleet checks"
import json, sys
def lines(path):
    return [json.loads(l) for l in open(path)]
def check(fleet, faults, kind, evidence, subject_ok, what):
    assert fleet and all(f["kind"] == kind and subject_ok(f["subject"]) for f in fleet), fleet
    raised = [f for f in fleet if f["active"]]
    assert raised and not fleet[-1]["active"], fleet
    subject = raised[-1]["subject"]
    covered = sorted(e["vehicle"] for e in raised[-1]["covered"])
    assert covered == ["a", "b", "c"], raised[-1]
    assert all(e["kind"] == evidence and e["channel"] == subject for e in raised[-1]["covered"]), raised[-1]
    onsets = [e["onset_ns"] for e in raised[-1]["covered"]]
    assert max(onsets) - min(onsets) < 2e9, f"the {what} {onsets} were not within the 2 s window"
    for v in "abc":
        mine = [(f["kind"], f["channel"], f["active"]) for f in faults if f["vehicle"] == v]
        assert mine == [(kind, subject, True), (kind, subject, False)], (v, mine)
    print(f"{kind} {subject} raised covering {covered}, {what} {(max(onsets) - min(onsets)) / 1e6:.0f} ms apart; cleared")
    return subject
gateway_fleet, gateway_faults = lines(sys.argv[1]), lines(sys.argv[2])
gateway = check(gateway_fleet, gateway_faults, "gateway_down", "link_silent",
                lambda s: s.startswith("cfguard-gateway@"), "silences")
fleet, faults = lines(sys.argv[3]), lines(sys.argv[4])
check(fleet[len(gateway_fleet):], faults[len(gateway_faults):], "radio_down", "link_lost",
      lambda s: s == "udp://127.0.0.1", "losses")
print(gateway, file=open(sys.argv[1] + ".subject", "w"))
PY
gateway_name=$(cat "$tmp/fleet-gateway.jsonl.subject")
grep -q "common cause gateway_down $gateway_name raised: 2 vehicle(s)" "$tmp/arbiter.log" ||
    fail "the arbiter did not log the gateway's cause"
grep -q 'common cause radio_down udp://127.0.0.1 raised: 2 vehicle(s)' "$tmp/arbiter.log" ||
    fail "the arbiter did not log the radio's cause"
for v in a b c; do
    grep -q "$v -> alert (gateway_down)" "$tmp/arbiter.log" || fail "no alert for $v's gateway"
    grep -q "$v -> alert (radio_down)" "$tmp/arbiter.log" || fail "no alert for $v's radio"
done
echo "PASS"
