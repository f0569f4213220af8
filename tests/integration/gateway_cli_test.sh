#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# cfguard-gateway's arguments: each mistake a lab makes with --uri and --relay stops it with
# exit code 2 and a sentence naming the argument, before any vehicle is touched.
# Usage: gateway_cli_test.sh BIN_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
expect_error() {  # expect_error PATTERN ARGS...: exit 2 and PATTERN on stderr
    local pattern=$1 rc=0
    shift
    timeout 20 "$bin/cfguard-gateway" "$@" >"$tmp/out.log" 2>"$tmp/err.log" || rc=$?
    [[ $rc -eq 2 ]] || fail "cfguard-gateway $*: exit $rc, expected 2"
    grep -q -- "$pattern" "$tmp/err.log" "$tmp/out.log" ||
        fail "cfguard-gateway $*: no '$pattern' in: $(cat "$tmp/err.log" "$tmp/out.log")"
}
uri=cf1=udp://127.0.0.1:29840
expect_error "--relay cf1=0: expected NAME=PORT with PORT 1..65535" --uri "$uri" --relay cf1=0
expect_error "--relay cf1=12ab: expected NAME=PORT" --uri "$uri" --relay cf1=12ab
expect_error "--relay cf1: expected NAME=PORT" --uri "$uri" --relay cf1
expect_error "--relay cf2=29841: no vehicle cf2" --uri "$uri" --relay cf2=29841
expect_error "vehicle cf1 has a relay already" --uri "$uri" --relay cf1=29841 --relay cf1=29842
expect_error "vehicle cf1 named twice" --uri "$uri" --uri "$uri"
# A port another program holds.
/usr/bin/python3 -c 'import socket, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 29843)); time.sleep(30)' &
pids+=($!)
sleep 0.3
expect_error "relay for cf1 on 127.0.0.1:29843" --uri "$uri" --relay cf1=29843
