#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# With the shipped default profile (UDP on 127.0.0.1 plus shared memory), the telemetry between
# cfguard's processes on one host travels over shared memory: `cfguard topics` receives the
# gateway's state, IMU and innovation samples of two simulated vehicles with almost no UDP
# datagram (discovery only). The same tool on the UDP-only profile receives a datagram per
# sample, which shows that the count counts. (Fast DDS 2.9 sends a best-effort writer's samples
# over UDP although both ends have shared memory: docs/dds.md.)
# Usage: shared_memory_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
export CFGUARD_PARTICIPANT_PROFILE=cfguard_participant  # the default: UDP and shared memory

serve_vehicles 2 --duration 20 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/hover.json"
"$bin/cfguard-gateway" --uri "a=${uris[0]}" --uri "b=${uris[1]}" >"$tmp/gateway.log" 2>&1 &
gateway=$!
pids+=("$gateway")
for v in a b; do
    wait_for "$tmp/gateway.log" "$v: connected" 10 || fail "the gateway did not connect vehicle $v"
done

"$bin/cfguard" topics --json --duration 3 >"$tmp/shm.json" 2>"$tmp/topics-shm.log" \
    || fail "cfguard topics (default profile) failed"
CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp "$bin/cfguard" topics --json --duration 3 \
    >"$tmp/udp.json" 2>"$tmp/topics-udp.log" || fail "cfguard topics (UDP profile) failed"
kill -TERM "$gateway"
wait "$gateway" || fail "the gateway did not stop cleanly on SIGTERM"

python3 - "$tmp/shm.json" "$tmp/udp.json" <<'PY' || fail "transport checks"
import json, sys
def telemetry(path):
    d = json.load(open(path))
    rates = {t["topic"]: t.get("samples", 0) for t in d["topics"]}
    n = sum(rates.get(f"cfguard/telemetry/{t}", 0) for t in ("state", "imu", "innovation"))
    return n, rates.get("cfguard/telemetry/state", 0), d["udp_datagrams"]
n, state, udp = telemetry(sys.argv[1])
# 2 vehicles x 100 Hz x 3 s = 600 states; the rest for a loaded machine.
assert state >= 300, f"default profile: only {state} state samples in 3 s"
assert udp * 10 < n, f"default profile: {udp} UDP datagrams for {n} telemetry samples"
n_udp, state_udp, udp_udp = telemetry(sys.argv[2])
assert state_udp >= 300, f"UDP profile: only {state_udp} state samples in 3 s"
assert udp_udp >= n_udp, f"UDP profile: {udp_udp} UDP datagrams for {n_udp} samples"
print(f"shared memory: {n} samples, {udp} UDP datagrams; UDP only: {n_udp} samples, "
      f"{udp_udp} datagrams")
PY
echo "shared_memory_test: ok"
