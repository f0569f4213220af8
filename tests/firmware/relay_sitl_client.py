# SPDX-License-Identifier: Apache-2.0
# The official client (cflib) on the real Crazyflie firmware through cfguard-gateway's relay:
# connects (TOCs served by the gateway), reads and writes a param, logs the motors and the
# supervisor, takes off with the high-level commander and stops with the emergency stop.
# Prints one JSON line of what it measured; the test script checks it.
# Usage: relay_sitl_client.py URI CACHE_DIR
import faulthandler
import json
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

uri, cache = sys.argv[1], sys.argv[2]
# A hang shows where it hangs (the test prints this script's stderr), before the test's timeout.
faulthandler.dump_traceback_later(55, exit=True)
cflib.crtp.init_drivers()
out = {}
lock = threading.Lock()
samples = []  # (host time, m1, supervisor.info)

cf = Crazyflie(rw_cache=cache)
t0 = time.time()
with SyncCrazyflie(uri, cf=cf) as scf:
    scf.wait_for_params()
    out["connect_s"] = time.time() - t0
    out["log_toc"] = sum(len(group) for group in cf.log.toc.toc.values())
    out["estimator"] = int(cf.param.get_value("stabilizer.estimator"))
    cf.param.set_value("commander.enHighLevel", 1)
    time.sleep(0.5)
    out["en_high_level"] = int(cf.param.get_value("commander.enHighLevel"))
    lc = LogConfig(name="sup", period_in_ms=20)
    lc.add_variable("motor.m1", "uint16_t")
    lc.add_variable("supervisor.info", "uint16_t")
    lc.data_received_cb.add_callback(
        lambda ts, d, _: samples.append((time.time(), d["motor.m1"], d["supervisor.info"])))
    cf.log.add_config(lc)
    lc.start()

    def first(after, cond, within):
        end = time.time() + within
        while time.time() < end:
            with lock:
                hit = [s for s in samples if s[0] > after and cond(s)]
            if hit:
                return hit[0][0] - after
            time.sleep(0.01)
        return None

    # The stationary IMU calibrates first: "can fly" (bit 3) within seconds.
    out["can_fly_s"] = first(time.time(), lambda s: s[2] & 8, 30.0)

    # More blocks than the firmware holds (16, the gateway's among them): the firmware itself
    # refuses one, through the relay, and the blocks that run go on running.
    out["fill_created"] = 0
    out["fill_refused"] = None
    for i in range(14):  # cflib keeps 16 of its own at most; "sup" is one
        block = LogConfig(name=f"fill{i}", period_in_ms=1000)
        block.add_variable("stabilizer.roll", "float")
        done = threading.Event()
        result = {}
        block.started_cb.add_callback(lambda *a, r=result, e=done: (r.update(ok=a[-1]), e.set()))
        block.error_cb.add_callback(lambda b, msg, r=result, e=done: (r.update(msg=msg), e.set()))
        cf.log.add_config(block)
        block.start()
        if not done.wait(5.0):
            out["fill_timeout_at"] = i
            break
        if "msg" in result:
            out["fill_refused"] = result["msg"]
            break
        out["fill_created"] += 1
    with lock:
        before = len(samples)
    time.sleep(0.5)
    with lock:
        out["sup_samples_after_refusal"] = len(samples) - before
    cf.commander.send_notify_setpoint_stop()
    t = time.time()
    cf.high_level_commander.takeoff(0.5, 2.0)
    out["motors_on_after_takeoff_s"] = first(t, lambda s: s[1] > 0, 3.0)
    time.sleep(0.5)
    t = time.time()
    cf.loc.send_emergency_stop()
    out["locked_after_estop_s"] = first(t, lambda s: s[2] & 64 and s[1] == 0, 2.0)
    lc.stop()
    out["samples"] = len(samples)
print(json.dumps(out))
