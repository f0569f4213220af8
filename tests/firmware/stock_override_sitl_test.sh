#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The stock override path on the real Crazyflie firmware: each case of
# stock_override_sitl_test on a fresh SITL process (its supervisor locks after a landing), and
# the truth table of docs/protocol.md from their `truth:` lines.
# The Lighthouse case first has the official client write a base station into the firmware.
# Usage: stock_override_sitl_test.sh TEST_BINARY SITL_DIR BUILD_DIR CFLIB_DIR
set -euo pipefail
test_bin=$1
cflib=$4
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export CFGUARD_DOMAIN=0  # processes.sh wants one; nothing here uses DDS
source "$(dirname "${BASH_SOURCE[0]}")/../integration/processes.sh"
source "$(dirname "${BASH_SOURCE[0]}")/sitl.sh"
sitl_require "$2" "$3"
cases=(AStraightDescentLandsUnderTheHighLevelCommander AStreamedDescentFliesUntilItsStopSetpoint
       TheStopSetpointCutsTheMotorsAtOnce FreefallIsTheEmergencyStopAndLocksTheSupervisor
       Outage:AFlyingVehicleWhoseDeckSeesNoLightIsATotalOutage
       Lighthouse:TheStationTheOfficialClientWroteIsReadAtConnect)
run_case() {  # run_case FILTER CASE: the test binary on the SITL, its output in $tmp/CASE.log
    CFGUARD_SITL_URI=udp://127.0.0.1:29870 "$test_bin" --gtest_filter="$1" >"$tmp/$2.log" 2>&1
}
for c in "${cases[@]}"; do
    # The official client's case gets a 200 Hz IMU, as the relay's: at 1 kHz the SITL's link
    # queue drops one of its requests often enough that five tries of 20 s have all failed.
    imu_hz=1000
    [[ $c == Lighthouse:* ]] && imu_hz=200
    sitl_start "$c" 29870 29970 "$imu_hz"
    unset CFGUARD_SITL_LIGHTHOUSE_WRITTEN
    if [[ $c == Lighthouse:* ]]; then
        if [[ ! -f $cflib/cflib/crazyflie/mem/lighthouse_memory.py ]]; then
            [[ ${CFGUARD_REQUIRE_CFLIB:-} == 1 ]] && fail "no cflib in $cflib"
            echo "skipped $c: no cflib in $cflib"
            sitl_stop "$c"
            continue
        fi
        written=
        # The firmware's CRTP tasks may still be starting, and the official client, which resends
        # nothing over UDP, waits for good on a request the SITL dropped (sitl.sh): each try
        # gets 20 s.
        for attempt in 1 2 3 4 5; do
            written=$(PYTHONPATH=$cflib:$cflib/shim timeout 20 /usr/bin/python3 \
                "$here/lighthouse_write_sitl.py" \
                udp://127.0.0.1:29870 "$here/../fixtures/lighthouse_memory" 2>"$tmp/$c.cflib") && break
            sleep 1
        done
        [[ $written == written ]] || fail "$c: cflib could not write: $(tail -5 "$tmp/$c.cflib")"
        export CFGUARD_SITL_LIGHTHOUSE_WRITTEN=1
    fi
    # A case is FirmwareStockOverride.NAME, or SUITE:NAME for FirmwareStockSUITE.NAME.
    filter="FirmwareStockOverride.$c"
    [[ $c == *:* ]] && filter="FirmwareStock${c%%:*}.${c#*:}"
    if ! run_case "$filter" "$c"; then
        # The cases time the firmware's replies (the landing hand-over waits 150 ms for one),
        # and a SITL here runs behind real time: its Kalman filter reports prediction rates of
        # 91-98 of its 100 Hz even idle (10 warnings in 15 s), and once in a full suite's run
        # the hand-over's reply came too late. So a case (not a SUITE: one, whose firmware was
        # prepared first) runs once more on a fresh SITL; a second failure fails.
        [[ $c != *:* ]] || fail "$c: $(tail -30 "$tmp/$c.log")"
        echo "sitl: $c failed ($(grep -m1 -A3 'Failure' "$tmp/$c.log" | tr '\n' ' ')); running it again"
        sitl_stop "$c"
        sitl_start "$c" 29870 29970 "$imu_hz"
        run_case "$filter" "$c" || fail "$c: $(tail -30 "$tmp/$c.log")"
    fi
    grep -q '\[  SKIPPED \]' "$tmp/$c.log" && fail "$c skipped"
    grep "^truth: " "$tmp/$c.log" >>"$tmp/truth.txt" || [[ $c == *:* ]] ||
        fail "$c printed no truth line"
    grep "^truth-note: " "$tmp/$c.log" >>"$tmp/notes.txt" || true
    sitl_stop "$c"
done
echo "override | what the gateway sends | what the firmware did | after"
sed 's/^truth: //' "$tmp/truth.txt"
if [[ -f $tmp/notes.txt ]]; then sed 's/^truth-note: //' "$tmp/notes.txt"; fi
