#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# cfguard-recorder in the loop: two simulated vehicles (8 sigma_R sweep noise from 8 s, total
# Lighthouse outage from 8 s), the gateway, the residual and outage detectors and the arbiter
# on one isolated domain, and the recorder. Once both vehicles have landed the recorder is
# killed with SIGKILL. The recording must open cleanly and pass SQLite's integrity check, hold
# samples up to the last second before the kill, and `cfguard export` of it fed to
# `cfguard detect` must decide exactly the faults the live detectors published (and the
# recorder recorded), at the same vehicle times. Then, on a second domain (REPLAY_DOMAIN), fresh
# detectors, arbiter and recorder watch `cfguard replay` of the recording: they must publish
# the same faults at the same vehicle times, and the arbiter must decide the same sequence of
# actions and phases, as live. The live recorder takes the innovation updates best effort (its
# default), the second one with --lossless.
# Usage: recorder_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN and REPLAY_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 2 --speed 2 --duration 16 --scenario "$scenarios/noise-hover.json" \
    --scenario "$scenarios/outage-hover.json"

"$bin/cfguard-recorder" --out "$tmp/rec.sqlite" --flush-ms 200 >"$tmp/recorder.log" 2>&1 &
recorder=$!
pids+=("$recorder")
wait_for "$tmp/recorder.log" "recording to" 10 || fail "the recorder did not start"
"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 & pids+=($!)
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard-gateway" --uri "noisy=${uris[0]}" --uri "dark=${uris[1]}" \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait_for "$tmp/gateway.log" "noisy: override .* acked" 30 || fail "no override for noisy"
wait_for "$tmp/gateway.log" "dark: override .* acked" 30 || fail "no override for dark"
sleep 2.5  # both are down by now; the telemetry keeps flowing into the recording
kill_ns=$(date +%s%N)
kill -KILL "$recorder"
wait "$recorder" 2>/dev/null || true

"$bin/cfguard" export "$tmp/rec.sqlite" --info >"$tmp/info.json" 2>"$tmp/export-info.log" \
    || fail "cfguard export --info cannot read the killed recorder's file"
"$bin/cfguard" export "$tmp/rec.sqlite" --output "$tmp/flight.jsonl" 2>"$tmp/export.log" \
    || fail "cfguard export failed"
"$bin/cfguard" export "$tmp/rec.sqlite" --types fault --output "$tmp/live-faults.jsonl" \
    2>>"$tmp/export.log" || fail "cfguard export of the faults failed"
"$bin/cfguard" detect --input "$tmp/flight.jsonl" --output "$tmp/offline.jsonl" \
    2>"$tmp/detect.log" || fail "cfguard detect on the export failed"

python3 - "$tmp/rec.sqlite" "$kill_ns" "$tmp/info.json" "$tmp/live-faults.jsonl" \
    "$tmp/offline.jsonl" <<'PY' || fail "recording checks"
import json, sqlite3, sys
path, kill_ns, info, live_path, offline_path = sys.argv[1], int(sys.argv[2]), *sys.argv[3:]
db = sqlite3.connect(path)
assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "integrity check failed"
assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
last_ns = db.execute("SELECT MAX(received_ns) FROM samples").fetchone()[0]
lost_s = (kill_ns - last_ns) / 1e9
print(f"last sample {lost_s:.3f} s before the kill")
assert lost_s <= 1.0, f"the last {lost_s:.2f} s before the kill are missing"
meta = json.load(open(info))["meta"]
assert meta.get("innovation_reception") == "best_effort", meta  # the default
counts = json.load(open(info))["samples"]
for topic in ("state", "innovation", "imu", "decks", "link"):
    assert counts.get("cfguard/telemetry/" + topic, 0) > 0, f"no {topic} samples: {counts}"
for topic in ("fault/event", "override/command", "override/ack", "service/heartbeat"):
    assert counts.get("cfguard/" + topic, 0) > 0, f"no {topic} samples: {counts}"

