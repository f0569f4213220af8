#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# One cfguard-gateway with two real Crazyflie firmwares (SITL, each its own ports and run
# directory, as a lab with two vehicles): both are published, each with its own capability,
# state and IMU stream, time and values; when one firmware stops, the other's stream goes on
# undisturbed while the gateway reports the first one's link lost, and the stopped one comes
# back on its own when it restarts. IMUs at 200 Hz: two firmwares already cost a core.
# Usage: two_vehicles_sitl_test.sh BIN_DIR SITL_DIR BUILD_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
source "$(dirname "${BASH_SOURCE[0]}")/../integration/processes.sh"
source "$(dirname "${BASH_SOURCE[0]}")/sitl.sh"
sitl_require "$2" "$3"
sitl_start alpha 29900 29901 200
sitl_start beta 29902 29903 200

"$bin/cfguard-gateway" --uri "alpha=udp://127.0.0.1:29900" --uri "beta=udp://127.0.0.1:29902" \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)
timeout 40 "$bin/cfguard" echo capability --count 2 >"$tmp/capability.jsonl" 2>"$tmp/echo.log" ||
    fail "not both capability records within 40 s"
timeout 20 "$bin/cfguard" echo state --count 300 >"$tmp/state.jsonl" 2>>"$tmp/echo.log" ||
    fail "no state samples"
python3 - "$tmp/capability.jsonl" "$tmp/state.jsonl" <<'PY' || fail "two vehicles"
import json, sys
caps = {c["vehicle"]: c for c in map(json.loads, open(sys.argv[1]))}
assert set(caps) == {"alpha", "beta"}, caps.keys()
for c in caps.values():
    assert c["firmware"] == "2024.04" and c["protocol_version"] == 7, c
    assert c["uri"].endswith(":29900" if c["vehicle"] == "alpha" else ":29902"), c
states = [json.loads(l) for l in open(sys.argv[2])]
by = {v: [s for s in states if s["vehicle"] == v] for v in caps}
# Both streams at their 100 Hz, interleaved: neither starves the other.
assert min(len(v) for v in by.values()) >= 100, {v: len(s) for v, s in by.items()}
for v, ss in by.items():
    ts = [s["t_us"] for s in ss]
    assert min(b - a for a, b in zip(ts, ts[1:])) >= 0, f"{v}: vehicle time went back"
print({v: len(s) for v, s in by.items()}, "state samples of 300")
PY

# beta's firmware stops: alpha goes on, beta's link is reported lost; beta returns by itself.
sitl_stop beta
wait_for "$tmp/gateway.log" 'beta: link lost' 5 || fail "the gateway did not see beta stop"
timeout 10 "$bin/cfguard" echo state --count 200 >"$tmp/state2.jsonl" 2>>"$tmp/echo.log" ||
    fail "no state samples with beta stopped"
python3 - "$tmp/state2.jsonl" <<'PY' || fail "alpha alone"
import json, sys
states = [json.loads(l) for l in open(sys.argv[1])]
vehicles = {s["vehicle"] for s in states}
assert vehicles == {"alpha"}, vehicles
PY
grep -q 'alpha: link lost' "$tmp/gateway.log" && fail "alpha's link was lost with beta's"
sitl_start beta 29902 29903 200
# A freshly started SITL now and then never answers on its link. That is told apart from a
# gateway that stopped trying by what beta's bridge relayed: requests in and nothing out is the
# firmware's, and gets one more fresh firmware; no request in is the gateway's, and fails.
for attempt in 1 2; do
    wait_count "$tmp/gateway.log" 'beta: connected to udp' 2 45 && break
    read -r asked answered < <(sitl_traffic beta)
    [[ $asked -gt 0 ]] || fail "the gateway sent beta's restarted firmware nothing in 45 s"
    [[ $attempt -eq 1 && $answered -eq 0 ]] ||
        fail "beta did not reconnect (bridge: $asked packets to the firmware, $answered back)"
    echo "beta's restarted firmware heard $asked packets and answered none: started again"
    cp "$tmp/sitl-beta/cf2.log" "$tmp/cf2-beta-mute.log"
    sitl_stop beta
    sitl_start beta 29902 29903 200
done
timeout 20 "$bin/cfguard" echo state --count 300 >"$tmp/state3.jsonl" 2>>"$tmp/echo.log" ||
    fail "no state samples after beta's restart"
python3 - "$tmp/state3.jsonl" <<'PY' || fail "both again"
import json, sys
vehicles = {json.loads(l)["vehicle"] for l in open(sys.argv[1])}
assert vehicles == {"alpha", "beta"}, vehicles
PY
echo "PASS: one gateway, two real firmwares, each on its own"
