#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed, then runs the main job on simulated Crazyflies:
#   1. cfguard up starts the lab of config/lab-sim.json: cfguard-sim serve with three vehicles
#      (nominal; 8 sigma_R sweep noise from 8 s; a total Lighthouse outage from 8 s), the
#      gateway, the residual, outage and deck detectors, the arbiter and the dashboard
#      (http://127.0.0.1:8080/; --keep keeps the lab up after its checks until Ctrl-C, for the
#      page), as separate processes
#      that find each other over DDS on this machine's loopback only. cfguard watch prints a
#      status line per vehicle every 2 s and, after 30 s, a timeline per vehicle. The demo
#      succeeds only if the nominal vehicle had no fault and the two faulty ones landed, and
#      the simulator saw no crash (its summary per vehicle: touchdown under 1 m/s).
#   2. cfguard unbalance on a simulated flight with a damaged propeller (offline): the total it
#      finds, and (not yet) which propeller.
#   3. cfguard evaluate flies the thesis' Table 5.1 experiment closed-loop (simulator,
#      detectors and arbiter in one process), 5 runs per cell, then the same cells watched as
#      stock firmware is watched (--stock: no innovation stream).
# --no-build runs the build as it is (the tests run the demo so).
#   4. and its Table 5.3 experiment (a total outage on a circle at 1, 2 and 3 m/s, each
#      emergency strategy), 5 runs per cell.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
for arg in "$@"; do
    case "$arg" in
        -h|--help) echo "usage: deploy/demo.sh [--no-build] [--keep]   (writes its files to a temporary directory)"
                   echo "       --no-build: use the build as it is, no package check, no build"
                   echo "       --keep: after the lab's checks, keep it up for the dashboard until Ctrl-C"; exit 0 ;;
        --no-build) no_build=1 ;;
        --keep) keep=1 ;;
        *) echo "demo.sh: unknown argument '$arg'" >&2; exit 2 ;;
    esac
done
[[ -n ${no_build:-} ]] || "$root/deploy/bootstrap.sh"
dir=${CFGUARD_BUILD_DIR:-$root/build}
cfguard=$dir/bin/cfguard
sim=$dir/bin/cfguard-sim
work=$(mktemp -d)
up_pid=
cleanup() {
    [[ -n $up_pid ]] && kill "$up_pid" 2>/dev/null && wait "$up_pid" 2>/dev/null
    rm -rf "$work"
}
trap cleanup EXIT

echo
echo "== 1. The lab over DDS: 3 simulated Crazyflies, gateway, detectors, arbiter, dashboard (30 s)"
"$cfguard" up --config "$root/config/lab-sim.json" --duration 32 --no-color \
    >"$work/lab.log" 2>&1 &
up_pid=$!
echo "   the dashboard: http://127.0.0.1:8080/ (open it in a browser on this machine)"
"$cfguard" watch --duration 30 --interval 2 --json "$work/summary.json" 2>/dev/null
wait "$up_pid" || true
up_pid=
python3 - "$work/summary.json" "$work/lab.log" <<'PY' || { echo "--- last lines of the lab's log:"; tail -n 30 "$work/lab.log"; exit 1; }
import json, sys
v = json.load(open(sys.argv[1]))["vehicles"]
# The simulator's own account of each vehicle (its summary lines, in the lab's order).
sims = [json.loads(l[len("[sim] "):]) for l in open(sys.argv[2]) if l.startswith("[sim] {")]
ok = True
def check(cond, what):
    global ok
    print(("   ok    " if cond else "   FAIL  ") + what)
    ok = ok and cond
check("nominal" in v and v["nominal"]["flew"] and not v["nominal"]["faults"]
      and not v["nominal"]["landed"], "nominal: flew the whole time, no fault")
for name, kind in (("noisy", "run_test"), ("dark", "scalar_freq")):
    r = v.get(name, {})
    check(kind in r.get("faults", []) and r.get("landed", False),
          f"{name}: {kind} detected, override executed, landed at {r.get('landed_t_s', '?')} s")
for name, r in zip(("nominal", "noisy", "dark"), sims):
    if r.get("touchdown_mps") is not None:
        check(not r["crashed"], f"{name}: touched down at {r['touchdown_mps']:.2f} m/s, no crash")
