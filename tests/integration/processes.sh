# SPDX-License-Identifier: Apache-2.0
# Sourced by the tests that run cfguard's processes: a temporary directory, the started
# processes stopped on exit, `fail` printing the tail of every log, and `wait_for`.
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    wait 2>/dev/null || true
    rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
    echo "FAIL: $*" >&2
    local f
    for f in "$tmp"/*.log "$tmp"/*/*.log; do  # a vehicle's run directory keeps its own logs
        [[ -f $f ]] && { echo "== $f" >&2; tail -20 "$f" >&2; }
    done
    exit 1
}
wait_for() {  # wait_for FILE PATTERN SECONDS
    for _ in $(seq $(( $3 * 20 ))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
    return 1
}
wait_count() {  # wait_count FILE PATTERN N SECONDS: until N lines match
    for _ in $(seq $(( $4 * 20 ))); do
        [[ $(grep -c "$2" "$1" 2>/dev/null) -ge $3 ]] && return 0
        sleep 0.05
    done
    return 1
}
: "${CFGUARD_DOMAIN:?set a test domain}"
export CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp  # no shared-memory files
# serve_vehicles N ARGS...: cfguard-sim serve ARGS (on free ports) in the background, logging to
# $tmp/sim.out and $tmp/sim.log; waits until it lists N vehicles and sets `sim` (its pid) and
# `uris` (their udp:// URIs, in scenario order).
serve_vehicles() {
    local n=$1
    shift
    "$bin/cfguard-sim" serve --port 0 "$@" >"$tmp/sim.out" 2>"$tmp/sim.log" &
    sim=$!
    pids+=("$sim")
    for _ in $(seq 100); do
        [[ $(grep -c ' on udp://' "$tmp/sim.log" 2>/dev/null) -eq $n ]] && break
        sleep 0.05
    done
    mapfile -t uris < <(sed -n 's/.* on \(udp:\/\/[0-9.]*:[0-9]*\) .*/\1/p' "$tmp/sim.log")
    [[ ${#uris[@]} -eq $n ]] || fail "cfguard-sim serve did not list $n vehicles"
}
