#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The recorder's cost: cfguard-recorder records the telemetry of VEHICLES vehicles at the
# gateway's rates (recorder_load) for SECONDS; prints its CPU (% of one core over the load),
# peak RSS, samples written and file size, and fails when its CPU exceeds MAX_CPU percent or
# more than 0.1 % of the samples are missing (state, IMU and, unless --lossless, innovation are
# read best effort: a loaded machine may drop a few). RECORDER_ARGS adds arguments (e.g.
# --lossless, or --vehicle nobody: receive everything, record nothing, the cost of DDS alone).
#   tests/bench/recorder_bench.sh [BUILD_DIR] [VEHICLES] [SECONDS] [MAX_CPU]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$root/build}
n=${2:-50}
seconds=${3:-20}
max_cpu=${4:-10}
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"' EXIT
export CFGUARD_DOMAIN=${CFGUARD_DOMAIN:-94}
export CFGUARD_PARTICIPANT_PROFILE=${CFGUARD_PARTICIPANT_PROFILE:-cfguard_participant}
"$build/bin/cfguard-recorder" --out "$tmp/rec.sqlite" ${RECORDER_ARGS:-} >"$tmp/recorder.log" 2>&1 &
recorder=$!
for _ in $(seq 100); do grep -q 'recording to' "$tmp/recorder.log" && break; sleep 0.05; done
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
"$build/bench/recorder_load" "$n" "$seconds" "$CFGUARD_DOMAIN" >"$tmp/load.log" 2>&1 &
load=$!
# Discovery and matching are not part of the measurement.
for _ in $(seq 200); do grep -q 'publishing' "$tmp/load.log" && break; sleep 0.05; done
t0=$(ticks "$recorder"); s0=$(date +%s.%N)
wait "$load" || { cat "$tmp/load.log"; exit 1; }
t1=$(ticks "$recorder"); s1=$(date +%s.%N)
rss_kb=$(awk '/VmHWM/ {print $2}' "/proc/$recorder/status")
sleep 0.5
kill -INT "$recorder"
wait "$recorder" || { tail "$tmp/recorder.log"; exit 1; }
hz=$(getconf CLK_TCK)
cpu=$(awk -v a="$t0" -v b="$t1" -v s="$s0" -v e="$s1" -v hz="$hz" \
    'BEGIN { printf "%.1f", 100 * (b - a) / hz / (e - s) }')
written=$(sed -n 's/.*stopped: \([0-9]*\) samples.*/\1/p' "$tmp/recorder.log")
published=$(sed -n 's/.*, \([0-9]*\) samples in.*/\1/p' "$tmp/load.log")
size=$(du -k "$tmp/rec.sqlite" | cut -f1)
cat "$tmp/load.log"
echo "cfguard-recorder: ${cpu} % of one core, peak RSS $((rss_kb / 1024)) MB, ${written} of" \
     "${published} samples written, ${size} kB on disk"
missing=$((published - written))
if [[ ${RECORDER_ARGS:-} != *--vehicle* ]] && (( missing * 1000 > published )); then
    echo "recorder_bench: ${missing} samples missing" >&2
    exit 1
fi
awk -v c="$cpu" -v m="$max_cpu" 'BEGIN { exit !(c <= m) }' \
    || { echo "recorder_bench: ${cpu} % of a core, above ${max_cpu} %" >&2; exit 1; }
