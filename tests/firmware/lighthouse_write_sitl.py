# SPDX-License-Identifier: Apache-2.0
# The official client (cflib) writes base station 1's geometry and calibration into the real
# firmware's Lighthouse memory, as a lab does with its client after a geometry estimation:
# the values of tests/fixtures/lighthouse_memory/cflib_bytes.py. Prints "written" when the
# firmware acknowledged both.
# Usage: lighthouse_write_sitl.py URI FIXTURE_DIR
import sys
import threading

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.mem import LighthouseMemHelper
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

uri, fixtures = sys.argv[1], sys.argv[2]
sys.path.insert(0, fixtures)
from cflib_bytes import stations  # noqa: E402

cflib.crtp.init_drivers()
geo, cal = stations()
done = {}
with SyncCrazyflie(uri, cf=Crazyflie(rw_cache=None)) as scf:
    helper = LighthouseMemHelper(scf.cf)
    for what, write, data in (("geometry", helper.write_geos, {1: geo}),
                              ("calibration", helper.write_calibs, {1: cal})):
        event = threading.Event()
        write(data, lambda ok, e=event, w=what: (done.__setitem__(w, ok), e.set()))
        if not event.wait(10.0):
            sys.exit(f"no answer to the {what} write")
if not all(done.values()):
    sys.exit(f"the firmware refused a write: {done}")
print("written")
