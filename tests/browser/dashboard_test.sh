#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The dashboard in a real browser: the demo lab (config/lab-sim.json on a test domain and test
# ports) with cfguard-dashboard, and headless Chromium (Debian's) driven by playwright-core
# (dashboard.test.mjs). Independent witnesses on DDS: `cfguard echo` of the fault and override
# topics, and `cfguard watch` for SILENT.
# A Foxglove client (foxglove.test.mjs) subscribes to the same lab meanwhile.
# Usage: dashboard_test.sh BIN_DIR CONFIG_DIR NODE_MODULES ARTEFACT_DIR HTTP_PORT SIM_PORT
#        (the Foxglove port is HTTP_PORT + 1)
#        (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
bin=$1
config=$2
node_modules=$3
artefacts=$4
http_port=$5
sim_port=$6
here=$(dirname "${BASH_SOURCE[0]}")
source "$here/../integration/processes.sh"
[[ -x /usr/bin/chromium ]] || fail "no /usr/bin/chromium (deploy/bootstrap.sh installs it)"
[[ -d $node_modules/playwright-core ]] || fail "no playwright-core in $node_modules (the build's npm ci)"
mkdir -p "$artefacts"

# The demo lab as shipped, but on this test's domain and ports, its faults 8 s later.
foxglove_port=$((http_port + 1))
python3 - "$config/lab-sim.json" "$tmp/lab.json" "$CFGUARD_DOMAIN" "$http_port" "$sim_port" \
    "$foxglove_port" <<'PY'
import json, os, sys
src, dst, domain, http_port, sim_port, foxglove_port = sys.argv[1:]
base = os.path.dirname(os.path.abspath(src))
lab = json.load(open(src))
lab.pop("$schema", None)
lab["domain"] = int(domain)
lab["simulator"]["port"] = int(sim_port)
# The vehicles' faults 8 s later than the demo's: on a loaded machine Chromium and the lab
# take seconds to start, and the page must be live before the first fault to time it.
for v in lab["simulator"]["vehicles"]:
    scenario = json.load(open(os.path.join(base, v["scenario"])))
    for f in scenario.get("faults", []):
        f["at_s"] += 8.0
    v["scenario"] = os.path.join(os.path.dirname(dst), v["name"] + ".json")
    json.dump(scenario, open(v["scenario"], "w"))
names = [s["program"] for s in lab["services"]]
assert "cfguard-dashboard" in names, "the demo lab has no dashboard"
for s in lab["services"]:
    s["args"] = [a.replace("{lab}", base) for a in s.get("args", [])]
    if s["program"] == "cfguard-dashboard":
        assert "--foxglove-port" in s["args"], "the demo lab's dashboard serves no Foxglove"
        s["args"][s["args"].index("--foxglove-port") + 1] = foxglove_port
        s["args"] += ["--port", http_port]
json.dump(lab, open(dst, "w"), indent=1)
PY

"$bin/cfguard" echo fault >"$tmp/faults.jsonl" 2>"$tmp/echo-fault.log" &
pids+=($!)
"$bin/cfguard" echo override --vehicle nominal >"$tmp/nominal-overrides.jsonl" 2>"$tmp/echo-override.log" &
pids+=($!)
"$bin/cfguard" watch --duration 45 --json "$tmp/watch.json" >"$tmp/watch.out" 2>"$tmp/watch.log" &
watch=$!
pids+=("$watch")
# The browser first: it opens the page as soon as the dashboard answers.
node "$here/dashboard.test.mjs" "http://127.0.0.1:$http_port/" "$node_modules" "$artefacts" \
    "$tmp/faults.jsonl" >"$tmp/browser.log" 2>&1 &
browser=$!
pids+=("$browser")
"$bin/cfguard" up --config "$tmp/lab.json" --no-color >"$tmp/up.out" 2>"$tmp/up.log" &
pids+=($!)
wait_for "$tmp/up.out" "serving http://127.0.0.1:$http_port/" 20 || fail "the dashboard did not start"

node "$here/foxglove.test.mjs" "ws://127.0.0.1:$foxglove_port/" "$node_modules" 40 \
    >"$tmp/foxglove.log" 2>&1 &
foxglove=$!
pids+=("$foxglove")
wait "$browser" || { cat "$tmp/browser.log" >&2; fail "the browser test failed"; }
cat "$tmp/browser.log"
wait "$foxglove" || { cat "$tmp/foxglove.log" >&2; fail "the Foxglove client test failed"; }
cat "$tmp/foxglove.log"

# The witnesses: the land the page asked for reached the arbiter as an operator's, and the
# nominal vehicle was never SILENT for cfguard watch either.
grep -q '"reason":"operator_land"' "$tmp/nominal-overrides.jsonl" ||
    fail "no override for nominal with reason operator_land on DDS"
grep -q '"kind":"operator_land".*"detector":"operator"\|"detector":"operator".*"kind":"operator_land"' \
    "$tmp/faults.jsonl" || fail "no operator_land fault event on DDS"
wait "$watch" || fail "cfguard watch failed"
python3 - "$tmp/watch.json" <<'PY' || fail "cfguard watch disagrees"
import json, sys
v = json.load(open(sys.argv[1]))["vehicles"]
assert v["nominal"]["silences"] == 0, f"watch saw nominal SILENT {v['nominal']['silences']} times"
assert "run_test" in v["noisy"]["faults"], v["noisy"]["faults"]
assert "scalar_freq" in v["dark"]["faults"], v["dark"]["faults"]
PY
echo "dashboard_test: ok"
