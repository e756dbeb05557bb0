"""ArduPilot's own ground station (MAVProxy, from PyPI) and pymavlink's helpers fly the ArduPilot personality.

MAVProxy runs as a real process driven through its stdin, as a user types; it logs a .tlog that the
assertions read back with pymavlink. The vehicles are MuJoCo quadrotors in this process (one
simulator for the module, at three times real time), so the tests can wait on what the vehicles really do.
"""

import math
import queue
import shutil
import subprocess
import sys
import threading
import time
from collections import defaultdict

import numpy as np
import pytest
from helpers import free_udp_base
from mavlink_kit import running, wait_until

from bmo3d.mavlink import Emulator, EmulatorCfg, WorldBackend, frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.profiles import Mode

MAVPROXY = shutil.which("mavproxy.py")
pytestmark = [
    pytest.mark.mavproxy,
    pytest.mark.skipif(MAVPROXY is None, reason="mavproxy is not installed (pip install 'bmo3d[test]')"),
]
_PORT = [27000]
ORIGIN = (47.397742, 8.545594, 488.0)
N = 3
MODULES = "log,wp,rally,fence,param,arm,mode,cmdlong,misc"


@pytest.fixture(scope="module")
def sim():
    from bmo3d.sim import build_world

    world = build_world("quadrotor", N, np.array([[4.0 * i, 0.0, 0.0] for i in range(N)]))
    port = free_udp_base(_PORT, N, 10)
    em = Emulator(WorldBackend(world), EmulatorCfg(autopilot="ardupilot", base_port=port, origin=ORIGIN, realtime=3.0))
    with running(em, duration=300.0):
        yield em


class MavProxy:
    """A MAVProxy process on the vehicles' ports, typed at through its stdin."""

    def __init__(self, ports, tlog, state_dir):
        masters = [f"--master=udpin:127.0.0.1:{p}" for p in ports]
        self.proc = subprocess.Popen(
            [sys.executable, MAVPROXY, *masters, f"--logfile={tlog}", f"--state-basedir={state_dir}"]
            + [f"--default-modules={MODULES}", "--source-system=255"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
        )
        self.lines: queue.Queue = queue.Queue()
        self.out: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line)

    def say(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, text: str, seconds: float) -> bool:
        """Wait until MAVProxy prints a line containing ``text``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.out.append(line)
            if text in line:
                return True
        return False

    def close(self) -> str:
        try:
            self.say("exit")
            self.proc.wait(10)
        except (BrokenPipeError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait(5)
        while not self.lines.empty():
            self.out.append(self.lines.get())
        return "".join(self.out)


def read_tlog(path):
    """{(system, type): [(t, msg), ...]} of the vehicles' messages, and MAVProxy's own, from a .tlog."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path))
    got = defaultdict(list)
    while (m := conn.recv_match()) is not None:
        got[(m.get_srcSystem(), m.get_type())].append((m._timestamp, m))
    return got


def rate(got, system, mtype, t0, t1):
    n = sum(1 for t, _ in got[(system, mtype)] if t0 <= t <= t1)
    return n / (t1 - t0)


def geo(e, n):
    lat, lon, _ = frames.ned_to_geodetic(np.array([[n, e, 0.0]]), ORIGIN)
    return float(lat[0]), float(lon[0])


def test_mavproxy_sees_every_vehicle_as_its_own_system_with_the_map_streams(sim, tmp_path):
    tlog = tmp_path / "map.tlog"
    mp = MavProxy([sim.cfg.base_port + k for k in range(N)], tlog, tmp_path)
    try:
        assert mp.expect("Detected vehicle 3:1", 20.0), "MAVProxy saw no third vehicle"
        # MAVProxy sends REQUEST_DATA_STREAM(ALL) every 15 s, and at once when its rates change
        # (streamrate for its first link, streamrate2 for the others)
        mp.say("set streamrate 5")
        mp.say("set streamrate2 3")
        assert wait_until(lambda: np.all(sim.rates[:, 5] == [5.0, 3.0, 3.0]), 5.0), sim.rates[:, 5]
        t0 = time.time()
        time.sleep(3.0)
        t1 = time.time()
        for system in range(1, N + 1):  # each one moving on the map: up 3 m, then down again
            mp.say(f"vehicle {system}")
            mp.say("mode GUIDED")
            mp.say("arm throttle")
            assert wait_until(lambda s=system: sim.ap.armed[s - 1], 5.0), mp.out[-10:]
            mp.say("takeoff 3")
        assert wait_until(lambda: np.all(sim.backend.positions()[:, 2] > 2.7), 15.0), sim.backend.positions()
        for system in range(1, N + 1):
            mp.say(f"vehicle {system}")
            mp.say("mode LAND")
        assert wait_until(lambda: not sim.ap.armed.any(), 20.0), sim.backend.positions()
    finally:
        out = mp.close()
    got = read_tlog(tlog)
    for system in range(1, N + 1):
        assert got[(system, "HEARTBEAT")], (system, out[-2000:])
        assert rate(got, system, "GLOBAL_POSITION_INT", t0, t1) >= 2.0
        assert rate(got, system, "ATTITUDE", t0, t1) >= 2.0
        assert rate(got, system, "SYS_STATUS", t0, t1) >= 0.5
        assert rate(got, system, "GPS_RAW_INT", t0, t1) >= 0.5
        gps = got[(system, "GPS_RAW_INT")][-1][1]
        assert gps.fix_type == 3 and gps.satellites_visible >= 6
    # each vehicle where it stands, 4 m apart eastwards, and each seen to climb 3 m and come down
    lons = [got[(s, "GLOBAL_POSITION_INT")][-1][1].lon for s in range(1, N + 1)]
    assert lons[0] < lons[1] < lons[2]
    for system in range(1, N + 1):
        rel = [m.relative_alt for _, m in got[(system, "GLOBAL_POSITION_INT")]]
        assert max(rel) > 2000 and rel[-1] < 300, (system, max(rel), rel[-1])
    assert sim.ap.params[0]["SR0_POSITION"] in (5.0, 3.0)  # REQUEST_DATA_STREAM lands in the SRn_ parameters


