#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# DDS-Security end to end, loopback only (the capture needs root). `cfguard security init` makes
# the lab's identities, and `cfguard up` runs a secured lab: two simulated vehicles, noisy (8 sigma_R
# sweep noise from 14 s) and nominal, with the gateway, the residual and outage detectors and the
# arbiter. Meanwhile, from outside the lab:
# - an unauthenticated participant publishes freefall overrides and an active fault for nominal:
#   the gateway never executes them, the arbiter never decides on them, nominal flies on;
# - a participant holding the residual detector's valid identity tries to write overrides: it
#   may not create the writer;
# - an unauthenticated reader of the state topic receives nothing, while the tools identity
#   receives it;
# - a capture of the DDS datagrams on loopback finds no vehicle name in any of them, where an
#   unsecured pair publishing the same name shows it in the clear.
# The secured loop must still land noisy after its fault. A missing identity and permissions of
# another identity stop a service with a sentence naming the file.
# Usage: security_test.sh BIN_DIR TOOLS_DIR CONFIG_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
tools=$2
config=$(cd "$3" && pwd)
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"
[[ $(id -u) -eq 0 ]] || fail "the loopback capture needs root"

sim_port=29870
# detector_lost as an alert: on a loaded machine a detector that falls behind must not land
# nominal, whose flight is what shows that the forged overrides and faults had no effect.
# The noise from 14 s, not 8: the secured participants' handshakes (a signature and a key
# agreement per pair) take seconds on a loaded machine, and the loop must be up before it.
python3 - "$config" "$tmp" <<'PY'
import json, sys
config, tmp = sys.argv[1:3]
c = json.load(open(f"{config}/arbiter-sim.json"))
c.setdefault("arbiter", {}).setdefault("actions", {})["detector_lost"] = "alert"
json.dump(c, open(f"{tmp}/arbiter.json", "w"))
s = json.load(open(f"{config}/scenarios/noise-hover.json"))
s["faults"][0]["at_s"] = 14.0
json.dump(s, open(f"{tmp}/noise-hover.json", "w"))
PY
cat >"$tmp/lab.json" <<JSON
{
  "domain": $CFGUARD_DOMAIN,
  "participant_profile": "cfguard_participant_udp",
  "security": "sec",
  "simulator": {"port": $sim_port, "vehicles": [
    {"name": "noisy", "scenario": "$tmp/noise-hover.json"},
    {"name": "nominal", "scenario": "$config/scenarios/hover.json"}]},
  "services": [
    {"name": "gateway", "program": "cfguard-gateway"},
    {"name": "residual", "program": "cfguard-residual"},
    {"name": "outage", "program": "cfguard-outage"},
    {"name": "arbiter", "program": "cfguard-arbiter", "args": ["--config", "$tmp/arbiter.json"]}
  ]
}
JSON
"$bin/cfguard" security init "$tmp/sec" --lab "$tmp/lab.json" >"$tmp/init.log" 2>&1 ||
    fail "cfguard security init: $(cat "$tmp/init.log")"
grep -q "arbiter: role arbiter" "$tmp/init.log" || fail "no arbiter identity: $(cat "$tmp/init.log")"

capture() {  # capture SECONDS OUT: the DDS datagrams of this domain on loopback, and those that
    # carry a vehicle's name as plain bytes
    python3 - "$CFGUARD_DOMAIN" "$1" >"$2" <<'PY'
import socket, struct, sys, time
domain, seconds = int(sys.argv[1]), float(sys.argv[2])
low = 7400 + 250 * domain  # the RTPS ports of the domain: PB + DG * domain + offsets
s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
s.bind(("lo", 0))
s.settimeout(0.2)
seen = plain = 0
end = time.time() + seconds
while time.time() < end:
    try:
        frame = s.recv(65535)
    except socket.timeout:
        continue
    if len(frame) < 42 or frame[12:14] != b"\x08\x00" or frame[23] != 17:  # IPv4, UDP
        continue
    udp = frame[14 + (frame[14] & 15) * 4:]
    if low <= struct.unpack("!H", udp[2:4])[0] < low + 250:
        seen += 1
        plain += b"nominal" in udp[8:] or b"noisy" in udp[8:]
print(seen, plain)
PY
}

"$bin/cfguard" up --config "$tmp/lab.json" --duration 30 --no-color >"$tmp/up.log" 2>"$tmp/up-err.log" &
up=$!
pids+=("$up")
wait_count "$tmp/up.log" '^\[gateway\] .*: connected to udp' 2 15 || fail "the secured gateway did not connect"

