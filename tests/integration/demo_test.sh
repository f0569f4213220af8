#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# deploy/demo.sh as a user runs it (on the build under test, --no-build): it must succeed, and
# its own checks (the nominal vehicle unfaulted, the faulty ones detected and landed, no crash,
# the unbalance total and the synthetic flight's propeller) must all have printed ok; every
# section must have run.
# Usage: demo_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1
export CFGUARD_BUILD_DIR=$2
out=$(mktemp)
trap 'rm -f "$out"' EXIT
if ! bash "$src/deploy/demo.sh" --no-build >"$out" 2>&1; then
    cat "$out" >&2
    echo "FAIL: deploy/demo.sh exited non-zero" >&2
    exit 1
fi
fail() { cat "$out" >&2; echo "FAIL: $*" >&2; exit 1; }
! grep -q '   FAIL  ' "$out" || fail "a demo check printed FAIL"
for section in "== 1." "== 2." "== 3." "== 3b." "== 4."; do
    grep -qF "$section" "$out" || fail "no section $section"
done
[[ $(grep -c '^   ok    ' "$out") -ge 6 ]] || fail "fewer than 6 demo checks printed ok"
grep -q 'nominal: flew the whole time, no fault' "$out" || fail "no nominal check"
grep -q 'thesis-5.1 (stock firmware): 40 runs' "$out" || fail "no stock Table 5.1 run"
grep -c '^   ok    ' "$out"
