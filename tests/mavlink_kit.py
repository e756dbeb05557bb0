"""What the MAVLink tests share: a three-quadrotor mission with a geofence, its vehicles emulated in a thread, and a
watch on the setpoints a bridge streams.
"""

import threading
import time
from contextlib import contextmanager

from helpers import free_udp_base

from bmo3d.mavlink import Emulator, EmulatorCfg, Endpoint, WorldBackend
from bmo3d.mavlink.flight import mission_field, mission_world

MISSION = """
name = "quad3"
iterations = 4
seed = 1
[vehicles]
type = "quadrotor"
count = 3
placement = "explicit"
positions = [[1.0, 1.0], [3.0, 1.0], [1.0, 3.0]]
altitude = 2.0
[arena]
size = [6.0, 6.0]
[bmo]
step_size = 0.6
move_timeout_s = 3.0
[success]
detection_radius = 1.5
[field]
type = "gaussian"
[[field.sources]]
position = [4.5, 4.5]
width = 3.0
[mavlink]
lost_after_s = 1.5
geofence = { floor = 1.0, ceiling = 3.0, min = [0.5, 0.5], max = [5.0, 5.0] }
"""


PORTS = [19000]


@contextmanager
def running(em, duration=120.0):
    """Run the emulator ``em`` in a thread for the ``with`` block (at most ``duration`` s); stop and close it after."""
    stop = threading.Event()
    th = threading.Thread(target=em.run, kwargs={"stop": stop, "duration": duration}, daemon=True)
    th.start()
    try:
        yield em
    finally:
        stop.set()
        th.join(5.0)
        em.close()


def wait_until(cond, seconds, every=0.05):
    """True as soon as ``cond()`` is, False after ``seconds`` of polling it every ``every`` s."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(every)
    return False


class Sim:
    def __init__(self, mission):
        self.world = mission_world(mission)
        self.port = free_udp_base(PORTS, self.world.n, 10)
        self.em = Emulator(WorldBackend(self.world), EmulatorCfg(base_port=self.port), field=mission_field(mission))
        self._running = running(self.em)
        self._running.__enter__()

    def endpoints(self):
        return [Endpoint("udpin", "127.0.0.1", self.port + i) for i in range(self.world.n)]

    def close(self):
        self._running.__exit__(None, None, None)


def watch_setpoints(bridge, box):
    """Wrap the bridge's sender: every setpoint it streams is checked against the fence box."""
    outside = []
    send = bridge._send_setpoint

    def checked(v, target_w):
        if v.armed and not box.contains(target_w[None, :], tol=1e-6)[0]:
            outside.append((v.k, target_w.copy()))
        send(v, target_w)

    bridge._send_setpoint = checked
    return outside
