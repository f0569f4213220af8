#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Interop with Eclipse Cyclone DDS: a Cyclone publisher's telemetry (state and innovation
# updates, then an outage) reaches cfguard-outage, whose fault event and cfguard-arbiter's
# override reach a Cyclone subscriber. Both peers are built from cfguard's .idl files.
# Usage: cyclone_interop_test.sh BIN_DIR CYCLONE_PEER CYCLONE_XML  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
peer=$2
xml=$3
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
export CYCLONEDDS_URI="file://$xml"  # loopback only, multicast on lo

"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --warmup-ms 500 >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$peer" sub cy1 25 >"$tmp/sub.log" 2>&1 &
sub=$!
pids+=("$sub")
sleep 1
"$peer" pub cy1 4 >"$tmp/pub.log" 2>&1 || fail "the Cyclone publisher failed"
wait "$sub" || fail "the Cyclone subscriber did not get both a fault event and an override"
grep -q 'cy1 scalar_freq active on sweep' "$tmp/outage.log" \
    || fail "the Cyclone telemetry did not reach cfguard-outage"
grep -q '^fault cy1 scalar_freq outage active' "$tmp/sub.log" || fail "fault event fields"
grep -q '^override cy1 action 4 reason scalar_freq' "$tmp/sub.log" || fail "override fields"
echo "cyclone_interop_test: ok"
cat "$tmp/sub.log"
