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
    for f in "$tmp"/*.log; do echo "== $f" >&2; tail -20 "$f" >&2; done
    exit 1
}
wait_for() {  # wait_for FILE PATTERN SECONDS
    for _ in $(seq $(( $3 * 20 ))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
    return 1
}
: "${CFGUARD_DOMAIN:?set a test domain}"
export CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp  # no shared-memory files