# From outside the lab, while it flies.
"$bin/cfguard" echo state >"$tmp/plain-state.jsonl" 2>"$tmp/plain-echo.log" &
plain_echo=$!
CFGUARD_SECURITY_DIR=$tmp/sec "$bin/cfguard" echo state >"$tmp/tools-state.jsonl" 2>"$tmp/tools-echo.log" &
tools_echo=$!
pids+=("$plain_echo" "$tools_echo")
"$tools/forge_publisher" override nominal 8 >"$tmp/forge-override.log" 2>&1 &
forge_override=$!
"$tools/forge_publisher" fault nominal 8 >"$tmp/forge-fault.log" 2>&1 &
forge_fault=$!
pids+=("$forge_override" "$forge_fault")
set +e
CFGUARD_SECURITY_DIR=$tmp/sec CFGUARD_SECURITY_IDENTITY=residual \
    "$tools/forge_publisher" override nominal 1 >"$tmp/forge-detector.log" 2>&1
rc=$?
set -e
[[ $rc -eq 3 ]] && grep -q "^refused: cannot create a writer on cfguard/override/command" "$tmp/forge-detector.log" ||
    fail "the residual detector's identity wrote overrides (rc $rc): $(cat "$tmp/forge-detector.log")"
capture 3 "$tmp/capture.txt"
wait "$forge_override" "$forge_fault" || fail "a forger failed: $(cat "$tmp/forge-override.log" "$tmp/forge-fault.log")"
kill -TERM "$plain_echo" "$tools_echo" 2>/dev/null || true
wait "$up" || fail "cfguard up failed: $(cat "$tmp/up-err.log")"

for s in gateway residual outage arbiter; do
    grep -q "^\[$s\] .*DDS-Security on as $s (role " "$tmp/up.log" || fail "$s did not run secured"
done
[[ ! -s $tmp/plain-state.jsonl ]] || fail "an unauthenticated reader received $(wc -l <"$tmp/plain-state.jsonl") states"
[[ $(grep -c '"vehicle"' "$tmp/tools-state.jsonl") -gt 50 ]] || fail "the tools identity received no states"
read -r seen plain <"$tmp/capture.txt"
echo "security: $seen DDS datagrams captured on loopback in 3 s, $plain with a vehicle's name in the clear"
[[ $seen -gt 100 && $plain -eq 0 ]] || fail "payloads on the wire: $seen datagrams, $plain in plain text"
! grep -q "nominal -> .*(run_test)" "$tmp/up.log" ||
    fail "the arbiter decided on a forged fault: $(grep 'nominal ->' "$tmp/up.log")"
! grep -q "nominal: override 4[0-9]\{9\}" "$tmp/up.log" || fail "the gateway executed a forged override"
grep -q "noisy -> descent (run_test)" "$tmp/up.log" || fail "the secured loop did not answer the noise"
python3 - "$tmp/up.log" <<'PY' || fail "the secured lab's vehicles did not fly as they should"
import json, sys
# The simulator's summaries, in the lab's order (they carry the scenarios' own names).
noisy, nominal = [json.loads(l[len("[sim] "):]) for l in open(sys.argv[1]) if l.startswith("[sim] {")]
print(f"security: noisy landed at {noisy['landed_at_s']} s ({noisy['touchdown_mps']} m/s); "
      f"nominal landed: {nominal['landed_at_s']}")
ok = noisy["landed_at_s"] and noisy["landed_at_s"] > 14 and not noisy["crashed"]
sys.exit(0 if ok and nominal["landed_at_s"] is None and not nominal["crashed"] else 1)
PY

# The capture's own check: the same forged fault, unsecured to an unsecured reader, is readable.
"$bin/cfguard" echo fault >"$tmp/plain-fault.jsonl" 2>/dev/null &
pids+=($!)
"$tools/forge_publisher" fault nominal 4 >/dev/null 2>&1 &
pids+=($!)
capture 3 "$tmp/capture-plain.txt"
read -r seen plain <"$tmp/capture-plain.txt"
[[ $plain -gt 0 ]] || fail "the capture does not see plain payloads ($seen datagrams): it proves nothing"

# Clear errors.
set +e
CFGUARD_SECURITY_DIR=$tmp/sec "$bin/cfguard-outage" --identity nosuch >"$tmp/missing.log" 2>&1
rc=$?
set -e
[[ $rc -ne 0 ]] && grep -q "identity nosuch): missing $tmp/sec/nosuch/cert.pem (cfguard security init" "$tmp/missing.log" ||
    fail "a missing identity: rc $rc, $(cat "$tmp/missing.log")"
cp "$tmp/sec/arbiter/permissions.p7s" "$tmp/sec/outage/permissions.p7s"
set +e
CFGUARD_SECURITY_DIR=$tmp/sec CFGUARD_SECURITY_IDENTITY=outage "$bin/cfguard-outage" >"$tmp/swapped.log" 2>&1
rc=$?
set -e
[[ $rc -ne 0 ]] && grep -q "grants 'CN=arbiter', not CN=outage: the permissions of another identity" "$tmp/swapped.log" ||
    fail "another identity's permissions: rc $rc, $(cat "$tmp/swapped.log")"
echo "security_test: ok"
