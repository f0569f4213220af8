# SPDX-License-Identifier: Apache-2.0
# Sourced by the firmware tests (after processes.sh): the real Crazyflie firmware built as a
# Linux program (../shared/tools/crazyflie-sitl, never part of the tree) into BUILD_DIR/sitl.
#   sitl_require SITL_DIR BUILD_DIR: sets `cf2`; exits 77 (skipped) without the tool, unless
#     CFGUARD_REQUIRE_SITL=1, and fails when the build fails.
#   sitl_start NAME CLIENT_PORT FIRMWARE_PORT: one vehicle on udp://127.0.0.1:CLIENT_PORT with
#     a stationary IMU (so its supervisor reaches "can fly"); stopped on exit.
#   sitl_stop NAME: kills that vehicle's firmware and bridge.
sitl_require() {
    sitl_dir=${CFGUARD_SITL:-$1}
    if [[ ! -x $sitl_dir/build.sh ]]; then
        [[ ${CFGUARD_REQUIRE_SITL:-} == 1 ]] && fail "no Crazyflie SITL in $sitl_dir"
        echo "skipped: needs the Crazyflie firmware SITL in $sitl_dir (CFGUARD_SITL)"
        exit 77
    fi
    cf2=$("$sitl_dir/build.sh" "$2/sitl") || fail "the SITL firmware did not build (see $2/sitl)"
    cf2=$(realpath "$cf2")  # run.sh starts it from its run directory
}
sitl_start() {
    local ok=0
    "$sitl_dir/run.sh" "$cf2" "$tmp/sitl-$1" "$2" "$3" 1000 >"$tmp/sitl-$1.log" 2>&1 || ok=$?
    # Stopped on exit whether or not it came up (run.sh leaves both running when it gives up).
    for f in cf2 bridge; do
        [[ -f $tmp/sitl-$1/$f.pid ]] && pids+=("$(cat "$tmp/sitl-$1/$f.pid")")
    done
    [[ $ok -eq 0 ]] || fail "the SITL firmware $1 did not start: $(cat "$tmp/sitl-$1.log" \
        "$tmp/sitl-$1/bridge.log" "$tmp/sitl-$1/cf2.log" 2>/dev/null | tail -20)"
}
sitl_stop() {
    kill "$(cat "$tmp/sitl-$1/cf2.pid")" "$(cat "$tmp/sitl-$1/bridge.pid")" 2>/dev/null || true
    # The ports free again before a restart on them.
    for _ in $(seq 50); do
        kill -0 "$(cat "$tmp/sitl-$1/bridge.pid")" 2>/dev/null || return 0
        sleep 0.1
    done
}
