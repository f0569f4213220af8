#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Debian package on this machine (ctest label deploy; as root, loopback only). It is built with
# CPack from the build tree, and its control data is checked: dependencies from dpkg-shlibdeps,
# every /etc file a conffile, the maintainer scripts. The package is installed with dpkg, and
# `systemd-analyze verify` must pass its units without a word.
# systemd is not PID 1 here, so the units' own ExecStart commands are read from the installed unit
# files and run as their User and groups. They run a lab of installed files only, secured by the
# installed `cfguard security init`, against the installed simulator, and the loop must land the
# noisy vehicle after its fault. A second, unsecured lab discovers through the discovery server's
# unit (secured, its clients do not start: docs/security.md).
# Then: a failed unit's restarts wait as cfguard up's do; an upgrade keeps an edited conffile;
# dpkg -r leaves the conffiles alone, and dpkg -P removes them.
# Usage: package_test.sh BUILD_DIR  (CFGUARD_DOMAIN set by ctest)
set -euo pipefail
build=$1
source "$(dirname "${BASH_SOURCE[0]}")/../integration/processes.sh"
[[ $(id -u) -eq 0 ]] || fail "the package test installs a package: run it as root"
if dpkg-query -W -f='${Status}' cfguard 2>/dev/null | grep -q 'ok installed'; then
    fail "cfguard is installed on this machine; this test installs and purges its own package: dpkg -P cfguard first"
fi
lab=pkgtest
units=/usr/lib/systemd/system
purge() {
    rm -f "/etc/cfguard/$lab.json" "/etc/cfguard/$lab-bad.json" "/etc/cfguard/$lab-ds.json"
    rm -rf "/etc/cfguard/$lab-security"
    rm -rf /var/lib/cfguard/recordings/pkgtest
    dpkg -P cfguard >/dev/null 2>&1 || true
}
trap 'cleanup; purge' EXIT

# 1. The package and its control data.
(cd "$build" && cpack -G DEB -B "$tmp/pkg") >"$tmp/cpack.log" 2>&1 || fail "cpack failed"
deb=$(ls "$tmp"/pkg/cfguard_*_amd64.deb) || fail "cpack made no cfguard_*_amd64.deb"
depends=$(dpkg-deb --field "$deb" Depends)
for d in adduser systemd libc6 libfastrtps2.9 libfastcdr1 libspdlog1.10 libusb-1.0-0 libsqlite3-0; do
    [[ $depends == *"$d"* ]] || fail "Depends lacks $d (dpkg-shlibdeps): $depends"
done
dpkg-deb --control "$deb" "$tmp/control"
etc_files=$(dpkg-deb --contents "$deb" | awk '$1 !~ /^d/ {print $6}' | sed -n 's#^\./etc/#/etc/#p' | sort)
[[ -n $etc_files && $(sort "$tmp/control/conffiles") == "$etc_files" ]] ||
    fail "conffiles ($(tr '\n' ' ' <"$tmp/control/conffiles")) are not the /etc files ($etc_files)"
for s in postinst prerm postrm; do
    [[ -x $tmp/control/$s ]] || fail "no executable $s in the package"
done

# 2. Installed: the user, the files, the units.
# dpkg -i, then apt-get -f install's part, from what this machine has (nothing is fetched): a
# dependency dpkg-shlibdeps named that Debian 12 does not satisfy fails here.
if ! dpkg -i "$deb" >"$tmp/dpkg-i.log" 2>&1; then
    apt-get install -f -y --no-download >"$tmp/apt-f.log" 2>&1 ||
        fail "dpkg -i failed and apt-get -f install could not mend it: $(cat "$tmp/dpkg-i.log" "$tmp/apt-f.log")"
fi
[[ $(dpkg-query -W -f='${Status}' cfguard) == "install ok installed" ]] || fail "not installed"
getent passwd cfguard >/dev/null || fail "no system user cfguard"
[[ $(stat -c %U /var/lib/cfguard) == cfguard ]] || fail "/var/lib/cfguard is not cfguard's"
/usr/bin/cfguard --version | grep -q '^cfguard ' || fail "the installed cfguard does not run"
programs=(gateway residual outage deck unbalance arbiter recorder dashboard discovery-server)
for p in "${programs[@]}"; do
    [[ -f $units/cfguard-$p@.service ]] || fail "no unit cfguard-$p@.service"
done
# verify takes instances of the templates.
(cd /tmp && systemd-analyze verify "$units/cfguard.target" \
    $(printf "cfguard-%s@$lab.service " "${programs[@]}")) >"$tmp/verify.log" 2>&1 ||
    fail "systemd-analyze verify failed: $(cat "$tmp/verify.log")"
