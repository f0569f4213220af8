#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `cfguard link` against `cfguard-sim serve`, as a lab engineer runs them: two processes on
# loopback. Usage: link_cli_test.sh BIN_DIR SCENARIO
set -euo pipefail
bin=$1
scenario=$2
tmp=$(mktemp -d)
pid=
cleanup() {
    [[ -n $pid ]] && kill "$pid" 2>/dev/null || true
    rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin/cfguard-sim" serve --scenario "$scenario" --port 0 --duration 30 2>"$tmp/serve.err" &
pid=$!
for _ in $(seq 100); do
    grep -q ' on udp://' "$tmp/serve.err" 2>/dev/null && break
    sleep 0.05
done
uri=$(sed -n 's/.* on \(udp:\/\/[0-9.]*:[0-9]*\) .*/\1/p' "$tmp/serve.err" | head -1)
[[ -n $uri ]] || fail "cfguard-sim serve did not say where it listens: $(cat "$tmp/serve.err")"

# Identity on stderr, a param written and read back on stdout.
"$bin/cfguard" link "$uri" --no-cache --param pm.lowVoltage=3.5 --param pm.lowVoltage \
    >"$tmp/param.out" 2>"$tmp/param.err"
grep -q 'CF2.1 firmware .*protocol 12, [0-9]* log variables, [0-9]* params, cfguard extension v2' \
    "$tmp/param.err" || fail "identity line: $(cat "$tmp/param.err")"
[[ $(cat "$tmp/param.out") == $'pm.lowVoltage = 3.5\npm.lowVoltage = 3.5' ]] \
    || fail "param write/read: $(cat "$tmp/param.out")"

# Read-only: refused before anything is sent (exit 1); unknown names are usage errors (exit 2).
set +e
"$bin/cfguard" link "$uri" --no-cache --param cpu.flash=1 >/dev/null 2>"$tmp/ro.err"; rc=$?
[[ $rc -eq 1 ]] && grep -q 'cpu.flash is read-only' "$tmp/ro.err" || fail "read-only: rc $rc"
"$bin/cfguard" link "$uri" --no-cache --log stateEstimate.nope --duration 0.2 \
    >/dev/null 2>"$tmp/unk.err"; rc=$?
[[ $rc -eq 2 ]] && grep -q 'no log variable stateEstimate.nope' "$tmp/unk.err" \
    || fail "unknown variable: rc $rc"
"$bin/cfguard" link "radio://0/80/2M" --no-cache >/dev/null 2>"$tmp/radio.err"; rc=$?
[[ $rc -eq 2 ]] || fail "a radio URI without the driver: rc $rc"
"$bin/cfguard" link "udp://127.0.0.1" --no-cache >/dev/null 2>"$tmp/bad.err"; rc=$?
[[ $rc -eq 2 ]] || fail "URI without a port: rc $rc"
set -e

# One second of two variables at 10 ms: one JSON line per sample, timestamps 10 ms apart.
"$bin/cfguard" link "$uri" --toc-cache "$tmp/cache" --log stateEstimate.x,stateEstimate.z \
    --period-ms 10 --duration 1 >"$tmp/log.out" 2>"$tmp/log.err"
n=$(wc -l <"$tmp/log.out")
[[ $n -ge 80 && $n -le 102 ]] || fail "expected ~100 samples in 1 s, got $n"
python3 - "$tmp/log.out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
assert all(set(r) == {"vehicle_ms", "stateEstimate.x", "stateEstimate.z"} for r in rows), rows[0]
steps = {b["vehicle_ms"] - a["vehicle_ms"] for a, b in zip(rows, rows[1:])}
assert steps == {10}, steps
PY
grep -q ' 0 gaps, 0 malformed' "$tmp/log.err" || fail "summary: $(cat "$tmp/log.err")"
# The second connection takes both TOCs from the cache.
"$bin/cfguard" link "$uri" --toc-cache "$tmp/cache" 2>"$tmp/cached.err"
grep -q '(TOC from cache)' "$tmp/cached.err" || fail "cache: $(cat "$tmp/cached.err")"

# Nobody listening: a clear error, exit 1.
kill "$pid"; wait "$pid" 2>/dev/null || true; pid=
set +e
"$bin/cfguard" link "$uri" --no-cache >/dev/null 2>"$tmp/gone.err"; rc=$?
set -e
[[ $rc -eq 1 ]] && grep -q 'no reply from the vehicle' "$tmp/gone.err" || fail "gone: rc $rc"
echo "link_cli_test: ok ($n samples)"
