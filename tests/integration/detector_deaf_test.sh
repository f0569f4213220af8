#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A detector that lives but stops hearing: cfguard-residual keeps its heartbeat while it drops
# every sample it receives (SIGUSR1, the reader-collapse drill); cfguard-arbiter must raise
# detector_lost for the vehicle within 1 s, on the residual's own channel, and clear it when the
# residual hears again (a second SIGUSR1). The outage detector, hearing all along, is never
# blamed.
# Usage: detector_deaf_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 1 --duration 25 --scenario "$scenarios/hover.json"
"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 &
residual=$!
pids+=("$residual")
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "cf1=${uris[0]}" >"$tmp/gateway.log" 2>&1 & pids+=($!)
wait_for "$tmp/arbiter.log" 'deciding' 20 || fail "the arbiter did not start deciding"
sleep 4  # flying, every detector hearing it
kill -USR1 "$residual"
deaf_ns=$(date +%s%N)
sleep 3
kill -USR1 "$residual"
hear_ns=$(date +%s%N)
sleep 2
python3 - "$tmp/faults.jsonl" "$deaf_ns" "$hear_ns" <<'PY' || fail "detector_lost checks"
import json, sys
faults = [json.loads(l) for l in open(sys.argv[1])]
deaf_ns, hear_ns = int(sys.argv[2]), int(sys.argv[3])
lost = [f for f in faults if f["kind"] == "detector_lost"]
assert lost, f"no detector_lost at all: {faults}"
raised = [f for f in lost if f["active"]]
assert raised and raised[0]["vehicle"] == "cf1", f"not raised for cf1: {lost}"
assert "residual" in raised[0]["channel"], f"blamed another detector: {raised[0]}"
assert not any("outage" in f["channel"] for f in lost), f"the outage detector blamed: {lost}"
after = (raised[0]["hops"]["detected_ns"] - deaf_ns) / 1e9
assert 0 < after <= 1.0, f"raised {after:.2f} s after the residual went deaf (at most 1 s)"
cleared = [f for f in lost if not f["active"] and f["hops"]["detected_ns"] > hear_ns]
assert cleared, f"not cleared after the residual heard again: {lost}"
back = (cleared[0]["hops"]["detected_ns"] - hear_ns) / 1e9
print(f"detector_lost raised {after:.2f} s after the residual went deaf, cleared {back:.2f} s "
      f"after it heard again")
PY
grep -q 'no longer hears cf1 although its telemetry flows' "$tmp/arbiter.log" ||
    fail "the arbiter did not say why"
