#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# cfguard-gateway against the real Crazyflie firmware (SITL, protocol 7, 2024.04, no `pm` log
# group): the gateway builds its telemetry profile from the firmware's own TOC, publishes the
# vehicle without pm.vbat instead of refusing it, says on cfguard/telemetry/capability what is
# missing and which detectors are live, decodes the firmware's values by name (the bridge's
# stationary IMU reads +1 g on z), reconnects when the firmware restarts and logs the missing
# variable once per vehicle, not per connect.
# Usage: gateway_sitl_test.sh BIN_DIR SITL_DIR BUILD_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
source "$(dirname "${BASH_SOURCE[0]}")/../integration/processes.sh"
source "$(dirname "${BASH_SOURCE[0]}")/sitl.sh"
sitl_require "$2" "$3"
uri=udp://127.0.0.1:29850
# A 200 Hz IMU: at 1 kHz the firmware's link queue (sitl.sh) drops the TOC download's requests
# often enough that a reconnect has taken over 60 s.
sitl_start real 29850 29950 200

# The firmware's identity as the official client reads it.
# run.sh returns at the firmware's handshake; its CRTP tasks may still be starting.
for attempt in $(seq 10); do
    "$bin/cfguard" link "$uri" --no-cache >"$tmp/link.out" 2>"$tmp/link.log" && break
    [[ $attempt -eq 10 ]] && fail "cfguard link: $(cat "$tmp/link.log")"
    sleep 0.5
done
grep -q 'firmware 2024.04, protocol 7, 387 log variables, 213 params' "$tmp/link.log" ||
    fail "identity: $(cat "$tmp/link.log")"

"$bin/cfguard-gateway" --uri "real=$uri" >"$tmp/gateway.log" 2>&1 & pids+=($!)
# The first connect downloads both TOCs; the firmware's lossy link queue (sitl.sh) has made that
# take over 20 s.
timeout 60 "$bin/cfguard" echo capability --count 1 >"$tmp/capability.json" 2>"$tmp/echo.log" ||
    fail "no capability record within 60 s"
# The stationary IMU calibrates the gyro bias first (seconds; longer on a loaded machine).
for _ in $(seq 30); do
    timeout 5 "$bin/cfguard" echo state --count 1 2>>"$tmp/echo.log" |
        python3 -c 'import json,sys; sys.exit(0 if json.loads(sys.stdin.readline())["supervisor_bits"] & 8 else 1)' &&
        break
    sleep 1
done
timeout 10 "$bin/cfguard" echo state --count 150 >"$tmp/state.jsonl" 2>>"$tmp/echo.log" ||
    fail "no state samples"
timeout 10 "$bin/cfguard" echo imu --count 5 >"$tmp/imu.jsonl" 2>>"$tmp/echo.log" ||
    fail "no imu batches"
python3 - "$tmp/capability.json" "$tmp/state.jsonl" "$tmp/imu.jsonl" <<'PY' || fail "first connect"
import json, math, sys
cap = json.loads(open(sys.argv[1]).readline())
assert cap["vehicle"] == "real" and cap["protocol_version"] == 7, cap
assert cap["firmware"] == "2024.04" and cap["extension"] == 0, cap
# The firmware logs the stock residual's angles and variances, but with no base station in its
# Lighthouse memory the gateway does not ask for them (the residual is none, for that reason).
# Its one-wire bus lists a Flow deck, whose ranger the deck check would watch, but this build has
# no range group (no range.c): a lost Flow deck goes unseen here, and the capability says so.
assert cap["missing"] == ["pm.vbat", "lighthouse.rawAngle0xlh2", "lighthouse.rawAngle0ylh2",
                          "lighthouse.rawAngle1xlh2", "lighthouse.rawAngle1ylh2",
                          "kalman.varPX", "kalman.varPY", "kalman.varPZ",
                          "range.zrange"], cap["missing"]
# No deck.bc* params in this build: the decks come from the one-wire memories.
assert cap["decks"] == "Lighthouse4, Flow2", cap["decks"]
for v in ("stateEstimate.x", "stateEstimate.vz", "supervisor.info", "stabilizer.thrust",
          "acc.x", "gyro.z", "motor.m1", "motor.m4", "lighthouse.bsActive"):
    assert v in cap["subscribed"], (v, cap["subscribed"])
cov = {d["name"]: d["coverage"] for d in cap["detectors"]}
assert cov == {"residual": "none", "outage": "partial", "deck": "partial", "unbalance": "partial",
               "arbiter": "live", "velocity_observer": "none"}, cov
