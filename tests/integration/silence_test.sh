#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `cfguard watch` says SILENT only when it is true (docs/dds.md, "Silence"): the demo lab's
# three vehicles and a lab of ten, RUNS times each for SECONDS, every gateway publishing, must
# show no silence at all; then a gateway that really stops (SIGSTOP) must be reported silent for
# each of its vehicles within the 2 s deadline (plus the check's tenth) and heard again after it
# resumes, with every vehicle's state flowing again: stopped within its participant lease it
# keeps its shared-memory ports and goes on; past it, it starts afresh.
# Usage: silence_test.sh BIN_DIR CONFIG_DIR RUNS SECONDS  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
config=$(cd "$2" && pwd)
runs=$3
seconds=$4
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
# The demo's transports, shared memory beside UDP: the false silences came with them.
unset CFGUARD_PARTICIPANT_PROFILE

lab() {  # lab NAME PORT VEHICLES...: a lab file like the demo's on this test's domain
    local name=$1 port=$2
    shift 2
    local vehicles="" sep=""
    for v in "$@"; do
        vehicles+="$sep{\"name\": \"${v%%:*}\", \"scenario\": \"$config/scenarios/${v#*:}\"}"
        sep=", "
    done
    cat >"$tmp/$name.json" <<JSON
{"domain": $CFGUARD_DOMAIN,
 "simulator": {"port": $port, "vehicles": [$vehicles]},
 "services": [
   {"name": "residual", "program": "cfguard-residual"},
   {"name": "outage", "program": "cfguard-outage"},
   {"name": "deck", "program": "cfguard-deck"},
   {"name": "arbiter", "program": "cfguard-arbiter", "args": ["--config", "$config/arbiter-sim.json"]},
   {"name": "gateway", "program": "cfguard-gateway"}]}
JSON
}
lab demo 29600 nominal:hover.json noisy:noise-hover.json dark:outage-hover.json
ten=()
for i in $(seq 1 10); do ten+=("cf$i:hover.json"); done
lab ten 29620 "${ten[@]}"

silences() {  # silences LAB RUN: runs the lab with cfguard watch, prints the silences seen
    "$bin/cfguard" up --config "$tmp/$1.json" --duration $((seconds + 3)) --no-color \
        >"$tmp/$1-$2-up.log" 2>&1 &
    local up=$!
    pids+=("$up")
    "$bin/cfguard" watch --duration "$seconds" --interval 5 --json "$tmp/$1-$2.json" \
        >"$tmp/$1-$2-watch.log" 2>&1 || fail "cfguard watch failed"
    wait "$up" || true
    python3 - "$tmp/$1-$2.json" <<'PY'
import json, sys
v = json.load(open(sys.argv[1]))["vehicles"]
print(sum(x["silences"] for x in v.values()), len(v))
PY
}
for lab_name in demo ten; do
    want=$([[ $lab_name == demo ]] && echo 3 || echo 10)
    for run in $(seq "$runs"); do
        read -r count seen < <(silences "$lab_name" "$run")
        echo "$lab_name run $run: $seen vehicles watched for $seconds s, $count silences"
        [[ $seen -eq $want ]] || fail "$lab_name run $run: $seen vehicles seen, expected $want"
        [[ $count -eq 0 ]] || {
            grep -h 'silent\|heard again' "$tmp/$lab_name-$run-watch.log" >&2 || true
            fail "$lab_name run $run: $count false silences"
        }
    done
done

# A gateway that really stops, twice: each vehicle silent within 2.2 s and heard again after it
# resumes. First for 2.5 s, within the participants' 3 s lease: the others keep it, it keeps its
# shared-memory ports and goes on. Then for 5 s, past the lease: the others drop it, it sees
# that it stood still too long, stops to start afresh (exit 75) and cfguard up starts it again.
"$bin/cfguard" up --config "$tmp/demo.json" --duration 60 --no-color >"$tmp/stop-up.log" 2>&1 &
pids+=($!)
"$bin/cfguard" watch --duration 55 --interval 1 --json "$tmp/stop.json" >"$tmp/stop-watch.log" 2>&1 &
watch=$!
pids+=("$watch")
sleep 8
the_gateway() { pgrep -f "cfguard-gateway --uri nominal=udp://127.0.0.1:29600" | head -1; }
gateway=$(the_gateway)
[[ -n $gateway ]] || fail "no gateway to stop"
shm_ports() {  # this domain's shared-memory ports (7400 + 250 * domain onwards), inode and name
    local first=$((7400 + 250 * CFGUARD_DOMAIN))
    ls -i /dev/shm | awk -v lo="$first" -v hi=$((first + 250)) \
        '{ n = $2; if (sub(/^fastrtps_port/, "", n) && n + 0 >= lo && n + 0 < hi) print $1, $2 }' |
        sort -k2
}
states_again() {  # states_again SECONDS: every vehicle's state is heard within SECONDS
    local v n
    for v in nominal noisy dark; do
        n=$("$bin/cfguard" echo state --vehicle "$v" --count 10 --duration "$1" \
            2>>"$tmp/echo.log" | wc -l)
        [[ $n -eq 10 ]] || fail "$v: $n states within $1 s, expected 10"
    done
}
shm_ports >"$tmp/ports-before"
kill -STOP "$gateway"
sleep 2.5
kill -CONT "$gateway"
sleep 3
# Fast DDS re-creates a port whose listener slept past the profile's healthy_check_timeout_ms,
# a recovery that once left the gateway unheard (config/qos/cfguard.xml): a short stop must not.
shm_ports >"$tmp/ports-after"
[[ -s $tmp/ports-before ]] || fail "no shared-memory ports on domain $CFGUARD_DOMAIN"
recreated=$(join -1 2 -2 2 "$tmp/ports-before" "$tmp/ports-after" | awk '$2 != $3 { print $1 }')
missing=$(join -v 1 -1 2 -2 2 "$tmp/ports-before" "$tmp/ports-after" | awk '{ print $1 }')
[[ -z $recreated$missing ]] ||
    fail "the stopped gateway's shared-memory ports were re-created:" $recreated $missing
[[ $(the_gateway) == "$gateway" ]] || fail "the gateway restarted after a stop within its lease"
# Each vehicle, hearing nothing for 1 s, deleted its log blocks (reference §1.4) while its
# innovations and ping replies kept the link alive: unless the gateway sees that and sets them up
# again, no state of any vehicle is heard again.
states_again 10
[[ $(grep -c 'its log blocks stopped' "$tmp/stop-up.log") -eq 3 ]] ||
    fail "the gateway did not name the stopped blocks of each vehicle"

kill -STOP "$gateway"
sleep 5
kill -CONT "$gateway"
wait_for "$tmp/stop-up.log" 'gateway exited with code 75; restarting' 5 ||
    fail "the gateway stopped past its lease did not stop to start afresh"
grep -q 'cfguard-gateway: stood still for [0-9]* ms, longer than its 3000 ms participant lease' \
    "$tmp/stop-up.log" || fail "the gateway did not say why it stopped"
states_again 15
wait "$watch" || fail "cfguard watch failed"
python3 - "$tmp/stop.json" <<'PY' || fail "a stopped gateway was not reported right"
import json, sys
v = json.load(open(sys.argv[1]))["vehicles"]
for name in ("nominal", "noisy", "dark"):
    assert v[name]["silences"] == 2, f"{name}: {v[name]['silences']} silences, expected 2"
print("stopped gateway: each vehicle silent twice and back")
PY
grep -c 'gateway heard again' "$tmp/stop-watch.log" | grep -qx 6 || fail "not every vehicle heard again"
