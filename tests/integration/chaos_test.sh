#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Chaos (ctest label chaos, loopback only): three simulated vehicles for 90 s, each with its
# fault (8 sigma_R sweep noise at 45 s, a total Lighthouse outage at 53 s, a deck coming loose at
# 61 s), behind a lossy UDP link that drops 20 % of the packets each way and corrupts 1 % of
# those toward the gateway (below), while `cfguard up` runs the services and each service in
# turn is SIGKILLed (and restarted by it) and one detector is SIGSTOPped for 2 s. Asserts: every
# vehicle lands after its own fault, not crashed; every fault is detected; no fault event is
# lost (each detector run's sequence numbers contiguous from 1, as an independent subscriber
# received them), every override the arbiter logged reached the topic and got an ack; no service
# died but by the test's hand; every recording opens and exports. Prints the counts.
#
# The arbiter here raises detector_lost as an alert: the test kills every detector on purpose,
# and with the default (levelout, then descent after 3 s) a slow restart would land the vehicles
# before their own faults; detector_lost's own path is tested by integration.detector_deaf.
#
# The proxy also corrupts 1 % of the datagrams toward the gateway (CHAOS_CORRUPT, a share;
# CHAOS_SEED seeds the proxy): a bit flipped or the datagram cut short. Log packets carry no
# checksum: the gateway believes a log timestamp only when the next one follows on from it, an
# innovation's only near the log's, a deck count only when the next repeats it, a tumble only
# from two supervisor readings (docs/protocol.md). Toward the vehicles it only drops: a flipped header bit
# turns the gateway's link ping into a stop setpoint, which any firmware flies; a real radio's
# CRC keeps such packets off the air.
# Usage: chaos_test.sh BIN_DIR TOOLS_DIR CONFIG_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
tools=$2
config=$3
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

python3 - "$config/scenarios" "$tmp" <<'PY'
import json, sys
src, out = sys.argv[1:3]
for name, file, at in (("noisy", "noise-hover.json", 45.0), ("dark", "outage-hover.json", 53.0),
                       ("loose", "deck-detach-hover.json", 61.0)):
    s = json.load(open(f"{src}/{file}"))
    s["vehicle"] = name
    s["duration_s"] = 95
    s["faults"][0]["at_s"] = at
    json.dump(s, open(f"{out}/{name}.json", "w"))
c = json.load(open(f"{src}/../detectors.json"))
c["arbiter"]["actions"]["detector_lost"] = "alert"
c["arbiter"]["base_thrust"] = 44600  # as config/arbiter-sim.json: the simulated vehicle's
json.dump(c, open(f"{out}/arbiter.json", "w"))
PY

serve_vehicles 3 --duration 90 --scenario "$tmp/noisy.json" --scenario "$tmp/dark.json" \
    --scenario "$tmp/loose.json"
