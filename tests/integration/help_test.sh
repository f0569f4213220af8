#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every program and subcommand answers --help with exit 0 and its usage, and an option it does
# not have with exit 2 and a sentence naming it, or naming what it needs first (nothing runs,
# nothing touches the network).
# Usage: help_test.sh BIN_DIR
set -euo pipefail
bin=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
check() {  # check PROGRAM ARGS...: --help and a bogus option ($required: what it also needs)
    local rc=0
    timeout 10 "$@" --help >"$tmp/help" 2>&1 || rc=$?
    [[ $rc -eq 0 ]] || fail "$* --help: exit $rc: $(head -3 "$tmp/help")"
    grep -q '^Usage: ' "$tmp/help" || fail "$* --help: no usage line: $(head -3 "$tmp/help")"
    grep -q -- '-h,--help' "$tmp/help" || fail "$* --help: no options listed"
    rc=0
    timeout 10 "$@" ${required:-} --no-such-option >"$tmp/bad" 2>&1 || rc=$?
    [[ $rc -eq 2 ]] || fail "$* --no-such-option: exit $rc, expected 2"
    grep -Eq 'no-such-option|is required' "$tmp/bad" ||
        fail "$* --no-such-option: neither named nor a requirement: $(cat "$tmp/bad")"
    echo "ok  $*"
}
for p in cfguard-residual cfguard-outage cfguard-deck cfguard-unbalance cfguard-arbiter \
    cfguard-recorder cfguard-dashboard; do
    check "$bin/$p"
done
required="--uri udp://127.0.0.1:9" check "$bin/cfguard-gateway"
check "$bin/cfguard"
subcommands=$("$bin/cfguard" --help | sed -n '/^Subcommands:/,$p' | awk 'NR > 1 && /^  [a-z]/ {print $1}')
[[ $(wc -w <<<"$subcommands") -ge 15 ]] || fail "cfguard lists only: $subcommands"
for s in $subcommands; do
    check "$bin/cfguard" "$s"
done
check "$bin/cfguard" import usdlog
required="/tmp/unused" check "$bin/cfguard" security init
check "$bin/cfguard-sim"
check "$bin/cfguard-sim" run
check "$bin/cfguard-sim" serve
