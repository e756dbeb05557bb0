# pyright: reportOptionalMemberAccess=false, reportOptionalSubscript=false
# (a world's effects, a kind's aero and a peer's last message are Optional in the API; each test's
# setup makes them present, and a None would fail the test at once)
"""The emulated vehicles (bmo3d.mavlink.emulator): PX4's and ArduPilot's modes, arming, takeoff, RTL, streams,
foreign and malformed packets, link loss, signing.

Loopback only; every wait is a bounded loop. Vehicles fly the real MuJoCo world where they fly.
"""

import math
import time

import numpy as np
import pytest
from helpers import free_udp_base

from bmo3d.mavlink import (
    Emulator,
    EmulatorCfg,
    Endpoint,
    KinematicBackend,
    Link,
    Mode,
    WorldBackend,
    frames,
)
from bmo3d.mavlink._pymavlink import mavlink as M

_PORT = [17000]


def _port(n):
    return free_udp_base(_PORT, n, 20)


class Peer:
    """A test ground station: one udpin Link per vehicle, pumping the emulator in the same thread."""

    def __init__(self, em, key=None, tlog=None):
        from bmo3d.mavlink.link import setup_signing

        self.em = em
        self.links = [
            Link.open(Endpoint("udpin", "127.0.0.1", em.cfg.base_port + i), 255, 190, tlog=tlog)
            for i in range(em.backend.n)
        ]
        for link in self.links:
            setup_signing(link.mav, key)
        self.got = []

    def pump(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.em.poll(0.002)
            for k, link in enumerate(self.links):
                for m in link.receive():
                    self.got.append((k, m))
            if until is not None and until():
                return True
        return until is None

    def cmd(self, k, command, *p, target=None):
        p = list(p) + [0.0] * (7 - len(p))
        link = self.links[k]
        link.send(link.mav.command_long_encode(k + 1 if target is None else target, 1, command, 0, *p))

    def ack(self, k, command, seconds=1.0):
        self.got = [
            g for g in self.got if not (g[0] == k and g[1].get_type() == "COMMAND_ACK" and g[1].command == command)
        ]
        self.pump(
            seconds,
            until=lambda: any(kk == k and m.get_type() == "COMMAND_ACK" and m.command == command for kk, m in self.got),
        )
        for kk, m in reversed(self.got):
            if kk == k and m.get_type() == "COMMAND_ACK" and m.command == command:
                return m.result
        return None

    def setpoint(self, k, ned, target=None):
        link = self.links[k]
        link.send(
            link.mav.set_position_target_local_ned_encode(
                0,
                k + 1 if target is None else target,
                1,
                M.MAV_FRAME_LOCAL_NED,
                frames.POSITION_ONLY,
                *ned,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        )

    def stream(self, k, ned, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.setpoint(k, ned)
            self.pump(0.05)

    def last(self, k, mtype):
        for kk, m in reversed(self.got):
            if kk == k and m.get_type() == mtype:
                return m
        return None

    def close(self):
        for link in self.links:
            link.close()
        self.em.close()


def quad_world(n=2):
    from bmo3d.sim import build_world

    pos = np.array([[2.0 * i, 0.0, 0.0] for i in range(n)])
    return WorldBackend(build_world("quadrotor", n, pos))


@pytest.fixture
def px4():
    em = Emulator(quad_world(2), EmulatorCfg(autopilot="px4", base_port=_port(2)))
    peer = Peer(em)
    yield peer
    peer.close()


# --- simulated vehicles ---------------------------------------------------------------------
def test_px4_heartbeat_telemetry_and_requests(px4):
    assert px4.pump(  # LOCAL_POSITION_NED comes at 1 Hz on PX4's GCS link; the first turn may compile kernels
        10.0, until=lambda: all(px4.last(k, "HEARTBEAT") and px4.last(k, "LOCAL_POSITION_NED") for k in range(2))
    )
    hb = px4.last(1, "HEARTBEAT")
    assert hb.get_srcSystem() == 2 and hb.get_srcComponent() == 1
    assert hb.type == M.MAV_TYPE_QUADROTOR and hb.autopilot == M.MAV_AUTOPILOT_PX4
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    px4.cmd(0, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert px4.ack(0, M.MAV_CMD_REQUEST_MESSAGE) == M.MAV_RESULT_ACCEPTED
    assert px4.pump(1.0, until=lambda: px4.last(0, "AUTOPILOT_VERSION") is not None)
    px4.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / 40)
    assert px4.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_ACCEPTED
    assert px4.em.rates[0, 4] == pytest.approx(40.0)
    px4.cmd(0, 12345)
    assert px4.ack(0, 12345) == M.MAV_RESULT_UNSUPPORTED
    for k in range(2):  # PX4 sends GPS_GLOBAL_ORIGIN every 10 s on a GCS link: ask
        px4.cmd(k, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
    want = ("GLOBAL_POSITION_INT", "GPS_GLOBAL_ORIGIN", "HOME_POSITION", "SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE")
    want += ("GPS_RAW_INT", "VFR_HUD", "BATTERY_STATUS")  # PX4's default set on a GCS link
    assert px4.pump(4.0, until=lambda: all(px4.last(k, t) for k in range(2) for t in want))
    gps = px4.last(0, "GPS_RAW_INT")
    assert gps.fix_type == M.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible >= 6
    assert 0 < px4.last(0, "BATTERY_STATUS").battery_remaining <= 100
    # vehicle 2 starts 2 m east of vehicle 1: its own origin (and home) sit east of vehicle 1's
    assert px4.last(1, "GPS_GLOBAL_ORIGIN").longitude > px4.last(0, "GPS_GLOBAL_ORIGIN").longitude
    assert px4.last(1, "GLOBAL_POSITION_INT").relative_alt < 100  # on the ground, mm


def test_px4_offboard_needs_a_fresh_setpoint_then_arms_flies_and_drops_to_hold(px4):
    px4.pump(0.3)
    px4.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert px4.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_TEMPORARILY_REJECTED  # no setpoint yet
    px4.setpoint(0, (1.0, 0.5, -2.0))  # NED: 1 m north, 0.5 m east, 2 m up
    px4.pump(1.3)  # older than COM_OF_LOSS_T (1 s): stale
    px4.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert px4.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_TEMPORARILY_REJECTED
    px4.setpoint(0, (1.0, 0.5, -2.0))  # one fresh setpoint is enough (PX4's OffboardChecks)
    px4.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert px4.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
    px4.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert px4.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
    px4.stream(0, (1.0, 0.5, -2.0), 5.0)
    p = px4.em.backend.positions()[0]
    assert np.allclose(p, [0.5, 1.0, 0.12 + 2.0], atol=0.25)  # ENU, in the MuJoCo world
    assert px4.pump(
        1.5,
        until=lambda: (
            px4.last(0, "HEARTBEAT").custom_mode == 6 << 16
            and px4.last(0, "HEARTBEAT").base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        ),
    )
    assert not px4.em.ap.armed[1]  # the other vehicle was never touched
    # stop streaming: after COM_OF_LOSS_T it leaves offboard for HOLD (AUTO.LOITER)
    hold = px4.em.profile.custom_mode(Mode.HOLD)
    assert px4.pump(3.0, until=lambda: px4.last(0, "HEARTBEAT").custom_mode == hold)
    # land: it descends and disarms itself
    px4.cmd(0, M.MAV_CMD_NAV_LAND)
    assert px4.ack(0, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    assert px4.pump(12.0, until=lambda: not px4.em.ap.armed[0])
    assert px4.em.backend.positions()[0, 2] < 0.3


def test_px4_takeoff_command_and_rtl(px4):
    px4.pump(0.3)
    px4.cmd(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert px4.ack(1, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
    amsl = px4.em.ap.origin_geo[1, 2] + 1.5
    px4.cmd(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, amsl)
    assert px4.ack(1, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
    assert px4.pump(8.0, until=lambda: px4.em.ap.mode[1] == Mode.HOLD)  # AUTO.TAKEOFF ends in LOITER
    assert px4.em.backend.positions()[1, 2] == pytest.approx(0.12 + 1.5, abs=0.3)
    assert px4.last(1, "EXTENDED_SYS_STATE") is None or px4.pump(
        1.5, lambda: px4.last(1, "EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_IN_AIR
    )
    px4.cmd(1, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert px4.ack(1, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_ACCEPTED
    assert px4.pump(15.0, until=lambda: not px4.em.ap.armed[1])
    assert np.allclose(px4.em.backend.positions()[1, :2], [2.0, 0.0], atol=0.3)


def test_ardupilot_guided_arm_takeoff_and_requested_streams():
    em = Emulator(quad_world(1), EmulatorCfg(autopilot="ardupilot", base_port=_port(1)))
    peer = Peer(em)
    try:
        peer.pump(1.5, until=lambda: peer.last(0, "HEARTBEAT"))
        hb = peer.last(0, "HEARTBEAT")
        assert hb is not None and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
        peer.pump(1.0)
        assert peer.last(0, "LOCAL_POSITION_NED") is None  # nothing streamed until asked
        peer.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e5)
        assert peer.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_ACCEPTED
        assert peer.pump(1.0, until=lambda: peer.last(0, "LOCAL_POSITION_NED"))
        peer.cmd(0, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0)
        assert peer.ack(0, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_FAILED  # disarmed, not GUIDED
        peer.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 4)
        assert peer.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
        peer.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert peer.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        peer.setpoint(0, (1.0, 1.0, -2.0))
        peer.pump(1.0)
        assert em.backend.positions()[0, 2] < 0.3  # ArduCopter: GUIDED setpoints wait for a takeoff
        peer.cmd(0, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0)
        assert peer.ack(0, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
        assert peer.pump(8.0, until=lambda: em.backend.positions()[0, 2] > 1.8)
        hb = peer.last(0, "HEARTBEAT")
        assert hb is not None and hb.custom_mode == 4
        peer.setpoint(0, (1.0, -1.0, -2.0))  # GUIDED obeys without a stream
        assert peer.pump(6.0, until=lambda: np.allclose(em.backend.positions()[0], [-1.0, 1.0, 2.12], atol=0.3))
    finally:
        peer.close()


def test_foreign_and_malformed_packets_are_ignored(px4):
    px4.pump(0.3)
    px4.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=7)  # for system 7, not 1
    px4.pump(0.3)
    assert not any(m.get_type() == "COMMAND_ACK" for _, m in px4.got) and not px4.em.ap.armed[0]
    assert px4.em.ignored[0] >= 1
    link = px4.links[0]
    good = link.mav.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(link.mav)
    sock, addr = link.sock, link.remote
    for junk in (b"", b"\xfd", b"\x00" * 300, good[:-3], good[:-1] + bytes([good[-1] ^ 0xFF]), bytes(range(256))):
        sock.sendto(junk, addr)
    px4.pump(0.3)
    assert not px4.em.ap.armed[0] and px4.em.links[0].bad_packets >= 3
    px4.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)  # still alive and answering
    assert px4.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize(
    "vehicle_key,peer_key,works",
    [(b"k" * 32, b"k" * 32, True), (None, None, True), (b"k" * 32, None, False), (b"k" * 32, b"x" * 32, False)],
)
def test_signing(vehicle_key, peer_key, works):
    em = Emulator(KinematicBackend("bflybot", [[0, 0, 0]]), EmulatorCfg(base_port=_port(1), signing_key=vehicle_key))
    peer = Peer(em, key=peer_key)
    try:
        peer.pump(0.3)
        peer.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        result = peer.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM, seconds=0.6)
        assert bool(em.ap.armed[0]) == works
        assert (result == M.MAV_RESULT_ACCEPTED) == works
        if works and vehicle_key:
            hb = peer.last(0, "HEARTBEAT")
            assert hb is not None and hb.get_signed()
    finally:
        peer.close()


def test_ground_vehicles_types_and_no_takeoff():
    em = Emulator(KinematicBackend("waterbot", [[0, 0, 0], [1, 0, 0]]), EmulatorCfg(base_port=_port(2)))
    peer = Peer(em)
    try:
        assert peer.pump(1.5, until=lambda: peer.last(1, "HEARTBEAT"))
        hb = peer.last(1, "HEARTBEAT")
        assert hb is not None and hb.type == M.MAV_TYPE_SURFACE_BOAT
        peer.cmd(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
        assert peer.ack(1, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_UNSUPPORTED
    finally:
        peer.close()


def test_px4_reports_a_sagging_battery_in_battery_status():
    from bmo3d.sim import build_world
    from bmo3d.sim.physics_cfg import BatteryCfg, PhysicsCfg

    pos = np.array([[0.0, 0.0, 2.0], [2.0, 0.0, 2.0]])
    world = build_world("quadrotor", 2, pos, physics=PhysicsCfg(battery=BatteryCfg(charge=0.6)))
    world.set_targets(pos)
    em = Emulator(WorldBackend(world), EmulatorCfg(autopilot="px4", base_port=_port(2)))
    peer = Peer(em)
    try:
        assert peer.pump(5.0, until=lambda: all(peer.last(k, "BATTERY_STATUS") for k in range(2)))
        b = peer.last(1, "BATTERY_STATUS")
        bat = world.effects.battery
        assert b.battery_remaining == pytest.approx(100 * bat.charge[1], abs=1)
        assert b.voltages[:4] == [pytest.approx(bat.voltage[1] / 4 * 1000, abs=30)] * 4 and b.voltages[4] == 65535
        assert 0 < b.current_battery  # hovering: it draws current
    finally:
        peer.close()
    # without [physics.battery] nothing is claimed
    assert WorldBackend(build_world("quadrotor", 2, pos)).battery() is None


def test_ardupilot_extra3_streams_the_packs_battery_status_with_the_charge_consumed():
    from bmo3d.sim import build_world
    from bmo3d.sim.physics_cfg import BatteryCfg, PhysicsCfg

    pos = np.array([[0.0, 0.0, 2.0]])
    world = build_world("quadrotor", 1, pos, physics=PhysicsCfg(battery=BatteryCfg(charge=0.8)))
    world.set_targets(pos)
    em = Emulator(WorldBackend(world), EmulatorCfg(autopilot="ardupilot", base_port=_port(1)))
    peer = Peer(em)
    try:
        assert peer.pump(1.5, until=lambda: peer.last(0, "HEARTBEAT"))
        assert peer.last(0, "BATTERY_STATUS") is None  # ArduPilot streams nothing until asked
        link = peer.links[0]
        link.send(link.mav.request_data_stream_encode(1, 1, M.MAV_DATA_STREAM_EXTRA3, 4, 1))
        assert peer.pump(3.0, until=lambda: peer.last(0, "BATTERY_STATUS"))
        peer.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 4)  # GUIDED, arm, take off: the rotors draw the pack
        assert peer.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
        peer.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert peer.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        peer.cmd(0, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0)
        assert peer.ack(0, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
        assert peer.pump(8.0, until=lambda: em.backend.positions()[0, 2] > 1.8)
        peer.got.clear()
        assert peer.pump(3.0, until=lambda: peer.last(0, "BATTERY_STATUS"))  # a fresh one, in the air
        b = peer.last(0, "BATTERY_STATUS")
        bat = world.effects.battery
        assert b.battery_remaining == pytest.approx(100 * bat.charge[0], abs=1) and b.battery_remaining <= 80
        # the pack started at 80%: what it drew since then, not what it lacks of full
        assert 0 < b.current_consumed == pytest.approx(bat.consumed_mah[0], abs=2)
        assert b.current_consumed < 0.2 * bat.capacity_ah * 1000
    finally:
        peer.close()


def test_a_link_parses_only_the_messages_it_keeps_and_logs_the_rest_whole(tmp_path):
    import socket

    from bmo3d.mavlink.tlog import TlogWriter

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    link = Link(sock, 255, 190, tlog=TlogWriter(tmp_path / "k.tlog"))
    link.keep = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT})
    mav = M.MAVLink(None, 1, 1)
    hb = mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav)
    att = mav.attitude_encode(0, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav)
    try:
        assert [m.get_type() for m in link._decode(att + hb + att)] == ["HEARTBEAT"]  # several frames, one kept
        assert link._decode(att) == [] and link.bad_packets == 0
        assert link._decode(hb[:-2]) == []  # a torn frame gives nothing, as without the filter
        link.keep = None
        assert [m.get_type() for m in link._decode(att)] == ["ATTITUDE"]
    finally:
        link.close()
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tmp_path / "k.tlog"))
    logged = [m.get_type() for m in iter(lambda: conn.recv_match(), None)]
    assert logged.count("ATTITUDE") == 4 and logged.count("HEARTBEAT") == 1
