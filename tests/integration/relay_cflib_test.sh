#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A lab's own cflib script flies a vehicle through cfguard-gateway's relay while cfguard
# watches it: cfguard-sim serve with a commanded vehicle (on the floor until told), cfguard-
# arbiter, the gateway with --relay, and the official Python client (../shared/tools/cflib)
# connecting to the relay as to a Crazyflie. MODE extension: the vehicle has the cfguard
# extension and gets 8 sigma_R of sweep noise at 14 s (cfguard-residual); MODE stock: stock
# firmware, its Lighthouse lost at 14 s (cfguard-outage), the gateway's own stock override. The script must connect (TOCs from the gateway), read and write a param, log,
# take off and go to a point; once cfguard overrides the vehicle the client must be told on its
# console, its go-to upwards must not reach the vehicle, its emergency stop must, and it must
# be told when the override ends.
# Usage: relay_cflib_test.sh BIN_DIR SCENARIO_DIR CONFIG_DIR CFLIB_DIR MODE PORT
#        (CFGUARD_DOMAIN set by ctest)
# Exit 77 (skipped) without cflib or Debian's python3-usb, unless CFGUARD_REQUIRE_CFLIB=1.
set -euo pipefail
bin=$1
scenarios=$2
config=$3
cflib=$4
mode=$5
relay_port=$6
here=$(dirname "${BASH_SOURCE[0]}")
source "$here/processes.sh"
python=/usr/bin/python3  # Debian's, with python3-usb (deploy/bootstrap.sh)
if [[ ! -f $cflib/cflib/crtp/udpdriver.py ]] || ! "$python" -c 'import usb, numpy' 2>/dev/null; then
    [[ ${CFGUARD_REQUIRE_CFLIB:-} == 1 ]] && fail "no cflib in $cflib (or no python3-usb)"
    echo "skipped: no cflib in $cflib (or no python3-usb)"
    exit 77
fi

if [[ $mode == stock ]]; then
    fault='{"type": "lighthouse_outage", "at_s": 14.0}'
    detector=cfguard-outage
    stock=--stock
else
    fault='{"type": "sweep_noise", "sigma_multiple": 8.0, "at_s": 14.0}'
    detector=cfguard-residual
    stock=
fi
cat >"$tmp/commanded-fault.json" <<JSON
{"vehicle": "cf1", "duration_s": 60, "seed": 12, "trajectory": {"type": "commanded"},
 "faults": [$fault]}
JSON
serve_vehicles 1 $stock --duration 40 --scenario "$tmp/commanded-fault.json"
"$bin/$detector" >"$tmp/detector.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$config/arbiter-sim.json" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo link >"$tmp/links.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "cf1=${uris[0]}" --relay "cf1=$relay_port" \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)
wait_for "$tmp/gateway.log" "relay on udp port $relay_port" 10 || fail "the relay did not open"
"$bin/cfguard" watch --interval 1 --json "$tmp/watch.json" >"$tmp/watch.out" 2>"$tmp/watch.log" &
watch=$!
pids+=("$watch")

PYTHONPATH="$cflib:$cflib/shim" timeout 90 "$python" "$here/relay_cflib_client.py" \
    "udp://127.0.0.1:$relay_port" "$tmp/cache" >"$tmp/client.out" 2>"$tmp/client.log" ||
    fail "the cflib script failed"
sleep 1
kill -INT "$watch"
wait "$watch" || fail "cfguard watch failed"
grep -q 'client attached through the relay (udp port '"$relay_port"')' "$tmp/watch.out" ||
    fail "cfguard watch did not show the client"
grep -Eq '^ +[0-9.]+ s  cf1 .* client( \([0-9]+ held\))?$' "$tmp/watch.out" ||
    fail "cfguard watch's lines do not mark the client"
grep -q '"relay_client": true' "$tmp/watch.json" || fail "cfguard watch's summary has no client"
"$python" - "$tmp/client.out" "$tmp/links.jsonl" "$tmp/sim.out" \
    "$relay_port" <<'PY' || fail "relay checks"
import json, sys
c = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
print(json.dumps(c))
links = [json.loads(l) for l in open(sys.argv[2])]
def check(cond, what):
    assert cond, f"{what}: {c}"
check(c["connect_cold_s"] < 5.0 and c["connect_cached_s"] < 2.0, "connect times")
check(c["estimator"] == 2, "param read (the Kalman estimator)")
check(c["en_high_level"] == 1, "param written and read back")
check(abs(c["z_after_takeoff"] - 0.5) < 0.1, "the client's take-off flew the vehicle")
check(abs(c["x_after_go_to"] - 0.3) < 0.1 and abs(c["z_after_go_to"] - 0.5) < 0.1,
      "the client's go-to flew it")
check(c["told_held"], "the client was told its commands are held back")
check(c["z_max_while_held"] < c["z_at_hold"] + 0.05, "held setpoints up reached the vehicle")
check(c["z_at_estop"] > 0.05 and c["m1_before_estop"] > 0,
      "the vehicle was down before the emergency stop could be tried")
check(c["locked_after_estop_s"] is not None and c["locked_after_estop_s"] < 0.3,
      "the client's emergency stop did not lock the vehicle")
check(c["told_released"], "the client was told the override ended")
attached = [l for l in links if l["client_attached"]]
assert attached and all(l["relay_port"] == int(sys.argv[4]) for l in attached), \
    "no client on the link topic"
assert max(l["client_held"] for l in links) >= 10, "the link topic counts no held commands"
PY
grep -q 'cf1 -> ' "$tmp/arbiter.log" || fail "no override decided"
grep -E " client|relay" "$tmp/watch.out" | tail -n 6
