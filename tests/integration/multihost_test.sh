#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Two hosts on one machine: network namespaces joined by a veth pair that this test creates
# (and deletes), so nothing leaves the machine. Host A runs the simulated vehicle and
# cfguard-gateway, host B the residual detector and the arbiter; each has its own QoS file
# whose UDP transport is on its veth address only (no shared memory: /dev/shm is shared across
# namespaces, so it would hide a broken network path). The noisy vehicle on A must get its
# fault from B's detector, B's arbiter's override through A's gateway, and land: first with
# simple discovery, then with every process a client of a discovery server on B.
# Needs root (ip netns); exits 77 (skipped) without it.
# Usage: multihost_test.sh BIN_DIR SCENARIO_DIR QOS_FILE  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
qos=$3
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

if [[ $(id -u) -ne 0 ]] || ! command -v ip >/dev/null; then
    echo "multihost_test: skipped: network namespaces need root and iproute2"
    exit 77
fi
a=cfguard-mh-a-$$
b=cfguard-mh-b-$$
va=cfmha$$
vb=cfmhb$$
net=10.213.77
stop_services() {
    # `ip netns exec` forks: the pids this script holds are ip's, so the services are found
    # by namespace (and are stopped before their namespace goes away).
    for ns in "$a" "$b"; do
        ip netns pids "$ns" 2>/dev/null | xargs -r kill 2>/dev/null || true
    done
    for _ in $(seq 50); do
        [[ -z $(ip netns pids "$a" 2>/dev/null; ip netns pids "$b" 2>/dev/null) ]] && break
        sleep 0.1
    done
    for ns in "$a" "$b"; do
        ip netns pids "$ns" 2>/dev/null | xargs -r kill -9 2>/dev/null || true
    done
}
teardown() {
    stop_services
    cleanup
    ip netns del "$a" 2>/dev/null || true
    ip netns del "$b" 2>/dev/null || true
}
trap teardown EXIT
if ! ip netns add "$a" 2>"$tmp/netns.err"; then
    echo "multihost_test: skipped: cannot create a network namespace: $(cat "$tmp/netns.err")"
    exit 77
fi
ip netns add "$b"
ip link add "$va" type veth peer name "$vb"
ip link set "$va" netns "$a"
ip link set "$vb" netns "$b"
ip -n "$a" addr add "$net.1/24" dev "$va"
ip -n "$b" addr add "$net.2/24" dev "$vb"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "$va" up
ip -n "$b" link set "$vb" up

# The lab's QoS file, as docs/dds.md tells a lab to make it: the shipped one with its UDP
# transport moved from 127.0.0.1 to the host's lab interface.
grep -q '<address>127.0.0.1</address>' "$qos" || fail "no loopback whitelist in $qos to replace"
sed "s|<address>127.0.0.1</address>|<address>$net.1</address>|" "$qos" >"$tmp/qos-a.xml"
sed "s|<address>127.0.0.1</address>|<address>$net.2</address>|" "$qos" >"$tmp/qos-b.xml"
on_a() { ip netns exec "$a" "$@"; }
on_b() { ip netns exec "$b" "$@"; }

# fly PHASE [DDS ARGS...]: the noisy vehicle and gateway on A, detector and arbiter on B, each
# with DDS ARGS; the vehicle must be landed from B.
fly() {
    local phase=$1
    shift
    on_a "$bin/cfguard-sim" serve --port 0 --speed 2 --duration 15 \
        --scenario "$scenarios/noise-hover.json" >"$tmp/sim.out" 2>"$tmp/sim.log" &
    sim=$!
    pids+=("$sim")
    wait_for "$tmp/sim.log" ' on udp://' 5 || fail "$phase: cfguard-sim serve did not start"
    uri=$(sed -n 's/.* on \(udp:\/\/[0-9.]*:[0-9]*\) .*/\1/p' "$tmp/sim.log" | head -1)
    on_b "$bin/cfguard-residual" --qos "$tmp/qos-b.xml" "$@" >"$tmp/residual.log" 2>&1 & pids+=($!)
    on_b "$bin/cfguard-arbiter" --qos "$tmp/qos-b.xml" "$@" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
    on_a "$bin/cfguard-gateway" --qos "$tmp/qos-a.xml" "$@" --uri "noisy=$uri" \
        >"$tmp/gateway.log" 2>&1 &
    pids+=($!)

    wait "$sim" || fail "$phase: cfguard-sim serve failed"
    python3 - "$tmp/sim.out" <<'PY' || fail "$phase: landing check"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
assert len(rows) == 1, rows
r = rows[0]
assert r["ground_distance_m"] is not None, f"no override reached the vehicle: {r}"
assert r["landed_at_s"] is not None and r["landed_at_s"] < 14.0, f"did not land: {r}"
print("landed at", r["landed_at_s"])
PY
    grep -q 'noisy run_test active on sweep' "$tmp/residual.log" || fail "$phase: host B saw no run_test fault"
    grep -q 'noisy -> descent (run_test)' "$tmp/arbiter.log" || fail "$phase: host B's arbiter decided nothing"
    grep -q 'noisy: override .* acked by the vehicle: delivered' "$tmp/gateway.log" \
        || fail "$phase: host A's gateway delivered no override"
    stop_services
}

fly "simple discovery"
echo "multihost_test: simple discovery ok (vehicle and gateway on $net.1, detector and arbiter on $net.2)"

# The same through a discovery server on host B, as on a network without multicast.
server=$net.2:$((11800 + CFGUARD_DOMAIN))
on_b "$bin/cfguard" discovery-server --qos "$tmp/qos-b.xml" --listen "$server" \
    >"$tmp/discovery.log" 2>&1 &
pids+=($!)
wait_for "$tmp/discovery.log" 'listening on' 5 || fail "the discovery server did not start"
fly "discovery server" --discovery-server "$server"
grep -q 'discovery through' "$tmp/gateway.log" || fail "the gateway did not use the server"
grep -q 'joined: cfguard-gateway@' "$tmp/discovery.log" || fail "the gateway never joined the server"
echo "multihost_test: ok, also through the discovery server on $server"
