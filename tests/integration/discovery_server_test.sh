#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Discovery through a discovery server instead of multicast, as a lab whose network has no
# multicast runs it: `cfguard up` with a lab file naming the server, the server itself one of
# the lab's services (`cfguard discovery-server`), everything on loopback. The noisy vehicle
# must be landed by the residual detector and the arbiter found through the server; a
# participant on simple discovery must see nothing of them (they announce themselves to the
# server only), while one that asks the server sees their topics.
# Usage: discovery_server_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
server=127.0.0.1:$((11800 + CFGUARD_DOMAIN))

# The simulated vehicle hovers at 48 660 in (3.13) units, without the firmware's battery
# compensation: the default raw descent thrust (34 000) would drop it (docs/evaluation.md).
echo '{"arbiter": {"base_thrust": 44600}}' >"$tmp/arbiter.json"
cat >"$tmp/lab.json" <<JSON
{
  "domain": $CFGUARD_DOMAIN,
  "participant_profile": "cfguard_participant_udp",
  "discovery_server": "$server",
  "simulator": {"port": $((19800 + CFGUARD_DOMAIN)), "speed": 2, "args": ["--duration", "16"],
                "vehicles": [{"name": "noisy", "scenario": "$scenarios/noise-hover.json"}]},
  "services": [
    {"name": "discovery", "program": "cfguard", "args": ["discovery-server", "--listen", "$server"]},
    {"name": "residual", "program": "cfguard-residual"},
    {"name": "arbiter", "program": "cfguard-arbiter", "args": ["--config", "$tmp/arbiter.json"]},
    {"name": "gateway", "program": "cfguard-gateway"}
  ]
}
JSON
"$bin/cfguard" up --config "$tmp/lab.json" --duration 11 --no-color >"$tmp/up.log" 2>"$tmp/up-err.log" &
pids+=($!)
up=$!
twins=()
wait_for "$tmp/up.log" 'joined: cfguard-gateway@' 8 || fail "the gateway never joined the server"

# Simple discovery on the same domain: the lab is invisible (exit 1: nothing discovered).
set +e
env -u CFGUARD_DISCOVERY_SERVER "$bin/cfguard" topics --duration 1.5 >"$tmp/simple.out" 2>"$tmp/simple.log"
rc=$?
set -e
[[ $rc -eq 1 ]] || fail "a simple-discovery participant saw the lab (rc $rc): $(cat "$tmp/simple.out")"
# Through the server: the residual detector's fault topic, with its writer named.
"$bin/cfguard" topics --duration 1.5 --json --discovery-server "$server" >"$tmp/ds.json" 2>"$tmp/ds.log" \
    || fail "cfguard topics through the server found nothing"
# Two more of the same tool at once: one name, two participants, and the server tells them apart.
for i in 1 2; do
    "$bin/cfguard" topics --duration 1.5 --discovery-server "$server" >/dev/null 2>&1 &
    twins+=($!)
done
wait "${twins[@]}" || true
python3 - "$tmp/up.log" <<'PY' || fail "two cfguard topics at once were not two participants"
import re, sys
ids = set(re.findall(r"joined: cfguard-topics@\S+ \(([0-9a-f.]+)\)", open(sys.argv[1]).read()))
assert len(ids) >= 3, ids  # the first topics run and the twins
PY
python3 - "$tmp/ds.json" <<'PY' || fail "topics through the server"
import json, sys
doc = json.load(open(sys.argv[1]))
t = {x["topic"]: x for x in doc["topics"]}
w = t["cfguard/fault/event"]["writers"]
assert any(n.startswith("cfguard-residual@") for n in w), w
assert any(n.startswith("cfguard-gateway@") for n in t["cfguard/telemetry/state"]["writers"]), t
PY

wait "$up" || fail "cfguard up failed"
for who in residual arbiter gateway; do
    grep -q "\[discovery\] cfguard discovery-server: joined: cfguard-$who@" "$tmp/up.log" \
        || fail "$who never joined the server"
done
sed -n 's/^\[sim\] //p' "$tmp/up.log" | grep '^{' >"$tmp/summary.json" || fail "no simulator summary"
python3 - "$tmp/summary.json" <<'PY' || fail "landing check"
import json, sys
r = json.loads(open(sys.argv[1]).readline())
assert r["ground_distance_m"] is not None, f"no override reached the vehicle: {r}"
assert r["landed_at_s"] is not None and r["landed_at_s"] < 15.0, f"did not land: {r}"
assert not r["crashed"], r
print("landed at", r["landed_at_s"])
PY
grep -q '\[gateway\] .*noisy: override .* acked by the vehicle: delivered' "$tmp/up.log" \
    || fail "the gateway delivered no override"
echo "discovery_server_test: ok (server on $server)"