[[ ! -s $tmp/verify.log ]] || fail "systemd-analyze verify warns: $(cat "$tmp/verify.log")"

# 3. A lab of the installed files, secured, as the units run it. What systemd would make for
# the units (StateDirectory), the test makes.
install -d -o cfguard -g cfguard /var/lib/cfguard/recordings/pkgtest
sim_port=29990
dash_port=29995
server=127.0.0.1:29996
cat >"/etc/cfguard/$lab.json" <<JSON
{
  "domain": $CFGUARD_DOMAIN,
  "participant_profile": "cfguard_participant_udp",
  "security": "$lab-security",
  "services": [
    {"name": "gateway", "program": "cfguard-gateway", "args": ["--uri", "noisy=udp://127.0.0.1:$sim_port"]},
    {"name": "residual", "program": "cfguard-residual", "args": ["--config", "/etc/cfguard/detectors.json"]},
    {"name": "outage", "program": "cfguard-outage"},
    {"name": "deck", "program": "cfguard-deck"},
    {"name": "arbiter", "program": "cfguard-arbiter", "args": ["--config", "/usr/share/cfguard/arbiter-sim.json"]},
    {"name": "recorder", "program": "cfguard-recorder", "args": ["--dir", "/var/lib/cfguard/recordings/pkgtest"]},
    {"name": "dashboard", "program": "cfguard-dashboard", "args": ["--port", "$dash_port"]}
  ]
}
JSON
/usr/bin/cfguard security init "/etc/cfguard/$lab-security" --lab "/etc/cfguard/$lab.json" \
    >"$tmp/security.log" 2>&1 || fail "the installed cfguard security init: $(cat "$tmp/security.log")"
