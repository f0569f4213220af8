#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# cfguard up as a process supervisor: prefixed output, restart with back-off, clean stop,
# no orphans (even when cfguard up itself is SIGKILLed), and lab-file errors.
# Usage: up_test.sh BIN_DIR
set -euo pipefail
bin=$1
tmp=$(mktemp -d)
trap 'pkill -f "sleep 31.5" 2>/dev/null || true; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cat >"$tmp/lab.json" <<'JSON'
{
  "services": [
    {"name": "sleeper", "program": "/bin/sleep", "args": ["31.5"], "restart": "never"},
    {"name": "crasher", "program": "/bin/sh", "args": ["-c", "echo about to fail; exit 3"],
     "restart": "on-failure"}
  ]
}
JSON
"$bin/cfguard" up --config "$tmp/lab.json" --duration 2.5 --no-color >"$tmp/out" 2>"$tmp/err"
grep -q '^\[crasher\] about to fail$' "$tmp/out" || fail "prefixed output: $(cat "$tmp/out")"
grep -q 'crasher exited with code 3; restarting in 500 ms' "$tmp/err" || fail "first restart"
grep -q 'crasher exited with code 3; restarting in 1000 ms' "$tmp/err" || fail "back-off"
grep -q 'sleeper killed by signal Terminated' "$tmp/err" || fail "stop: $(cat "$tmp/err")"
pgrep -f "sleep 31.5" >/dev/null && fail "an orphan survived a clean stop"

# cfguard up killed outright: its children go with it.
"$bin/cfguard" up --config "$tmp/lab.json" --no-color >/dev/null 2>&1 &
up=$!
for _ in $(seq 50); do pgrep -f "sleep 31.5" >/dev/null && break; sleep 0.05; done
pgrep -f "sleep 31.5" >/dev/null || fail "the sleeper never started"
kill -9 "$up"
wait "$up" 2>/dev/null || true
for _ in $(seq 50); do pgrep -f "sleep 31.5" >/dev/null || break; sleep 0.05; done
pgrep -f "sleep 31.5" >/dev/null && fail "an orphan survived SIGKILL of cfguard up"

# Lab-file errors: exit 2, the JSON pointer and the reason.
echo '{"services": [{"program": "x", "restart": "sometimes"}]}' >"$tmp/bad.json"
set +e
"$bin/cfguard" up --config "$tmp/bad.json" 2>"$tmp/bad.err"; rc=$?
set -e
[[ $rc -eq 2 ]] || fail "bad restart policy: rc $rc"
grep -q '/services/0/restart: must be one of never, on-failure, always, got string "sometimes"' "$tmp/bad.err" || fail "$(cat "$tmp/bad.err")"
echo '{"services": [{"program": "/bin/true"}], "domian": 3}' >"$tmp/typo.json"
set +e
"$bin/cfguard" up --config "$tmp/typo.json" 2>"$tmp/typo.err"; rc=$?
set -e
[[ $rc -eq 2 ]] && grep -q '/domian: unknown key' "$tmp/typo.err" || fail "typo: rc $rc"
echo '{"services": [{"program": "no-such-program"}]}' >"$tmp/missing.json"
set +e
"$bin/cfguard" up --config "$tmp/missing.json" 2>"$tmp/missing.err"; rc=$?
set -e
[[ $rc -eq 1 ]] && grep -q 'cannot run .*no-such-program' "$tmp/missing.err" || fail "missing: rc $rc"

# --exec: a unit's process. It becomes the named service, in the lab's environment, with no
# prefix and no restart; its exit code is the service's.
cat >"$tmp/exec.json" <<'JSON'
{"domain": 17, "services": [
  {"name": "env", "program": "/bin/sh", "args": ["-c", "echo domain=$CFGUARD_DOMAIN; exit 4"]},
  {"name": "other", "program": "/bin/true"}]}
JSON
set +e
"$bin/cfguard" up --config "$tmp/exec.json" --exec env >"$tmp/exec.out" 2>"$tmp/exec.err"; rc=$?
set -e
[[ $rc -eq 4 && $(cat "$tmp/exec.out") == "domain=17" ]] || fail "--exec env: rc $rc, $(cat "$tmp/exec.out")"
grep -q '^cfguard up: env: /bin/sh -c' "$tmp/exec.err" || fail "--exec logs no command line"
set +e
"$bin/cfguard" up --config "$tmp/exec.json" --exec nope 2>"$tmp/nope.err"; rc=$?
set -e
[[ $rc -eq 2 ]] && grep -q 'no process named nope in this lab (it has env, other)' "$tmp/nope.err" ||
    fail "--exec nope: rc $rc, $(cat "$tmp/nope.err")"
"$bin/cfguard" up --config "$tmp/exec.json" --list >"$tmp/list.out"
[[ $(cat "$tmp/list.out") == $'CFGUARD_DOMAIN=17\nenv: /bin/sh -c echo domain=$CFGUARD_DOMAIN; exit 4\nother: /bin/true' ]] ||
    fail "--list: $(cat "$tmp/list.out")"
# The shipped lab of a room's failing station: five stock vehicles, station 1 down at 14 s.
config=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../config" && pwd)
"$bin/cfguard" up --config "$config/lab-sim-station.json" --list >"$tmp/station.out" ||
    fail "lab-sim-station.json does not plan"
grep -q -- 'cfguard-sim serve .*--stock --station-down 1@14' "$tmp/station.out" &&
    [[ $(grep -o -- '--scenario [^ ]*hover-station0-only.json' "$tmp/station.out" | wc -l) -eq 2 ]] &&
    [[ $(grep -o -- '--scenario [^ ]*/hover.json' "$tmp/station.out" | wc -l) -eq 3 ]] ||
    fail "lab-sim-station.json: $(cat "$tmp/station.out")"
# The shipped lab of neighbours that make room: five vehicles, the arbiter with make_room on.
"$bin/cfguard" up --config "$config/lab-sim-room.json" --list >"$tmp/room.out" ||
    fail "lab-sim-room.json does not plan"
grep -q -- 'cfguard-arbiter --config .*arbiter-sim-room.json' "$tmp/room.out" &&
    [[ $(grep -o -- '--scenario [^ ]*/room-[a-z-]*.json' "$tmp/room.out" | wc -l) -eq 4 ]] &&
    grep -q -- '--uri n1=udp://127.0.0.1:19851' "$tmp/room.out" ||
    fail "lab-sim-room.json: $(cat "$tmp/room.out")"
echo "up_test: ok"