def starts(lines, key):
    out = set()
    for line in lines:
        e = json.loads(line)
        if e.get(key) == "fault" and e["active"] and e["kind"] in ("run_test", "scalar_freq"):
            out.add((e["vehicle"], e["kind"], e["t_us"]))
    return out
live = starts(open(live_path), "type")
offline = starts(open(offline_path), "event")
print("live:", sorted(live))
assert {(v, k) for v, k, _ in live} == {("noisy", "run_test"), ("dark", "scalar_freq")}, live
assert live == offline, f"offline {sorted(offline)} differs from live {sorted(live)}"
PY
echo "recorder: $(grep -c . "$tmp/flight.jsonl") lines exported; offline faults equal live"

# Replay on another domain, to services that never saw the live run.
for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
wait 2>/dev/null || true
pids=()
export CFGUARD_DOMAIN=${REPLAY_DOMAIN:?set a second test domain}
"$bin/cfguard-recorder" --out "$tmp/replayed.sqlite" --lossless >"$tmp/recorder2.log" 2>&1 &
recorder2=$!
pids+=("$recorder2")
wait_for "$tmp/recorder2.log" "recording to" 10 || fail "the second recorder did not start"
"$bin/cfguard-residual" >"$tmp/residual2.log" 2>&1 & pids+=($!)
"$bin/cfguard-outage" >"$tmp/outage2.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" >"$tmp/arbiter2.log" 2>&1 & pids+=($!)
wait_for "$tmp/arbiter2.log" "running" 10 || fail "the replay arbiter did not start"
"$bin/cfguard" replay "$tmp/rec.sqlite" --speed 1 >"$tmp/replay.log" 2>&1 \
    || fail "cfguard replay failed"
sleep 1
kill -INT "$recorder2"
wait "$recorder2" || fail "the second recorder did not stop cleanly"
"$bin/cfguard" export "$tmp/replayed.sqlite" --types fault --output "$tmp/replay-faults.jsonl" \
    2>>"$tmp/export.log" || fail "cfguard export of the replayed faults failed"
"$bin/cfguard" export "$tmp/replayed.sqlite" --info >"$tmp/info2.json" 2>>"$tmp/export.log" \
    || fail "cfguard export --info of the replayed recording failed"
python3 -c 'import json, sys; m = json.load(open(sys.argv[1]))["meta"]
assert m.get("innovation_reception") == "reliable", m
assert json.load(open(sys.argv[1]))["samples"].get("cfguard/telemetry/innovation", 0) > 0' \
    "$tmp/info2.json" || fail "the --lossless recorder did not record its innovations reliably"
decisions() { sed -n 's/.*cfguard-arbiter@[^:]*: \([a-z]* -> .*\), seq .*/\1/p' "$1"; }
decisions "$tmp/arbiter.log" >"$tmp/live-decisions.txt"
decisions "$tmp/arbiter2.log" >"$tmp/replay-decisions.txt"
[[ -s $tmp/live-decisions.txt ]] || fail "no decision in the live arbiter's log"
diff "$tmp/live-decisions.txt" "$tmp/replay-decisions.txt" >&2 \
    || fail "the arbiter decided otherwise on the replay"
python3 - "$tmp/live-faults.jsonl" "$tmp/replay-faults.jsonl" <<'PY' || fail "replay checks"
import json, sys
def events(path):
    return sorted((e["vehicle"], e["kind"], e["active"], e["t_us"])
                  for e in map(json.loads, open(path)) if e["kind"] in ("run_test", "scalar_freq"))
live, replayed = events(sys.argv[1]), events(sys.argv[2])
assert replayed == live, f"replayed {replayed} differs from live {live}"
print("replayed faults equal live:", live)
PY
echo "replay: $(cat "$tmp/replay.log" | tail -1); $(grep -c . "$tmp/live-decisions.txt") decisions equal"
