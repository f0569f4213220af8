#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The gateway's CRTP relay (docs/benchmarks.md, "Relay"), on simulated vehicles:
#  1. latency: COUNT link echoes, alternately to one vehicle directly and to another through
#     cfguard-gateway --relay; the round trips' percentiles and what the relay adds;
#  2. CPU: the gateway serving VEHICLES vehicles for SECONDS (% of one core, /proc/PID/stat),
#     without clients and then with one client per vehicle (a 100 Hz log block and an echo
#     every 100 ms, as cflib holds a connection). Fails when a client gets no samples.
#   tests/bench/relay_bench.sh [BUILD_DIR] [COUNT] [VEHICLES] [SECONDS]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$root/build}
count=${2:-2000}
vehicles=${3:-10}
seconds=${4:-20}
bin=$build/bin
export CFGUARD_DOMAIN=${CFGUARD_DOMAIN:-96}
source "$root/tests/integration/processes.sh"
scenarios=()
for _ in $(seq $((vehicles + 1))); do scenarios+=(--scenario "$root/config/scenarios/hover.json"); done
serve_vehicles $((vehicles + 1)) "${scenarios[@]}"
args=()
relays=()
for i in $(seq 1 "$vehicles"); do
    args+=(--uri "cf$i=${uris[$i]}" --relay "cf$i=$((29700 + i))")
    relays+=("udp://127.0.0.1:$((29700 + i))")
done
"$bin/cfguard-gateway" "${args[@]}" >"$tmp/gateway.log" 2>&1 &
gateway=$!
pids+=("$gateway")
for _ in $(seq 100); do
    [[ $(grep -c 'relay on udp port' "$tmp/gateway.log") -eq $vehicles ]] && break
    sleep 0.1
done
[[ $(grep -c 'relay on udp port' "$tmp/gateway.log") -eq $vehicles ]] || fail "not every relay opened"

echo "== latency: vehicle 0 directly, vehicle 1 through the relay"
"$build/bench/relay_bench" latency "${uris[0]}" "${relays[0]}" "$count"

ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
cpu() {  # cpu SECONDS: % of one core the gateway used over the next SECONDS
    local g0 s0 g1 s1
    g0=$(ticks "$gateway"); s0=$(date +%s.%N)
    sleep "$1"
    g1=$(ticks "$gateway"); s1=$(date +%s.%N)
    awk -v g="$((g1 - g0))" -v s0="$s0" -v s1="$s1" -v hz="$(getconf CLK_TCK)" \
        'BEGIN { printf "%.1f", 100 * g / hz / (s1 - s0) }'
}
echo "== CPU, $vehicles vehicles"
echo "  no client: $(cpu "$seconds") % of a core"
"$build/bench/relay_bench" load "$seconds" "${relays[@]}" >"$tmp/load.out" &
load=$!
sleep 1
busy=$(cpu $((seconds > 2 ? seconds - 2 : 1)))
wait "$load" || { cat "$tmp/load.out"; fail "a client got no samples"; }
echo "  one client per vehicle: $busy % of a core"
sed 's/^/  /' "$tmp/load.out"
awk '{ if ($3 == 0) bad = 1 } END { exit bad }' "$tmp/load.out" || fail "a client got no samples"