# 100 (state) + 100 (attitude) + 500 (imu) packets/s
assert abs(cap["log_packets_per_s"] - 700.0) < 1e-3, cap["log_packets_per_s"]
states = [json.loads(l) for l in open(sys.argv[2])]
assert len(states) == 150
for s in states:
    assert s["vehicle"] == "real"
    assert s["vbat_v"] is None, s          # no pm.vbat: unknown, not 0 V
    # No physics and no position source: the estimate may fall freely for the first seconds,
    # so only that it decodes to numbers is asserted; the IMU below checks values by name.
    assert all(math.isfinite(v) for v in s["pos_m"] + s["vel_mps"] + s["rpy_deg"]), s
    assert s["supervisor_bits"] & 8, s     # canFly with the stationary IMU (bit 3)
    assert not s["flying"] and not s["tumbled"], s
    assert s["bs_active"] == 0 and s["lighthouse_deck"], s  # a Lighthouse deck that sees no light
ts = [s["t_us"] for s in states]
gaps = [b - a for a, b in zip(ts, ts[1:])]
# Vehicle time never goes back and advances: at least a third of the 1.49 s that 150 samples
# at 100 Hz span. Not the gaps themselves: a starved firmware's POSIX port stalls (3.2 s once
# in CI) and fires log timers in bursts with its tick count standing still (runs of up to 50
# equal stamps seen), which is the firmware's own.
assert min(gaps) >= 0, ("vehicle time went back", gaps)
assert ts[-1] - ts[0] >= 500_000, ("vehicle time does not advance", gaps)
samples = [x for l in open(sys.argv[3]) for x in json.loads(l)["samples"]]
for x in samples:
    assert abs(x["acc_mps2"][2] - 9.81) < 0.2 and abs(x["acc_mps2"][0]) < 0.2, x
    assert all(abs(g) < 1.0 for g in x["gyro_dps"]), x
    assert x["pwm"] == [0, 0, 0, 0], x     # not flying: motors off
print(f"capability, {len(states)} states and {len(samples)} IMU samples from the real firmware")
PY

# The firmware restarts: the gateway reconnects and publishes again; pm.vbat logged once.
first_connect=$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["connected_ns"])' "$tmp/capability.json")
sitl_stop real
wait_for "$tmp/gateway.log" 'link lost' 5 || fail "the gateway did not see the firmware stop"
sitl_start real 29850 29950 200
# A restarted firmware drops requests while its tasks start (its link's queue of 5 takes the
# 1 kHz IMU too): a reconnect with its TOC download has taken 20 s and more under load.
wait_count "$tmp/gateway.log" 'connected to udp' 2 60 || fail "no reconnect within 60 s"
timeout 10 "$bin/cfguard" echo capability --count 1 >"$tmp/capability2.json" 2>>"$tmp/echo.log" ||
    fail "no capability after the reconnect"
second_connect=$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["connected_ns"])' "$tmp/capability2.json")
(( second_connect > first_connect )) || fail "the capability was not published again"
timeout 10 "$bin/cfguard" echo state --count 10 >/dev/null 2>>"$tmp/echo.log" ||
    fail "no state samples after the reconnect"
n=$(grep -c 'no log variable pm.vbat' "$tmp/gateway.log")
[[ $n -eq 1 ]] || fail "pm.vbat reported $n times, expected once per vehicle"
grep -q 'log block .*: no log variable' "$tmp/gateway.log" && fail "a block was refused"

# What a person sees: cfguard watch and cfguard topics name the live detectors.
timeout 10 "$bin/cfguard" watch --duration 2 --interval 1 --json "$tmp/watch.json" \
    >"$tmp/watch.out" 2>>"$tmp/echo.log" || fail "cfguard watch"
grep -q 'real: .*firmware 2024.04, protocol 7, stock firmware' "$tmp/watch.out" ||
    fail "watch: $(cat "$tmp/watch.out")"
grep -q 'real: none: residual (stock firmware: no innovation stream' "$tmp/watch.out" ||
    fail "watch: no residual coverage line"
grep -q 'real: not in its log: pm.vbat' "$tmp/watch.out" || fail "watch: no missing line"
timeout 10 "$bin/cfguard" topics --duration 2 >"$tmp/topics.out" 2>>"$tmp/echo.log" ||
    fail "cfguard topics"
grep -q '^cfguard/telemetry/capability' "$tmp/topics.out" || fail "topics: no capability topic"
grep -q '^vehicle real:' "$tmp/topics.out" || fail "topics: no vehicle section"
echo "PASS: the gateway publishes the real firmware's vehicle and says what it lacks"
