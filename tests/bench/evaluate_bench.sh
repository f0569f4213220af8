#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# cfguard evaluate's speed: every shipped suite at RUNS runs per cell on JOBS jobs; prints the
# simulated flight time, the wall time and the real-time factor per job, and fails when a suite
# runs below MIN times real time per job (target: 100).
#   tests/bench/evaluate_bench.sh [BIN_DIR] [RUNS] [JOBS] [MIN]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${1:-$root/build/bin}
runs=${2:-50}
jobs=${3:-2}
min=${4:-100}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0
printf '%-12s %s\n' suite result
for suite in thesis-5.1 thesis-5.3 thesis-5.4 outage deck; do
  "$bin/cfguard" evaluate --suite "$suite" --suites-dir "$root/config/suites" --runs "$runs" \
    --seed 1 --jobs "$jobs" --no-progress --json "$tmp/$suite.json" >/dev/null 2>"$tmp/err"
  line=$(grep 'real time per job' "$tmp/err")
  factor=$(sed -E 's/.*\(([0-9]+)x real time per job\).*/\1/' <<<"$line")
  printf '%-12s %s\n' "$suite" "${line#cfguard evaluate $suite: }"
  if [[ ! $factor =~ ^[0-9]+$ ]] || (( factor < min )); then
    echo "evaluate_bench: $suite ran at ${factor}x real time per job, below ${min}x" >&2
    status=1
  fi
done
exit $status
