#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The official client through cfguard-gateway's relay on the real Crazyflie firmware (SITL
# 2024.04, protocol 7): cflib connects to the relay with an empty cache (the TOCs served from
# the gateway's copy), reads and writes a param, logs, takes off with the high-level commander
# (the firmware's motors spin) and stops with the emergency stop (the firmware locks), while
# the gateway keeps publishing the vehicle. It also asks for more log blocks than the firmware
# holds: the firmware refuses one itself, and what runs goes on.
# Usage: relay_sitl_test.sh BIN_DIR SITL_DIR BUILD_DIR CFLIB_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
here=$(dirname "${BASH_SOURCE[0]}")
source "$here/../integration/processes.sh"
source "$here/sitl.sh"
cflib=$4
python=/usr/bin/python3
if [[ ! -f $cflib/cflib/crtp/udpdriver.py ]] || ! "$python" -c 'import usb, numpy' 2>/dev/null; then
    [[ ${CFGUARD_REQUIRE_CFLIB:-} == 1 ]] && fail "no cflib in $cflib (or no python3-usb)"
    echo "skipped: no cflib in $cflib (or no python3-usb)"
    exit 77
fi
sitl_require "$2" "$3"
# The official client resends nothing over UDP: a slower IMU keeps the SITL's input queue from
# dropping its requests (sitl.sh).
sitl_start real 29860 29960 200
for attempt in $(seq 10); do  # until the firmware's CRTP tasks answer
    "$bin/cfguard" link udp://127.0.0.1:29860 --no-cache >/dev/null 2>"$tmp/link.log" && break
    [[ $attempt -eq 10 ]] && fail "cfguard link: $(cat "$tmp/link.log")"
    sleep 0.5
done
"$bin/cfguard-gateway" --uri real=udp://127.0.0.1:29860 --relay real=29861 \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)
wait_for "$tmp/gateway.log" "relay on udp port 29861" 30 || fail "the gateway did not connect"

# Even so the SITL's link queue drops a request now and then, and the official client then waits
# for good: a client that hangs gets a fresh firmware and another try, three in all (each try's
# traceback is kept in client-N.log).
for attempt in 1 2 3; do
    PYTHONPATH="$cflib:$cflib/shim" timeout 60 "$python" "$here/relay_sitl_client.py" \
        udp://127.0.0.1:29861 "$tmp/cache" >"$tmp/client.out" 2>"$tmp/client.log" && break
    [[ $attempt -eq 3 ]] && fail "the cflib script failed three times"
    cp "$tmp/client.log" "$tmp/client-$attempt.log"
    connects=$(grep -c 'connected to udp' "$tmp/gateway.log")
    sitl_stop real
    sitl_start real 29860 29960 200
    wait_count "$tmp/gateway.log" 'connected to udp' $((connects + 1)) 60 ||
        fail "the gateway did not reconnect to the restarted firmware"
done
timeout 10 "$bin/cfguard" echo state --count 20 >"$tmp/state.jsonl" 2>"$tmp/echo.log" ||
    fail "the gateway stopped publishing the vehicle"
gateway_blocks=$(grep -o 'logging [0-9]* variables in [0-9]* blocks' "$tmp/gateway.log" |
    tail -1 | awk '{print $5}')
[[ -n $gateway_blocks ]] || fail "the gateway did not say how many log blocks it holds"
"$python" - "$tmp/client.out" "$gateway_blocks" <<'PY' || fail "relay checks on the firmware"
import json, sys
c = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
gateway_blocks = int(sys.argv[2])
print(json.dumps(c))
def check(cond, what):
    assert cond, f"{what}: {c}"
check(c["log_toc"] == 387, "the firmware's log TOC, served by the gateway")
check(c["estimator"] == 2, "param read (the Kalman estimator)")
check(c["en_high_level"] == 1, "param written and read back")
check(c["can_fly_s"] is not None, "the firmware never said it can fly")
check(c["motors_on_after_takeoff_s"] is not None, "the take-off did not spin the motors")
check(c["locked_after_estop_s"] is not None, "the emergency stop did not lock the firmware")
# The firmware holds 16 log blocks (log.c LOG_MAX_BLOCKS): the gateway's, the client's "sup",
# then as many of the client's as fit; the next one is the firmware's own ENOMEM, and "sup"
# goes on at its 50 Hz.
check(c["fill_refused"] == "No more memory available", "the firmware's refusal of a block")
check(gateway_blocks + 1 + c["fill_created"] == 16, f"16 blocks with the gateway's {gateway_blocks}")
check(c["sup_samples_after_refusal"] >= 10, "the client's running block after the refusal")
PY
