#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A detector that stalls catches up again. cfguard-residual takes 50 vehicles' telemetry at the
# gateway's rates (recorder_load: 100 states and 90 innovation batches of 5 updates per vehicle
# and second) over the shipped default profile (UDP and shared memory); 4 s into the load it is
# stopped (SIGSTOP) for 0.3 s and continued. It must then accept at least 85 % of the states and
# updates published. With Fast DDS' default queues (512 messages, a 512 KiB segment) the
# reliable innovation reader lost samples in the pause and never caught up: it spun at a full
# core and accepted about a third of them (docs/dds.md). The test runs alone (RUN_SERIAL): the
# pause the queues ride out shrinks when another process takes the CPU the detector needs to
# drain them (a 0.5 s pause beside a compiler job collapsed the same way).
# Usage: stall_recovery_test.sh BIN_DIR BENCH_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
bench=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
export CFGUARD_PARTICIPANT_PROFILE=cfguard_participant  # the default: UDP and shared memory
vehicles=50
seconds=10

"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 &
residual=$!
pids+=("$residual")
wait_for "$tmp/residual.log" "running" 10 || fail "cfguard-residual did not start"
"$bench/recorder_load" "$vehicles" "$seconds" "$CFGUARD_DOMAIN" >"$tmp/load.log" 2>&1 &
load=$!
pids+=("$load")
# recorder_load waits up to 5 s for readers of every topic; the residual reads two of them.
wait_for "$tmp/load.log" "publishing" 10 || fail "recorder_load did not start publishing"
sleep 4
kill -STOP "$residual"
sleep 0.3
kill -CONT "$residual"
wait "$load" || fail "recorder_load failed"
kill -INT "$residual"
wait "$residual" || fail "cfguard-residual did not stop cleanly"

accepted=$(sed -n 's/.*stopping: \([0-9]*\) samples accepted.*/\1/p' "$tmp/residual.log")
[[ -n $accepted ]] || fail "no summary in the residual's log"
# Per 10 ms tick and vehicle one state; on 9 ticks of 10 an innovation batch of 5 updates.
ticks=$((seconds * 100))
expected=$((vehicles * ticks + vehicles * 5 * (ticks / 10 * 9)))
echo "stall recovery: $accepted of $expected states and updates accepted after a 0.3 s stop"
((accepted * 100 >= expected * 85)) || fail "the residual did not catch up: $accepted of $expected"
