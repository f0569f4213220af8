#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Against the real Crazyflie firmware (the SITL of ../shared/tools/crazyflie-sitl): the time
# `cfguard link` takes to connect (identity, log reset, both TOCs, the memories, the deck
# params) without the TOC cache and with it, RUNS times each; then the gateway's CPU for one
# SITL vehicle streaming its whole telemetry profile for SECONDS (% of one core, from
# /proc/PID/stat), and the SITL's own for comparison; then, with the official client
# (../shared/tools/cflib, skipped without it), cflib's connect with an empty cache through the
# gateway's relay and directly, RUNS times each. Fails when the cached connect is not faster
# than the uncached one.
#   tests/bench/sitl_bench.sh [BUILD_DIR] [RUNS] [SECONDS]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$root/build}
runs=${2:-5}
seconds=${3:-20}
bin=$build/bin
export CFGUARD_DOMAIN=${CFGUARD_DOMAIN:-95}
source "$root/tests/integration/processes.sh"
source "$root/tests/firmware/sitl.sh"
sitl_require "$root/../shared/tools/crazyflie-sitl" "$build"
sitl_start bench 29890 29990
uri=udp://127.0.0.1:29890
connect_s() {  # prints the wall time of one `cfguard link URI ARGS` connect
    local s e
    s=$(date +%s.%N)
    "$bin/cfguard" link "$uri" "$@" >/dev/null 2>"$tmp/link.err" || { cat "$tmp/link.err" >&2; exit 1; }
    e=$(date +%s.%N)
    awk -v s="$s" -v e="$e" 'BEGIN { printf "%.3f\n", e - s }'
}
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# Not timed: until the firmware's CRTP tasks answer (run.sh returns at its handshake).
for _ in $(seq 10); do "$bin/cfguard" link "$uri" --no-cache >/dev/null 2>&1 && break; sleep 0.5; done
for _ in $(seq "$runs"); do connect_s --no-cache; done >"$tmp/uncached"
connect_s --toc-cache "$tmp/toc" >/dev/null  # fills the cache
for _ in $(seq "$runs"); do connect_s --toc-cache "$tmp/toc"; done >"$tmp/cached"
uncached=$(median <"$tmp/uncached")
cached=$(median <"$tmp/cached")
echo "connect to the SITL (median of $runs): without the TOC cache $uncached s, with it $cached s"
echo "  without: $(tr '\n' ' ' <"$tmp/uncached")"
echo "  with:    $(tr '\n' ' ' <"$tmp/cached")"

ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
"$bin/cfguard-gateway" --uri "bench=$uri" --toc-cache "$tmp/toc" --relay bench=29891 \
    >"$tmp/gateway.log" 2>&1 &
gateway=$!
pids+=("$gateway")
wait_for "$tmp/gateway.log" 'connected to' 20 || fail "the gateway did not connect"
sleep 1
cf2=$(cat "$tmp/sitl-bench/cf2.pid")
g0=$(ticks "$gateway"); f0=$(ticks "$cf2"); s0=$(date +%s.%N)
sleep "$seconds"
g1=$(ticks "$gateway"); f1=$(ticks "$cf2"); s1=$(date +%s.%N)
hz=$(getconf CLK_TCK)
pct() { awk -v a="$1" -v b="$2" -v s="$s0" -v e="$s1" -v hz="$hz" 'BEGIN { printf "%.1f", 100 * (b - a) / hz / (e - s) }'; }
echo "gateway CPU for one SITL vehicle over ${seconds} s: $(pct "$g0" "$g1") % of a core (the SITL itself: $(pct "$f0" "$f1") %)"
awk -v c="$cached" -v u="$uncached" 'BEGIN { exit !(c < u) }' || fail "the TOC cache did not make the connect faster"

cflib=$root/../shared/tools/cflib
if [[ -f $cflib/cflib/crtp/udpdriver.py ]] && /usr/bin/python3 -c 'import usb' 2>/dev/null; then
    cflib_connect_s() {  # cflib_connect_s URI: one connect with an empty cache, to all params read
        rm -rf "$tmp/cflib-cache"
        PYTHONPATH="$cflib:$cflib/shim" /usr/bin/python3 - "$1" "$tmp/cflib-cache" <<'PY'
import sys, time
import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
cflib.crtp.init_drivers()
t0 = time.time()
with SyncCrazyflie(sys.argv[1], cf=Crazyflie(rw_cache=sys.argv[2])) as scf:
    scf.wait_for_params()
    print("%.3f" % (time.time() - t0))
PY
    }
    for _ in $(seq "$runs"); do cflib_connect_s udp://127.0.0.1:29891; done >"$tmp/via-relay"
    kill "$gateway"
    wait "$gateway" 2>/dev/null || true
    for _ in $(seq "$runs"); do cflib_connect_s "$uri"; done >"$tmp/direct"
    echo "cflib connect, empty cache (median of $runs): through the relay $(median <"$tmp/via-relay") s," \
        "directly $(median <"$tmp/direct") s"
    echo "  relay:  $(tr '\n' ' ' <"$tmp/via-relay")"
    echo "  direct: $(tr '\n' ' ' <"$tmp/direct")"
else
    echo "cflib connect: skipped (no cflib in $cflib or no python3-usb)"
fi
