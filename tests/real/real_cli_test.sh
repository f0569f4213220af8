#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The real-flight commands as a lab engineer runs them, on a shared real log: import, estimate
# with --drop and --sweep-noise, detect; and their answers to a damaged log and a bad geometry.
# Usage: real_cli_test.sh BIN_DIR DATA_DIR. Exit 77 (skipped) without the data, unless
# CFGUARD_REQUIRE_REAL_FLIGHTS=1.
set -euo pipefail
bin=$1
data=${CFGUARD_REAL_FLIGHTS:-$2}
log=$data/fw-kalman-core/log30
geo=$data/fw-kalman-core/geometry.yaml
if [[ ! -f $log ]]; then
    [[ ${CFGUARD_REQUIRE_REAL_FLIGHTS:-} == 1 ]] && { echo "FAIL: no real flight data in $data" >&2; exit 1; }
    echo "skipped: needs the real flight logs in $data (CFGUARD_REAL_FLIGHTS)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The path of docs/real-flights.md, through pipes.
"$bin/cfguard" import usdlog "$log" --sensors-only 2>"$tmp/import.err" |
    "$bin/cfguard" estimate --geometry "$geo" --drop 50:52 --drop 66:68 --sweep-noise 8:75 \
        2>"$tmp/estimate.err" |
    "$bin/cfguard" detect --output "$tmp/events.jsonl" 2>"$tmp/detect.err" ||
    fail "the pipeline failed: $(cat "$tmp"/*.err)"
grep -q '68256 imu lines, 16175 sweep lines written' "$tmp/import.err" ||
    fail "import summary: $(cat "$tmp/import.err")"
grep -q '16175 sweeps (.* dropped by --drop, .* with noise added)' "$tmp/estimate.err" ||
    fail "estimate summary: $(cat "$tmp/estimate.err")"
# Both drops are outages about 1.1 s in; the noise a run-test fault soon after 75 s.
python3 - "$tmp/events.jsonl" <<'PY' || fail "events: $(cat "$tmp/events.jsonl" | head -20)"
import json, sys
starts = [json.loads(l) for l in open(sys.argv[1])]
starts = [j for j in starts if j.get("event") == "fault" and j.get("active")]
outage = [j["t_us"] / 1e6 for j in starts if j["kind"] == "scalar_freq" and j["channel"] == "sweep"]
for at in (50.0, 66.0):
    assert any(at + 1.0 < t < at + 1.2 for t in outage), (at, outage)
noise = [j["t_us"] / 1e6 for j in starts if j["kind"] == "run_test" and j["channel"] == "sweep"]
assert any(75.0 <= t < 76.0 for t in noise), noise
PY

# A log cut short: what comes before the cut is written, the damage named by offset, exit 1.
head -c 1000000 "$log" >"$tmp/cut"
rc=0
"$bin/cfguard" import usdlog "$tmp/cut" --output "$tmp/cut.jsonl" 2>"$tmp/cut.err" || rc=$?
[[ $rc == 1 ]] || fail "a cut log exits $rc, not 1"
grep -q 'byte [0-9]*: last record .*cut short' "$tmp/cut.err" || fail "cut: $(cat "$tmp/cut.err")"
grep -q 'CRC mismatch' "$tmp/cut.err" || fail "cut, CRC: $(cat "$tmp/cut.err")"
[[ $(wc -l <"$tmp/cut.jsonl") -gt 40000 ]] || fail "the records before the cut were not written"

# Not a log at all.
rc=0
"$bin/cfguard" import usdlog "$geo" 2>"$tmp/magic.err" >/dev/null || rc=$?
[[ $rc == 1 ]] || fail "a YAML file as a log exits $rc, not 1"
grep -q 'byte 0: not a uSD log' "$tmp/magic.err" || fail "magic: $(cat "$tmp/magic.err")"

# A geometry that is not one, and a bad --drop: exit 2, the file and key named.
printf 'geos:\n  0:\n    origin: [1, 2]\n' >"$tmp/bad.yaml"
rc=0
echo '' | "$bin/cfguard" estimate --geometry "$tmp/bad.yaml" 2>"$tmp/geo.err" >/dev/null || rc=$?
[[ $rc == 2 ]] || fail "a bad geometry exits $rc, not 2"
grep -q "bad.yaml: geos/0/origin: expected 3 numbers" "$tmp/geo.err" || fail "geometry: $(cat "$tmp/geo.err")"
rc=0
echo '' | "$bin/cfguard" estimate --geometry "$geo" --drop 5:3 2>"$tmp/drop.err" >/dev/null || rc=$?
[[ $rc == 2 ]] || fail "--drop 5:3 exits $rc, not 2"
grep -q "END must be after START" "$tmp/drop.err" || fail "drop: $(cat "$tmp/drop.err")"
# The mocap aligned with log30 from its sweeps: the clock's rate error and the residuals said,
# truth lines inside the flight. Then a mocap file that is not one, and an unknown --motion.
"$bin/cfguard" import usdlog "$log" --sensors-only --vehicle cf30 2>/dev/null |
    "$bin/cfguard" truth --geometry "$geo" --mocap "$data/fw-kalman-core/pose_data30.csv" \
        --output "$tmp/truth.jsonl" 2>"$tmp/truth.err" || fail "truth: $(cat "$tmp/truth.err")"
grep -q 'timestamps in us); mocap time = .* (rate error +1\.1[0-9]* %); 16175 sweeps' "$tmp/truth.err" ||
    fail "truth summary: $(cat "$tmp/truth.err")"
grep -q 'warning' "$tmp/truth.err" && fail "truth warned on the matching track: $(cat "$tmp/truth.err")"
python3 - "$tmp/truth.jsonl" <<'PY' || fail "truth lines: $(head -3 "$tmp/truth.jsonl")"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
assert len(lines) > 10000, len(lines)
assert all(j["type"] == "truth" and j["vehicle"] == "cf30" for j in lines)
t = [j["t_us"] / 1e6 for j in lines]
assert t == sorted(t) and 22.0 < t[0] and t[-1] < 96.0, (t[0], t[-1])
PY
printf 'time,x,y,z\n1,2,3,4\n' >"$tmp/bad.csv"
rc=0
echo '' | "$bin/cfguard" truth --geometry "$geo" --mocap "$tmp/bad.csv" 2>"$tmp/mocap.err" >/dev/null || rc=$?
[[ $rc == 2 ]] || fail "a mocap without timestamps exits $rc, not 2"
grep -q "bad.csv: line 1: no column timestamp" "$tmp/mocap.err" || fail "mocap: $(cat "$tmp/mocap.err")"
rc=0
echo '' | "$bin/cfguard" estimate --geometry "$geo" --motion hover 2>"$tmp/motion.err" >/dev/null || rc=$?
[[ $rc == 2 ]] || fail "--motion hover exits $rc, not 2"
grep -q "expected auto, flying or carried" "$tmp/motion.err" || fail "motion: $(cat "$tmp/motion.err")"
echo "real_cli: ok"
