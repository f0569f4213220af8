#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The residual detector live on stock firmware: cfguard-sim serve --stock (no innovation
# stream) with a nominal vehicle and one whose sweep angles get 8 sigma_R of noise from 8 s.
# cfguard-gateway reads each vehicle's base stations from its Lighthouse memory at connect,
# predicts the logged angles (lighthouse.rawAngle*lh2) from the logged estimate and publishes
# them as predicted sweep updates; cfguard-residual runs its run test on them, cfguard-arbiter
# decides, the gateway lands the noisy one with stock commands. The nominal vehicle must have
# no fault; the noisy one a sweep run-test fault within a second of the noise.
# Usage: dds_stock_residual_test.sh BIN_DIR SCENARIO_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
scenarios=$2
source "$(dirname "${BASH_SOURCE[0]}")/processes.sh"

serve_vehicles 2 --stock --speed 2 --duration 16 --scenario "$scenarios/hover.json" \
    --scenario "$scenarios/noise-hover.json"
"$bin/cfguard-residual" >"$tmp/residual.log" 2>&1 & pids+=($!)
"$bin/cfguard-outage" >"$tmp/outage.log" 2>&1 & pids+=($!)
"$bin/cfguard-arbiter" >"$tmp/arbiter.log" 2>&1 & pids+=($!)
"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo.log" & pids+=($!)
"$bin/cfguard" echo innovation >"$tmp/innovations.jsonl" 2>"$tmp/echo-innovation.log" & pids+=($!)
"$bin/cfguard-gateway" --uri "nominal=${uris[0]}" --uri "noisy=${uris[1]}" \
    >"$tmp/gateway.log" 2>&1 & pids+=($!)

wait "$sim" || fail "cfguard-sim serve failed"
sleep 0.5
grep -q 'noisy: 2 base stations in its Lighthouse memory (2 calibrated)' "$tmp/gateway.log" ||
    fail "the gateway did not read the stations from the Lighthouse memory"
python3 - "$tmp/sim.out" "$tmp/faults.jsonl" "$tmp/innovations.jsonl" <<'PY' || fail "stock residual checks"
import json, sys
nominal, noisy = [json.loads(l) for l in open(sys.argv[1])]
faults = [json.loads(l) for l in open(sys.argv[2])]
batches = [json.loads(l) for l in open(sys.argv[3])]
updates = [u for b in batches if b["vehicle"] == "nominal" for u in b["updates"]]
# Photodiode 0 of two stations, two sweeps each, every 40 ms a station: ~50 predicted
# updates a second, all of the sweep channel, all predicted.
assert len(updates) > 300, f"only {len(updates)} predicted updates for nominal"
assert all(u["channel"] == "sweep" and u.get("predicted") for u in updates), updates[:3]
nis = sorted(u["nis"] for u in updates)
mean = sum(nis) / len(nis)
assert 0.3 < mean < 3.0, f"nominal NIS mean {mean}"
assert all(f["vehicle"] == "noisy" for f in faults), f"a fault for the nominal vehicle: {faults}"
runs = [f for f in faults if f["kind"] == "run_test" and f["active"]]
assert runs, f"no run-test fault for noisy: {faults}"
# Noise on every station: the station it names first is either of the two it logs.
named = [f for f in faults if f["kind"] == "station_noise" and f["active"]]
assert all(f["detector"] == "residual" and f["channel"] in ("bs0", "bs1") for f in named), named
t = runs[0]["t_us"] / 1e6
assert runs[0]["channel"] == "sweep", runs[0]
assert 8.0 <= t <= 9.0, f"run-test fault at {t} s, noise from 8 s"
assert not [f for f in faults if f["detector"] == "outage"], f"an outage: {faults}"
assert noisy["landed_at_s"] is not None, f"noisy did not land: {noisy}"
print(f"noisy: run-test fault at {t:.2f} s, landed at {noisy['landed_at_s']} s; "
      f"nominal: {len(updates)} predicted updates, NIS mean {mean:.2f}")
PY
grep -q 'noisy -> descent (run_test)' "$tmp/arbiter.log" || fail "no descent decided for noisy"
echo "dds_stock_residual_test: ok"