start=$(date +%s.%N)
since() { python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$start" "$(date +%s.%N)"; }
at() {  # at SECONDS: sleep until that long after the simulator started
    local left
    left=$(python3 -c "import sys; print(max(0.0, float(sys.argv[1]) - float(sys.argv[2])))" "$1" "$(since)")
    sleep "$left"
}
ports=()
for u in "${uris[@]}"; do ports+=("${u##*:}"); done
"$tools/lossy_udp_proxy" --pair "29910=${ports[0]}" --pair "29911=${ports[1]}" \
    --pair "29912=${ports[2]}" --drop 0.2 --corrupt "${CHAOS_CORRUPT:-0.01}" --seed "${CHAOS_SEED:-7}" \
    >"$tmp/proxy.out" 2>&1 &
proxy=$!
pids+=("$proxy")
wait_count "$tmp/proxy.out" '^proxy ' 3 5 || fail "the proxy did not start"

# The independent subscribers: never killed, they see what reached the topics.
for topic in fault override ack link; do
    "$bin/cfguard" echo "$topic" >"$tmp/$topic.jsonl" 2>"$tmp/echo-$topic.log" &
    pids+=($!)
done

mkdir -p "$tmp/recordings" "$tmp/toc"
cat >"$tmp/lab.json" <<JSON
{
  "domain": $CFGUARD_DOMAIN,
  "services": [
    {"name": "residual", "program": "cfguard-residual"},
    {"name": "outage", "program": "cfguard-outage"},
    {"name": "deck", "program": "cfguard-deck"},
    {"name": "arbiter", "program": "cfguard-arbiter", "args": ["--config", "$tmp/arbiter.json"]},
    {"name": "recorder", "program": "cfguard-recorder", "args": ["--dir", "$tmp/recordings"]},
    {"name": "gateway", "program": "cfguard-gateway",
     "args": ["--uri", "noisy=udp://127.0.0.1:29910", "--uri", "dark=udp://127.0.0.1:29911",
              "--uri", "loose=udp://127.0.0.1:29912", "--toc-cache", "$tmp/toc"]}
  ]
}
JSON
"$bin/cfguard" up --config "$tmp/lab.json" --no-color >"$tmp/up.log" 2>"$tmp/up-err.log" &
up=$!
pids+=("$up")
# Through this link a connect downloads the TOCs at a third of its requests lost: seconds.
wait_count "$tmp/up.log" '^\[gateway\] .*: connected to udp' 3 40 \
    || fail "the gateway did not connect to the three vehicles through the lossy link"
echo "chaos: $(printf '%5.1f' "$(since)") s: the gateway connected to the three vehicles"

kills=0
kill_service() {  # kill_service NAME PROGRAM: SIGKILL the lab's process, wait for its restart
    local pid
    pid=$(pgrep -P "$up" -f "$bin/$2" | head -1) || true
    [[ -n $pid ]] || fail "no $2 to kill at $(since) s"
    kill -KILL "$pid"
    kills=$((kills + 1))
    wait_count "$tmp/up-err.log" "$1 killed by signal Killed; restarting" 1 5 \
        || fail "cfguard up did not restart $1"
    echo "chaos: $(printf '%5.1f' "$(since)") s: $1 SIGKILLed, restarted"
}
kill_service gateway cfguard-gateway
wait_count "$tmp/up.log" '^\[gateway\] .*: connected to udp' 6 30 \
    || fail "the restarted gateway did not connect to the three vehicles again"
echo "chaos: $(printf '%5.1f' "$(since)") s: the gateway reconnected"
kill_service residual cfguard-residual
sleep 3 && kill_service outage cfguard-outage
sleep 3 && kill_service deck cfguard-deck
at 49 && kill_service recorder cfguard-recorder
at 55
stopped=$(pgrep -P "$up" -f "$bin/cfguard-residual" | head -1)
# Within the participants' 3 s lease: stopped longer, it would stop itself to start afresh
# (exit 75, docs/dds.md "A stalled process"), which integration.silence tests.
kill -STOP "$stopped"
sleep 2
kill -CONT "$stopped"
echo "chaos: $(printf '%5.1f' "$(since)") s: residual SIGSTOPped for 2 s"
at 70 && kill_service arbiter cfguard-arbiter

wait "$sim" || fail "cfguard-sim serve failed"
# The overrides decided while the vehicles flew: each must be acked (delivered, refused, or
# failed after its resends or with the link). What the arbiter decides after the simulator
# ended, or while cfguard up stops the lab, no vehicle is there to take.
cp "$tmp/up.log" "$tmp/up-flown.log"
sleep 2
kill -TERM "$up"
wait "$up" || true
kill -TERM "$proxy"
wait "$proxy" || true
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait 2>/dev/null || true

grep -E 'killed by signal (Segmentation|Aborted|Bus|Floating)|exited with code [1-9]' \
    "$tmp/up-err.log" && fail "a service died on its own"
[[ $(grep -c 'killed by signal Killed; restarting' "$tmp/up-err.log") -eq $kills ]] \
    || fail "restarts other than the test's kills"
for r in "$tmp"/recordings/*.sqlite; do
    "$bin/cfguard" export "$r" --info >"$tmp/info.log" 2>&1 || fail "$r does not open: $(cat "$tmp/info.log")"
    "$bin/cfguard" export "$r" --output /dev/null 2>"$tmp/export.log" || fail "export of $r failed"
done
recordings=$(ls "$tmp"/recordings/*.sqlite | wc -l)
[[ $recordings -ge 2 ]] || fail "expected a recording per recorder run, found $recordings"

python3 - "$tmp" "$kills" "$recordings" <<'PY' || fail "chaos"
import json, re, sys
tmp, kills, recordings = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
def lines(name):
    out = []
    for l in open(f"{tmp}/{name}.jsonl"):
        l = l.strip()
        if l.startswith("{"):
            out.append(json.loads(l))
    return out
faults, overrides, acks = lines("fault"), lines("override"), lines("ack")
# Samples the gateway dropped as corrupted: each bridge counts from 0 again after a restart.
implausible, last = 0, {}
for l in lines("link"):
    n, before = l["implausible"], last.get(l["vehicle"], 0)
    implausible += n - before if n >= before else n
    last[l["vehicle"]] = n
summaries = {s["vehicle"]: s for s in (json.loads(l) for l in open(f"{tmp}/sim.out")
                                        if l.startswith("{"))}
expected = {"noisy": ("run_test", 45.0), "dark": ("scalar_freq", 53.0), "loose": ("ow", 61.0)}
problems = []
detected = 0
for v, (kind, at) in expected.items():
    s = summaries[v]
    if s["crashed"] or s["landed_at_s"] is None or s["landed_at_s"] < at:
        problems.append(f"{v}: did not land after its fault at {at} s: {s}")
    if any(f["vehicle"] == v and f["kind"] == kind and f["active"] for f in faults):
        detected += 1
    else:
        problems.append(f"{v}: no active {kind} fault event")
    # Its configured action (config/detectors.json: run_test, scalar_freq and ow descend).
    if not any(o["vehicle"] == v and o["reason"] == kind and o["action"] == "descent"
               for o in overrides):
        problems.append(f"{v}: no descent override for {kind}")
# Fault events: per source and vehicle, each run of the detector numbers them 1, 2, 3, ...
runs = {}
for f in faults:
    key = (f["source"], f["vehicle"])
    seqs = runs.setdefault(key, [[]])
    if seqs[-1] and f["seq"] <= seqs[-1][-1]:
        seqs.append([])  # a restarted detector counts from 1 again
    seqs[-1].append(f["seq"])
for key, seqs in runs.items():
    for run in seqs:
        if run != list(range(1, len(run) + 1)):
            problems.append(f"fault events of {key}: sequence {run}")
# Overrides: every one the arbiter logged reached the topic, and each got an ack.
logged = set()
for l in open(f"{tmp}/up-flown.log"):
    m = re.match(r"\[arbiter\] .*: (\S+) -> .* seq (\d+)", l)
    if m:
        logged.add((m.group(1), int(m.group(2))))
seen = {(o["vehicle"], o["seq"]) for o in overrides}
acked = {(a["vehicle"], a["seq"]) for a in acks}
for o in sorted(logged - seen):
    problems.append(f"override {o} logged by the arbiter, never received")
for o in sorted(logged - acked):
    problems.append(f"override {o} never acked")
proxy = json.loads(open(f"{tmp}/proxy.out").read().splitlines()[-1])
dropped = proxy["to_vehicle"]["dropped"] + proxy["to_gateway"]["dropped"]
corrupted = sum(proxy[d][k] for d in ("to_vehicle", "to_gateway") for k in ("flipped", "truncated"))
passed = proxy["to_vehicle"]["forwarded"] + proxy["to_gateway"]["forwarded"]
print(f"chaos: faults injected 3, detected {detected}; fault events {len(faults)}; "
      f"overrides sent {len(logged)}, received {len(seen & logged)}, acked {len(acked & logged)}; "
      f"restarts {kills} (by SIGKILL), 1 SIGSTOP of 2 s; packets dropped {dropped} and "
      f"corrupted {corrupted} of {dropped + passed}, samples dropped as corrupted by the "
      f"gateway {implausible}; recordings {recordings}")
for v in expected:
    s = summaries[v]
    print(f"chaos: {v} landed at {s['landed_at_s']} s, touchdown {s['touchdown_mps']} m/s")
if problems:
    print("\n".join(problems))
    # What the failing vehicles went through: their decisions, the gateway's lines about them
    # and their supervisors' transitions (the arbiter's detector_lost alerts left out).
    for v in sorted({p.split(":")[0] for p in problems} & set(expected)):
        print(f"== {v}")
        for name in ("up-flown.log", "sim.log"):
            for l in open(f"{tmp}/{name}"):
                if (f" {v}:" in l or f" {v} ->" in l) and "detector_lost" not in l \
                        and "(no fault)" not in l and "cfguard-sim: t=" not in l:
                    print(l.rstrip()[:300])
    sys.exit(1)
PY
echo "chaos_test: ok"
