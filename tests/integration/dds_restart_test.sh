#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Restarts over DDS: the arbiter killed with SIGKILL mid-fault and started again recovers the
# active fault from the durable topic and keeps the vehicle's action (a levelout, configured for
# the run test here, so the vehicle is still in the air when the new arbiter decides); a second
# gateway with other vehicles joins without disturbing the first.
# Usage: dds_restart_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
serve() {  # serve NAME SCENARIO...
    local name=$1; shift
    local args=()
    for s in "$@"; do args+=(--scenario "$scenarios/$s"); done
    "$bin/cfguard-sim" serve --port 0 --speed 2 --duration 14 "${args[@]}" \
        >"$tmp/$name.out" 2>"$tmp/$name.log" &
    pids+=($!)
    printf -v "pid_$name" %s "$!"
    wait_for "$tmp/$name.log" ' on udp://' 5 || fail "$name did not start"
    sleep 0.2
}
uris() { sed -n 's/.* on \(udp:\/\/[0-9.]*:[0-9]*\) .*/\1/p' "$tmp/$1.log"; }

python3 - "$scenarios/../detectors.json" "$tmp/levelout.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["arbiter"]["actions"]["run_test"] = "levelout"
json.dump(c, open(sys.argv[2], "w"))
PY
serve sim1 noise-hover.json
"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" --config "$tmp/levelout.json" >"$tmp/arbiter1.log" 2>&1 & pids+=($!)
arbiter=$!
"$bin/cfguard-gateway" --uri "noisy=$(uris sim1)" >"$tmp/gateway1.log" 2>&1 & pids+=($!)

# A second gateway with its own vehicle joins while the first runs.
serve sim2 hover.json
"$bin/cfguard-gateway" --uri "calm=$(uris sim2)" >"$tmp/gateway2.log" 2>&1 & pids+=($!)

wait_for "$tmp/arbiter1.log" 'noisy -> levelout (run_test)' 10 || fail "no first decision"
kill -9 "$arbiter"
wait "$arbiter" 2>/dev/null || true
# A longer warm-up than the default second: under the sanitizers the durable history can take
# most of a second to follow the match, and this checks that it is read, not when.
"$bin/cfguard-arbiter" --config "$tmp/levelout.json" --warmup-ms 2000 >"$tmp/arbiter2.log" 2>&1 &
pids+=($!)
wait_for "$tmp/arbiter2.log" 'read from the durable history' 10 || fail "the new arbiter did not start"
grep -q ' 0 fault events read from the durable history' "$tmp/arbiter2.log" \
    && fail "the restarted arbiter recovered nothing"
wait_for "$tmp/arbiter2.log" 'noisy -> levelout (run_test)' 5 \
    || fail "the restarted arbiter did not keep the vehicle's action"
grep -q 'calm ->' "$tmp/arbiter1.log" "$tmp/arbiter2.log" && fail "the calm vehicle got an action"
grep -q 'noisy: override .* acked by the vehicle: delivered' "$tmp/gateway1.log" \
    || fail "the first gateway never delivered"
grep -q 'noisy' "$tmp/gateway2.log" && fail "the second gateway touched the first's vehicle"
grep -q 'calm: connected' "$tmp/gateway2.log" || fail "the second gateway did not connect"
# Both simulators end by their duration and then print their summary; the second started later.
wait "$pid_sim1" || true
wait "$pid_sim2" || true
grep 't=1[0-9]s' "$tmp/sim1.log" | tail -1 | grep -q ' levelout connected' \
    || fail "the noisy vehicle is not in its levelout at the end: $(tail -1 "$tmp/sim1.log")"
python3 - "$tmp/sim1.out" "$tmp/sim2.out" <<'PY' || fail "outcome"
import json, sys
noisy = json.loads(open(sys.argv[1]).readline())
calm = json.loads(open(sys.argv[2]).readline())
assert noisy["landed_at_s"] is None, f"the noisy vehicle should hover in its levelout: {noisy}"
assert calm["landed_at_s"] is None and calm["ground_distance_m"] is None, calm
PY
echo "dds_restart_test: ok"
