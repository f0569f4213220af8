# SPDX-License-Identifier: Apache-2.0
# A lab's own flight script, written with the official client (cflib) as any lab writes one,
# flying a vehicle through cfguard-gateway's relay: connect (twice: without and with cflib's
# TOC cache), a param read and write, a log block, a high-level take-off and go-to; then,
# when cfguard overrides the vehicle (its console says so), commands that must be held back
# and an emergency stop that must pass. Prints one JSON line of what it measured; every check
# is made by the test script that runs it.
# Usage: relay_cflib_client.py URI CACHE_DIR
import json
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

uri, cache = sys.argv[1], sys.argv[2]
cflib.crtp.init_drivers()
out = {}


def connect_time():
    t0 = time.time()
    with SyncCrazyflie(uri, cf=Crazyflie(rw_cache=cache)) as scf:
        scf.wait_for_params()
        return time.time() - t0


out["connect_cold_s"] = connect_time()
out["connect_cached_s"] = connect_time()

lock = threading.Lock()
samples = []  # (host time, x, y, z, m1)
console = []

cf = Crazyflie(rw_cache=cache)
cf.console.receivedChar.add_callback(lambda text: console.append(text))
with SyncCrazyflie(uri, cf=cf) as scf:
    scf.wait_for_params()
    out["estimator"] = int(cf.param.get_value("stabilizer.estimator"))
    cf.param.set_value("commander.enHighLevel", 1)
    time.sleep(0.3)
    out["en_high_level"] = int(cf.param.get_value("commander.enHighLevel"))

    lc = LogConfig(name="pose", period_in_ms=20)
    for v in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z"):
        lc.add_variable(v, "float")
    lc.add_variable("motor.m1", "uint16_t")
    lc.add_variable("supervisor.info", "uint16_t")

    def on_data(ts, d, _):
        with lock:
            samples.append((time.time(), d["stateEstimate.x"], d["stateEstimate.y"],
                            d["stateEstimate.z"], d["motor.m1"], d["supervisor.info"]))

    lc.data_received_cb.add_callback(on_data)
    cf.log.add_config(lc)
    lc.start()

    def last():
        with lock:
            return samples[-1] if samples else None

    # cflib ends every connection with a zero RPYT setpoint, which outranks the high-level
    # commander until it is told the setpoints stopped (firmware commander.c).
    cf.commander.send_notify_setpoint_stop()
    hl = cf.high_level_commander
    hl.takeoff(0.5, 2.0)
    time.sleep(4.0)
    out["z_after_takeoff"] = last()[3]
    hl.go_to(0.3, 0.0, 0.5, 0.0, 2.0)
    time.sleep(3.0)
    s = last()
    out["x_after_go_to"], out["z_after_go_to"] = s[1], s[3]

    # Flown until cfguard takes over (the scenario's sweep noise), then commanded upwards.
    deadline = time.time() + 20.0
    while "held back" not in "".join(console) and time.time() < deadline:
        time.sleep(0.05)
    out["told_held"] = "held back" in "".join(console)
    held_from = last()
    out["z_at_hold"] = held_from[3]
    hl.go_to(0.3, 0.0, 1.5, 0.0, 1.0)
    for _ in range(10):  # up, as a setpoint stream: none of it may reach the vehicle now
        cf.commander.send_position_setpoint(0.3, 0.0, 1.5, 0.0)
        time.sleep(0.05)
    with lock:
        during = [s[3] for s in samples if s[0] >= held_from[0]]
    out["z_max_while_held"] = max(during)
    s = last()
    out["z_at_estop"], out["m1_before_estop"] = s[3], s[4]
    t_stop = time.time()
    cf.loc.send_emergency_stop()
    locked = None
    while time.time() < t_stop + 2.0:
        s = last()
        if s[0] > t_stop and s[5] & 64:  # supervisor.info bit 6: locked (reference 7.2)
            locked = s[0] - t_stop
            break
        time.sleep(0.01)
    out["locked_after_estop_s"] = locked
    deadline = time.time() + 5.0
    while "override ended" not in "".join(console) and time.time() < deadline:
        time.sleep(0.05)
    out["told_released"] = "override ended" in "".join(console)
    lc.stop()
    out["samples"] = len(samples)
print(json.dumps(out))