check(len(sims) == 3 and not any(r["crashed"] for r in sims), "the simulator saw no crash")
lat = [x for n in ("noisy", "dark") for x in v.get(n, {}).get("detect_to_override_sent_ms", [])]
if lat:
    print("   detection to override sent: " + ", ".join(f"{x:.1f} ms" for x in lat))
sys.exit(0 if ok else 1)
PY
if [[ -n ${keep:-} ]]; then
    # The same lab again, without an end, for the page; its faults come again at 8 s.
    echo "   --keep: the lab runs again, for the dashboard at http://127.0.0.1:8080/;" \
         "Ctrl-C stops it and the demo goes on"
    "$cfguard" up --config "$root/config/lab-sim.json" --no-color >"$work/lab-kept.log" 2>&1 &
    up_pid=$!
    trap 'kill -INT "$up_pid" 2>/dev/null' INT
    wait "$up_pid" || true
    trap - INT
    up_pid=
fi

echo
echo "== 2. cfguard unbalance on a simulated flight with a 17 mg tip cut from propeller 2 (374 mg mm)"
"$sim" run --scenario "$root/config/scenarios/thesis-5.4-prop2.json" --out "$work/prop2" >/dev/null
"$cfguard" unbalance --input "$work/prop2/telemetry.jsonl" 2>/dev/null | tee "$work/prop2.json"
"$dir/tests/make_imu_flight" 2 17 30 5 | "$cfguard" unbalance --input - 2>/dev/null >"$work/synthetic.json"
python3 - "$work/prop2.json" "$work/synthetic.json" <<'PY' || exit 1
import json, math, sys
sim, synthetic = (json.loads(open(p).read().strip().splitlines()[-1]) for p in sys.argv[1:])
rss = math.sqrt(sum(x * x for x in sim["unbalance_mg_mm"]))
ok = True
def check(cond, what):
    global ok
    print(("   ok    " if cond else "   FAIL  ") + what)
    ok = ok and cond
check(abs(rss - 374) <= 0.2 * 374,
      f"simulated flight: the four estimates' root-sum-square is {rss:.0f} mg mm (true 374, 20 %)")
print(f"   NOT   simulated flight: which propeller carries it is not found (named: "
      f"{sim['damaged'] or 'none'}; it is weakly determined through these flights, docs/simulator.md)")
check(synthetic["damaged"] == 2,
      f"a synthetic flight with livelier manoeuvres (the estimator's own model): propeller "
      f"{synthetic['damaged']} named, {synthetic['unbalance_mg_mm'][1]:.0f} mg mm")
sys.exit(0 if ok else 1)
PY

echo
echo "== 3. cfguard evaluate: the thesis' Table 5.1 experiment, 5 closed-loop runs per cell"
"$cfguard" evaluate --suite thesis-5.1 --suites-dir "$root/config/suites" --runs 5 --jobs "$(nproc)" \
    --no-progress --json "$work/thesis-5.1.json"

echo
echo "== 3b. The same cells watched as stock firmware (no innovation stream: the sweep channel"
echo "       predicted from the logged angles at 100 Hz; docs/evaluation.md has 50 runs of both)"
"$cfguard" evaluate --suite thesis-5.1 --suites-dir "$root/config/suites" --runs 5 --jobs "$(nproc)" \
    --no-progress --stock --json "$work/thesis-5.1-stock.json" 2>&1

echo
echo "== 4. cfguard evaluate: the thesis' Table 5.3 experiment, 5 closed-loop runs per cell"
"$cfguard" evaluate --suite thesis-5.3 --suites-dir "$root/config/suites" --runs 5 --jobs "$(nproc)" \
    --no-progress --json "$work/thesis-5.3.json" 2>&1
echo "   (ground distance from the override to touchdown, as the thesis measures it, and from where the"
echo "    positions were lost, 1.1 s earlier; the thesis' best per speed: 0.31, 1.37"
echo "    and 2.58 m. The Kalman strategy's velocity is corrected from the accelerometer's drag"
echo "    while positions are lost: docs/arbiter.md. 50 runs per cell and every suite, with the"
echo "    thesis' figures beside: docs/evaluation.md)"