def test_mavproxy_flies_guided_takeoff_goto_a_mission_and_rtl(sim, tmp_path):
    ap, k = sim.ap, 0  # vehicle 1
    home = sim.backend.positions()[k].copy()
    wp = [(home[0] + 6.0, home[1]), (home[0] + 6.0, home[1] + 6.0)]
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{ORIGIN[0]:.7f}\t{ORIGIN[1]:.7f}\t{ORIGIN[2]}\t1"]
    for seq, (e, n) in enumerate(wp, 1):
        lat, lon = geo(e, n)
        lines.append(f"{seq}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t8.0\t1")
    (tmp_path / "mission.txt").write_text("\n".join(lines) + "\n")
    tlog = tmp_path / "flight.tlog"
    mp = MavProxy([sim.cfg.base_port + k], tlog, tmp_path)
    pos = lambda: sim.backend.positions()[k]  # noqa: E731
    try:
        assert mp.expect("Detected vehicle 1:1", 20.0)
        mp.say("set streamrate 5")
        mp.say("mode GUIDED")
        assert wait_until(lambda: ap.mode[k] == Mode.OFFBOARD, 5.0), mp.out
        mp.say("arm throttle")
        assert wait_until(lambda: ap.armed[k], 5.0), mp.out
        mp.say("takeoff 10")
        assert wait_until(lambda: pos()[2] > 9.7, 20.0), pos()
        t_up = time.time()
        lat, lon = geo(home[0] - 5.0, home[1] + 5.0)
        mp.say(f"guided {lat:.7f} {lon:.7f} 10")
        assert wait_until(lambda: np.linalg.norm(pos()[:2] - (home[0] - 5.0, home[1] + 5.0)) < 0.6, 20.0), pos()
        mp.say(f"wp load {tmp_path / 'mission.txt'}")
        assert mp.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED", 10.0), mp.out[-10:]
        assert len(sim.missions.mission(k)) == 3
        mp.say("mode AUTO")
        assert wait_until(lambda: ap.mode[k] == Mode.AUTO, 5.0)
        assert wait_until(lambda: np.linalg.norm(pos()[:2] - wp[1]) < 1.0 and abs(pos()[2] - 8.1) < 0.8, 30.0), pos()
        assert wait_until(lambda: sim.missions.current[k] >= 3, 10.0), pos()  # the last item reached: the mission done
        mp.say("mode RTL")
        assert wait_until(lambda: not ap.armed[k], 40.0), pos()
        t_end = time.time()
    finally:
        out = mp.close()
    assert np.linalg.norm(pos()[:2] - home[:2]) < 0.6 and pos()[2] < 0.3  # landed at home, disarmed
    got = read_tlog(tlog)
    rel = [m.relative_alt for t, m in got[(1, "GLOBAL_POSITION_INT")]]
    assert max(rel) > 9500, out[-2000:]  # MAVProxy saw it reach 10 m
    assert rate(got, 1, "ATTITUDE", t_up, t_end) >= 2.0
    reached = {m.seq for _, m in got[(1, "MISSION_ITEM_REACHED")]}
    assert {1, 2} <= reached
    modes = [m.custom_mode for _, m in got[(1, "HEARTBEAT")]]
    assert {4, 3, 6} <= set(modes)  # GUIDED, AUTO, RTL as ArduCopter numbers them
    last = got[(1, "HEARTBEAT")][-1][1]
    assert not last.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    acks = {(m.command, m.result) for _, m in got[(1, "COMMAND_ACK")]}
    assert (M.MAV_CMD_NAV_TAKEOFF, M.MAV_RESULT_ACCEPTED) in acks
    batt = [m.battery_remaining for _, m in got[(1, "SYS_STATUS")]]
    assert batt[-1] < batt[0] <= 100  # the flight drained the battery


def test_pymavlink_helpers_of_ardupilots_examples(sim):
    from pymavlink import mavutil

    k = 2  # vehicle 3, untouched by the other tests
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sim.cfg.base_port + k}", source_system=255)
    try:
        hb = conn.wait_heartbeat(timeout=10)
        assert hb is not None and conn.target_system == 3
        conn.set_mode("LOITER")  # by name, through pymavlink's ArduCopter table
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack.command == M.MAV_CMD_DO_SET_MODE and ack.result == M.MAV_RESULT_ACCEPTED
        assert wait_until(lambda: sim.ap.mode[k] == Mode.HOLD, 2.0)
        conn.set_mode("RTL")  # not armable in RTL: ArduPilot's pre-arm answer
        conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        conn.arducopter_arm()
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack.result == M.MAV_RESULT_FAILED
        text = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=5)
        assert text is not None and "armable" in text.text
        conn.set_mode("GUIDED")
        conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        conn.arducopter_arm()
        assert wait_until(lambda: sim.ap.armed[k], 5.0)
        conn.motors_armed_wait()  # returns on the next heartbeat that says armed
        assert conn.motors_armed()
        conn.arducopter_disarm()
        assert wait_until(lambda: not sim.ap.armed[k], 5.0)
        assert math.isfinite(conn.messages["HEARTBEAT"].custom_mode)
    finally:
        conn.close()
