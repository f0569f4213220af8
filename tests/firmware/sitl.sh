# SPDX-License-Identifier: Apache-2.0
# Sourced by the firmware tests (after processes.sh): the real Crazyflie firmware built as a
# Linux program (../shared/tools/crazyflie-sitl, never part of the tree) into BUILD_DIR/sitl.
#   sitl_require SITL_DIR BUILD_DIR: sets `cf2`; exits 77 (skipped) without the tool, unless
#     CFGUARD_REQUIRE_SITL=1, and fails when the build fails.
#   sitl_start NAME CLIENT_PORT FIRMWARE_PORT [IMU_HZ]: one vehicle on udp://127.0.0.1:CLIENT_PORT
#     with a stationary IMU (so its supervisor reaches "can fly"), 1000 Hz unless given, booted
#     (its stabilizer loop started; one that hangs in its boot is started again); stopped on exit. The SITL's socket link delivers every datagram it receives, the IMU's included,
#     through a queue of 5 that drops when full (src/hal/src/socketlink.c): at 1 kHz a client
#     packet is lost now and then, which the gateway's requests survive (they are resent) and
#     the official client's over UDP do not.
#   sitl_stop NAME: kills that vehicle's firmware and bridge.
#   sitl_traffic NAME: "CLIENT_TO_FIRMWARE FIRMWARE_TO_CLIENT", the packets its bridge relayed
#     by its last 5-second count: tells a firmware that hears and never answers from a client
#     that never sent.
# The firmware's POSIX port can outlive a SIGTERM by seconds or for good: a stopped firmware
# then goes on talking to the next one's bridge on the same ports, and costs half a core for
# every test after it. Its processes get TERM, then KILL, and are waited for.
sitl_pids=()
declare -A sitl_reapers=()  # by vehicle name; gone before processes.sh's cleanup waits
sitl_kill() {  # sitl_kill PID...
    [[ $# -eq 0 ]] && return 0
    local attempt p alive
    kill "$@" 2>/dev/null || true
    for attempt in $(seq 40); do
        alive=0
        for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
        [[ $alive -eq 0 ]] && return 0
        [[ $attempt -eq 20 ]] && { kill -9 "$@" 2>/dev/null || true; }
        sleep 0.05
    done
}
trap 'kill "${sitl_reapers[@]}" 2>/dev/null || true; sitl_kill "${sitl_pids[@]}"; cleanup' EXIT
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
    # A fresh firmware now and then hangs in its boot, and then answers nothing for as long as it
    # runs: its log stops at the socket after the handshake, or after its self test at "Wait
    # for sensor calibration" (no gyro bias found, the stabilizer never starts; it took 106
    # client packets and sent none). It is up once its stabilizer loop started (seconds); one
    # that does not get there is stopped and started again, three starts in all.
    local start
    for start in 1 2 3; do
        sitl_launch "$@"
        wait_for "$tmp/sitl-$1/cf2.log" 'Starting stabilizer loop' 20 && return 0
        echo "sitl: $1 hung in its boot (start $start): $(tail -2 "$tmp/sitl-$1/cf2.log" |
            tr '\n' ' ')" >&2
        cp "$tmp/sitl-$1/cf2.log" "$tmp/cf2-$1-hung-$start.log"
        sitl_stop "$1"
    done
    fail "the SITL firmware $1 hung in its boot three times"
}
sitl_launch() {
    local ok=0
    "$sitl_dir/run.sh" "$cf2" "$tmp/sitl-$1" "$2" "$3" "${4:-1000}" >"$tmp/sitl-$1.log" 2>&1 ||
        ok=$?
    # Stopped on exit whether or not it came up (run.sh leaves both running when it gives up).
    local started=() f
    for f in cf2 bridge; do
        [[ -f $tmp/sitl-$1/$f.pid ]] && started+=("$(cat "$tmp/sitl-$1/$f.pid")")
    done
    sitl_pids+=("${started[@]}")
    # ctest ends a test past its timeout with a kill that runs no trap: a reaper then stops the
    # vehicle once this script is gone.
    (while kill -0 $$ 2>/dev/null; do sleep 1; done; kill -9 "${started[@]}" 2>/dev/null) \
        </dev/null >/dev/null 2>&1 &
    sitl_reapers[$1]=$!
    [[ $ok -eq 0 ]] || fail "the SITL firmware $1 did not start: $(cat "$tmp/sitl-$1.log" \
        "$tmp/sitl-$1/bridge.log" "$tmp/sitl-$1/cf2.log" 2>/dev/null | tail -20)"
}
sitl_stop() {
    kill "${sitl_reapers[$1]}" 2>/dev/null || true
    unset "sitl_reapers[$1]"
    local stopped=("$(cat "$tmp/sitl-$1/cf2.pid")" "$(cat "$tmp/sitl-$1/bridge.pid")")
    sitl_kill "${stopped[@]}"
    local kept=() p
    for p in "${sitl_pids[@]}"; do
        [[ " ${stopped[*]} " == *" $p "* ]] || kept+=("$p")
    done
    sitl_pids=("${kept[@]}")
}
sitl_traffic() {
    local line
    line=$(grep "stats" "$tmp/sitl-$1/bridge.log" 2>/dev/null | tail -1)
    [[ $line =~ \'fw2cl\':\ ([0-9]+).*\'cl2fw\':\ ([0-9]+) ]] || { echo "0 0"; return; }
    echo "${BASH_REMATCH[2]} ${BASH_REMATCH[1]}"
}
