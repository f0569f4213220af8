#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The README's example commands run as written (every `build/bin/…` line of its sh blocks),
# on a simulated flight for flight.jsonl, imu.jsonl and faults_and_states.jsonl, and on the
# shared real log for log19, lighthouse.yaml and log19-mocap.csv: each must exit 0 and print or
# write something.
# Usage: readme_test.sh SOURCE_DIR BIN_DIR DATA_DIR  (the real-flight lines are skipped without
# the data, unless CFGUARD_REQUIRE_REAL_FLIGHTS=1)
set -euo pipefail
root=$1
bin=$2
data=${CFGUARD_REAL_FLIGHTS:-$3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

mapfile -t commands < <(awk '/^```sh/ {on = 1; next} /^```/ {on = 0} on && /^build\/bin\// {print}' \
    "$root/README.md")
[[ ${#commands[@]} -ge 7 ]] || fail "only ${#commands[@]} example commands found in README.md"

# The inputs the examples name: a simulated flight with 8 sigma_R noise (so there are faults),
# its events beside its states, and the real log and the geometry the README points at.
"$bin/cfguard-sim" run --scenario "$root/config/scenarios/noise-hover.json" --out "$tmp/sim" \
    >/dev/null || fail "cfguard-sim run"
cp "$tmp/sim/telemetry.jsonl" "$tmp/flight.jsonl"
cp "$tmp/sim/telemetry.jsonl" "$tmp/imu.jsonl"
"$bin/cfguard" detect --input "$tmp/flight.jsonl" --output "$tmp/events.jsonl" 2>/dev/null
# Fault events merged by time with the state lines, as docs/arbiter.md describes the input.
python3 - "$tmp/flight.jsonl" "$tmp/events.jsonl" >"$tmp/faults_and_states.jsonl" <<'PY'
import json, sys
lines = [l for l in open(sys.argv[1]) if '"type":"state"' in l]
lines += [l for l in open(sys.argv[2]) if '"event":"fault"' in l]
lines.sort(key=lambda l: json.loads(l)["t_us"])
sys.stdout.writelines(lines)
PY
have_real=0
if [[ -f $data/fw-kalman-core/log19 ]]; then
    ln -s "$data/fw-kalman-core/log19" "$tmp/log19"
    ln -s "$data/fw-kalman-core/geometry.yaml" "$tmp/lighthouse.yaml"
    ln -s "$data/fw-kalman-core/pose_data11.csv" "$tmp/log19-mocap.csv"
    have_real=1
elif [[ ${CFGUARD_REQUIRE_REAL_FLIGHTS:-} == 1 ]]; then
    fail "no real flight data in $data"
fi

cd "$tmp"
ran=0
for c in "${commands[@]}"; do
    if [[ $have_real -eq 0 && $c == *log19* ]]; then
        echo "skipped (no real flight data): $c"
        continue
    fi
    line=${c//build\/bin\//$bin/}
    line=${line//config\//$root/config/}
    rc=0
    bash -c "$line" >"$tmp/out" 2>"$tmp/err" || rc=$?
    [[ $rc -eq 0 ]] || fail "'$c' exited $rc: $(tail -5 "$tmp/err")"
    output=$(sed -n 's/.*--output \([^ ]*\).*/\1/p' <<<"$c")
    if [[ -n $output ]]; then
        [[ -s $output ]] || fail "'$c' wrote nothing to $output"
    else
        [[ -s $tmp/out ]] || fail "'$c' printed nothing"
    fi
    echo "ok  $c"
    ran=$((ran + 1))
done
echo "$ran README commands ran"