chown -R cfguard:cfguard "/etc/cfguard/$lab-security"  # the units' user reads its keys
unit_key() {  # unit_key UNIT KEY: the value of KEY= in the installed unit file
    sed -n "s/^$2=//p" "$units/$1"
}
start_unit() {  # start_unit PROGRAM INSTANCE LOG: its ExecStart, as its User, Group and groups
    local unit="cfguard-$1@.service" cmd user group groups
    cmd=$(unit_key "$unit" ExecStart)
    cmd=${cmd//%i/$2}
    user=$(unit_key "$unit" User)
    group=$(unit_key "$unit" Group)
    groups=$(unit_key "$unit" SupplementaryGroups)
    [[ -n $cmd && -n $user && -n $group ]] || fail "$unit: no ExecStart, User or Group"
    local groups_opt=(--clear-groups)
    [[ -n $groups ]] && groups_opt=(--groups "$(getent group "$groups" | cut -d: -f3)")
    # shellcheck disable=SC2086  # the ExecStart line is a command line: split as systemd does
    (cd "$(unit_key "$unit" WorkingDirectory)" &&
        exec setpriv --reuid "$user" --regid "$group" "${groups_opt[@]}" $cmd) >"$3" 2>&1 &
    pids+=($!)
}
setpriv --reuid cfguard --regid cfguard --clear-groups /usr/bin/cfguard-sim serve --port "$sim_port" \
    --duration 22 --scenario /usr/share/cfguard/scenarios/noise-hover.json \
    >"$tmp/sim.out" 2>"$tmp/sim.log" &
sim=$!
pids+=("$sim")
for p in residual outage deck arbiter recorder dashboard gateway; do
    start_unit "$p" "$lab" "$tmp/$p.log"
done
wait "$sim" || fail "the installed cfguard-sim failed"
grep -q "profile cfguard_participant_udp from /etc/cfguard/qos/cfguard.xml" "$tmp/arbiter.log" ||
    fail "the installed arbiter did not load the installed QoS file"
grep -q "^cfguard up: gateway: /usr/bin/cfguard-gateway --uri noisy=" "$tmp/gateway.log" ||
    fail "the gateway's unit did not run the lab's gateway"
grep -q "noisy -> descent (run_test)" "$tmp/arbiter.log" || fail "no descent for the noise fault"
for p in residual outage deck arbiter recorder dashboard gateway; do
    grep -q "DDS-Security on as $p (role " "$tmp/$p.log" || fail "the $p unit did not run secured"
done
python3 - "$tmp/sim.out" <<'PY' || fail "the noisy vehicle did not land after its fault"
import json, sys
s = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")][0]
print(f"package: noisy landed at {s['landed_at_s']} s, touchdown {s['touchdown_mps']} m/s")
sys.exit(0 if s["landed_at_s"] and s["landed_at_s"] > 8.0 and not s["crashed"] else 1)
PY
python3 - "$dash_port" <<'PY' || fail "the installed dashboard does not serve its installed page"
import sys, urllib.request
page = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/", timeout=5).read().decode()
sys.exit(0 if "<title>cfguard" in page else 1)
PY
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait || true
pids=()
ls /var/lib/cfguard/recordings/pkgtest/*.sqlite >/dev/null 2>&1 || fail "the recorder wrote nothing"
echo "package: the installed units' commands ran the secured loop from the installed files"

# The discovery server's unit, unsecured: a client of its lab joins through it.
cat >"/etc/cfguard/$lab-ds.json" <<JSON
{"domain": $CFGUARD_DOMAIN, "participant_profile": "cfguard_participant_udp",
 "discovery_server": "$server",
 "services": [{"name": "discovery-server", "program": "cfguard",
               "args": ["discovery-server", "--listen", "$server"]},
              {"name": "arbiter", "program": "cfguard-arbiter"}]}
JSON
start_unit discovery-server "$lab-ds" "$tmp/discovery-server.log"
start_unit arbiter "$lab-ds" "$tmp/ds-arbiter.log"
wait_for "$tmp/discovery-server.log" "joined: cfguard-arbiter@" 10 ||
    fail "the arbiter did not join through the discovery server's unit"
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait || true
pids=()

# 4. A unit whose process fails: each restart waits longer, as cfguard up's restarts do.
cat >"/etc/cfguard/$lab-bad.json" <<'JSON'
{"services": [{"program": "cfguard-arbiter", "args": ["--config", "/nonexistent.json"]}]}
JSON
install -d -o cfguard -g cfguard "$tmp/run"
chmod 755 "$tmp"
export RUNTIME_DIRECTORY=$tmp/run  # systemd's, kept across a unit's restarts
for n in 1 2 3; do
    start_unit arbiter "$lab-bad" "$tmp/bad$n.log"
    wait "${pids[-1]}" && fail "the failing arbiter's unit exited 0"
done
unset RUNTIME_DIRECTORY
pids=()
! grep -q "starts again" "$tmp/bad1.log" || fail "the first start waited"
grep -q "starts again after 1 failure in a row; waiting 500 ms" "$tmp/bad2.log" ||
    fail "the first restart did not wait 500 ms: $(cat "$tmp/bad2.log")"
grep -q "starts again after 2 failures in a row; waiting 1000 ms" "$tmp/bad3.log" ||
    fail "the second restart did not wait 1000 ms: $(cat "$tmp/bad3.log")"

# 5. An upgrade keeps the lab's edit of a conffile.
python3 - <<'PY'
import json
p = "/etc/cfguard/detectors.json"
c = json.load(open(p))
c["arbiter"]["base_thrust"] = 41234
json.dump(c, open(p, "w"), indent=2)
PY
(cd "$build" && cpack -G DEB -B "$tmp/pkg2" -D CPACK_PACKAGE_VERSION=0.1.0+upgrade) \
    >"$tmp/cpack2.log" 2>&1 || fail "cpack of the upgrade failed"
dpkg -i "$tmp"/pkg2/cfguard_*_amd64.deb >"$tmp/dpkg-u.log" 2>&1 || fail "the upgrade failed"
[[ $(dpkg-query -W -f='${Version}' cfguard) == 0.1.0+upgrade ]] || fail "not upgraded"
grep -q 41234 /etc/cfguard/detectors.json || fail "the upgrade lost the edit of detectors.json"

# 6. Removal keeps the conffiles; purge takes them.
rm -f "/etc/cfguard/$lab.json" "/etc/cfguard/$lab-bad.json" "/etc/cfguard/$lab-ds.json"
rm -rf "/etc/cfguard/$lab-security"
rm -rf /var/lib/cfguard/recordings/pkgtest
dpkg -r cfguard >"$tmp/dpkg-r.log" 2>&1 || fail "dpkg -r failed: $(cat "$tmp/dpkg-r.log")"
[[ ! -e /usr/bin/cfguard && ! -e $units/cfguard-gateway@.service ]] || fail "dpkg -r left programs or units"
[[ -f /etc/cfguard/detectors.json ]] || fail "dpkg -r removed a conffile"
[[ $(dpkg-query -W -f='${Status}' cfguard) == "deinstall ok config-files" ]] || fail "not removed"
dpkg -P cfguard >"$tmp/dpkg-p.log" 2>&1 || fail "dpkg -P failed: $(cat "$tmp/dpkg-p.log")"
[[ ! -e /etc/cfguard && ! -e /usr/share/cfguard && ! -e /var/lib/cfguard ]] ||
    fail "dpkg -P left $(ls -d /etc/cfguard /usr/share/cfguard /var/lib/cfguard 2>/dev/null)"
! dpkg-query -W -f='${Status}' cfguard 2>/dev/null | grep -q installed || fail "still known to dpkg"
echo "package_test: ok"
