"""The simulated vehicles (bmo3d.mavlink.vehicles, emulator) under hostile or careless input: fuzzed commands,
spoofed senders, the autopilot's own geofence, PX4's offboard entry rule.

Real pymavlink peers on 127.0.0.1 only; every wait is a bounded loop.
"""

import math
import os
import socket
import time

import numpy as np
import pytest
from helpers import free_udp_base
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import build
from bmo3d.mavlink import Emulator, EmulatorCfg, Endpoint, KinematicBackend, Link, Mode, Profile, frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.vehicles import BadParam, CommandParams, SwarmAutopilot
from bmo3d.mission.mavlink_cfg import MavlinkCfg

_PORT = [24000 + (os.getpid() % 40) * 100]  # away from the other MAVLink tests' ports


def _port(n=1):
    return free_udp_base(_PORT, n, 10)


class Gcs:
    """A ground station on loopback: one udpin Link per vehicle, pumping the emulator in this thread."""

    def __init__(self, em, key=None):
        from bmo3d.mavlink.link import setup_signing

        self.em = em
        self.links = [
            Link.open(Endpoint("udpin", "127.0.0.1", em.cfg.base_port + i), 255, 190) for i in range(em.backend.n)
        ]
        for link in self.links:
            setup_signing(link.mav, key)
        self.got = []
        self.pump(1.5, until=lambda: all(link.remote for link in self.links))  # each vehicle's first heartbeat

    def pump(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.em.poll(0.002)
            for k, link in enumerate(self.links):
                self.got.extend((k, m) for m in link.receive())
            if until is not None and until():
                return True
        return until is None

    def send(self, k, msg):
        self.links[k].send(msg)

    def cmd(self, k, command, *p):
        p = list(p) + [0.0] * (7 - len(p))
        self.send(k, self.links[k].mav.command_long_encode(k + 1, 1, command, 0, *p))

    def ack(self, k, command, seconds=1.0):
        self.got = [g for g in self.got if not (g[1].get_type() == "COMMAND_ACK" and g[1].command == command)]

        def found():
            acks = (m for kk, m in self.got if kk == k and m.get_type() == "COMMAND_ACK" and m.command == command)
            return next(acks, None)

        self.pump(seconds, until=lambda: found() is not None)
        m = found()
        return None if m is None else m.result

    def count(self, k, mtype):
        return sum(1 for kk, m in self.got if kk == k and m.get_type() == mtype)

    def last(self, k, mtype):
        return next((m for kk, m in reversed(self.got) if kk == k and m.get_type() == mtype), None)

    def close(self):
        for link in self.links:
            link.close()
        self.em.close()


def _emulator(autopilot="px4", kind="quadrotor", n=1, **kw):
    pos = [[2.0 * i, 0.0, 0.0] for i in range(n)]
    return Emulator(KinematicBackend(kind, pos), EmulatorCfg(autopilot=autopilot, base_port=_port(n), **kw))


def _sp_local(ned, frame=M.MAV_FRAME_LOCAL_NED, target=1):
    mav = M.MAVLink(None, 255, 190)
    north, east, down = ned
    return mav.set_position_target_local_ned_encode(
        0, target, 1, frame, frames.POSITION_ONLY, north, east, down, 0, 0, 0, 0, 0, 0, 0, 0
    )


def _autopilot(autopilot="px4", kind="quadrotor", params=None, n=1):
    start = np.array([[2.0 * i, 0.0, 0.0] for i in range(n)])
    return SwarmAutopilot(Profile(autopilot, kind), start, (47.0, 8.0, 400.0), params)


# --- 1. command parameters ------------------------------------------------------------------
def test_command_params_refuse_nan_inf_range_and_fractions():
    p = CommandParams((1.0, math.nan, math.inf, 2.5, -1e30, 3.0, math.nan))
    assert p.number(1) == 1.0 and p.integer(6, 0, 10) == 3
    assert p.number(2, default=7.0) == 7.0 and p.number(7, default=0.0) == 0.0  # NaN = "unset" where allowed
    for bad in (
        lambda: p.number(2),
        lambda: p.number(3),
        lambda: p.number(3, default=0.0),
        lambda: p.integer(4, 0, 10),
        lambda: p.number(5, lo=-1e6),
        lambda: p.integer(6, 0, 2),
    ):
        with pytest.raises(BadParam):
            bad()


#: Every command the simulated vehicles handle, and a few they do not.
HANDLED = (
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    M.MAV_CMD_NAV_LAND,
    M.MAV_CMD_NAV_TAKEOFF,
    M.MAV_CMD_DO_SET_MODE,
    M.MAV_CMD_COMPONENT_ARM_DISARM,
    M.MAV_CMD_GET_HOME_POSITION,
    M.MAV_CMD_SET_MESSAGE_INTERVAL,
    M.MAV_CMD_REQUEST_MESSAGE,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    M.MAV_CMD_MISSION_START,
    M.MAV_CMD_DO_REPOSITION,
    M.MAV_CMD_NAV_LOITER_UNLIM,
)
#: Commands whose param1 is always read: non-finite there must be DENIED.
PARAM1_READ = (
    M.MAV_CMD_DO_SET_MODE,
    M.MAV_CMD_COMPONENT_ARM_DISARM,
    M.MAV_CMD_SET_MESSAGE_INTERVAL,
    M.MAV_CMD_REQUEST_MESSAGE,
)
_SPECIAL = [
    math.nan,
    math.inf,
    -math.inf,
    0.0,
    -1.0,
    1.0,
    0.5,
    6.0,
    4.0,
    32.0,
    49.0,
    2.0**24,
    21196.0,
    1e30,
    -1e30,
    3.4e38,
]
_PARAM = st.one_of(st.sampled_from(_SPECIAL), st.floats(width=32))
_COUNT = {"cases": 0}
_EXAMPLES = int(os.environ.get("BMO3D_FUZZ_EXAMPLES", "300"))  # per autopilot; a longer run: 5000


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_fuzzed_commands_never_crash_and_nonfinite_is_denied(autopilot):
    em = _emulator(autopilot, n=1)
    gcs = Gcs(em)
    gcs.pump(0.2, until=lambda: gcs.last(0, "HEARTBEAT"))
    results = {
        M.MAV_RESULT_ACCEPTED,
        M.MAV_RESULT_TEMPORARILY_REJECTED,
        M.MAV_RESULT_DENIED,
        M.MAV_RESULT_UNSUPPORTED,
        M.MAV_RESULT_FAILED,
    }

    @settings(
        max_examples=_EXAMPLES,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )
    @given(
        cmd=st.sampled_from(HANDLED + (0, 12345, 65535)),
        p=st.lists(_PARAM, min_size=7, max_size=7),
        as_int=st.booleans(),
        xy=st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1)),
    )
    def one(cmd, p, as_int, xy):
        _COUNT["cases"] += 1
        link = gcs.links[0]
        if as_int:
            link.send(
                link.mav.command_int_encode(
                    1, 1, M.MAV_FRAME_GLOBAL, cmd, 0, 0, p[0], p[1], p[2], p[3], xy[0], xy[1], p[6]
                )
            )
        else:
            link.send(link.mav.command_long_encode(1, 1, cmd, 0, *p))
        result = gcs.ack(0, cmd)
        assert result in results  # answered: the swarm is still running
        if cmd in PARAM1_READ and not math.isfinite(p[0]):
            assert result == M.MAV_RESULT_DENIED
        assert np.isfinite(em.ap.goal_w).all() and np.isfinite(em.backend.positions()).all()
        assert not np.isnan(em.rates).any() and not np.isnan(em.next_due).any()
        assert np.all(em.rates <= 100.0)

    one()
    try:  # still flying normally: set mode, arm, the heartbeat says so
        gcs.cmd(0, M.MAV_CMD_NAV_LAND)
        gcs.pump(0.1)
        gcs.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        assert gcs.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        gcs.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 0)
        assert gcs.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_ACCEPTED
        n = gcs.count(0, "HEARTBEAT")
        assert gcs.pump(2.5, until=lambda: gcs.count(0, "HEARTBEAT") > n)
    finally:
        gcs.close()
    print(f"fuzzed {_COUNT['cases']} commands so far")


@pytest.mark.parametrize("cmd", [176, 400, 410, 511, 512, 520])
def test_the_reported_nan_commands_are_answered(cmd):
    em = _emulator("px4")
    gcs = Gcs(em)
    try:
        gcs.pump(0.1)
        for v in (math.nan, math.inf, -math.inf):
            gcs.cmd(0, cmd, v, v, v, v, v, v, v)
            result = gcs.ack(0, cmd)
            # 410 and 520 read no parameter: accepted as PX4 does; the others need param1
            assert result == (M.MAV_RESULT_ACCEPTED if cmd in (410, 520) else M.MAV_RESULT_DENIED)
    finally:
        gcs.close()


def test_set_message_interval_bounds():
    em = _emulator("ardupilot")
    gcs = Gcs(em)
    lpn = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    try:
        for interval, result in (
            (1.0, M.MAV_RESULT_ACCEPTED),
            (-5.0, M.MAV_RESULT_DENIED),
            (1e12, M.MAV_RESULT_ACCEPTED),
            (-1.0, M.MAV_RESULT_ACCEPTED),
        ):
            gcs.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, lpn, interval)
            assert gcs.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == result
            if interval == 1.0:
                assert em.rates[0, 4] == 100.0  # capped
        assert em.rates[0, 4] == 0.0 and em.next_due[0, 4] == math.inf  # -1: off
        gcs.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, 33.5, 1e5)  # not a message id
        assert gcs.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_DENIED
        gcs.cmd(0, M.MAV_CMD_SET_MESSAGE_INTERVAL, 2.0**24, 1e5)
        assert gcs.ack(0, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_DENIED
    finally:
        gcs.close()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_gps_global_origin_answers_request_message(autopilot):
    em = _emulator(autopilot)
    gcs = Gcs(em)
    try:
        gcs.pump(0.1)
        gcs.got.clear()
        gcs.cmd(0, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
        assert gcs.ack(0, M.MAV_CMD_REQUEST_MESSAGE) == M.MAV_RESULT_ACCEPTED
        assert gcs.pump(1.0, until=lambda: gcs.last(0, "GPS_GLOBAL_ORIGIN"))
        o = gcs.last(0, "GPS_GLOBAL_ORIGIN")
        assert o is not None
        assert (o.latitude, o.longitude) == (
            int(round(em.ap.origin_geo[0, 0] * 1e7)),
            int(round(em.ap.origin_geo[0, 1] * 1e7)),
        )
    finally:
        gcs.close()


# --- 2. who a link follows -----------------------------------------------------------------
def _attacker(system=42, component=1):
    from pymavlink import mavutil

    return mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=system, source_component=component)


def _raw_count(conn, seconds=0.3):
    """Frames that arrive on a pymavlink connection within ``seconds``."""
    n, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        if conn.recv_match(blocking=True, timeout=0.05) is not None:
            n += 1
    return n


def _spoof(conn, to, msg):
    conn.port.sendto(msg.pack(conn.mav), to)


def test_a_foreign_heartbeat_does_not_redirect_a_vehicle():
    em = _emulator("px4", n=1)
    gcs = Gcs(em)
    bad = _attacker(42, 190)
    spoof = _attacker(255, 1)  # the GCS's system id, another component
    vehicle = em.links[0].sock.getsockname()
    try:
        gcs.send(0, gcs.links[0].mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
        gcs.pump(0.3)
        for conn in (bad, spoof):
            for _ in range(20):  # a flood
                _spoof(conn, vehicle, conn.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
        n = gcs.count(0, "LOCAL_POSITION_NED")
        gcs.pump(0.6)
        assert gcs.count(0, "LOCAL_POSITION_NED") > n  # telemetry still comes to the ground station
        assert _raw_count(bad) == 0 and _raw_count(spoof) == 0  # and never to the spoofers
        assert em.links[0].refused_senders >= 40
        # the real ground station restarts on another port: the vehicle follows it there
        moved = _attacker(255, 190)
        _spoof(moved, vehicle, moved.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
        gcs.pump(0.3)
        assert _raw_count(moved, 0.5) > 0
        moved.close()
    finally:
        bad.close()
        spoof.close()
        gcs.close()


def test_under_signing_an_unsigned_spoof_of_the_gcs_is_not_followed():
    key = b"s" * 32
    em = _emulator("px4", signing_key=key)
    gcs = Gcs(em, key=key)
    spoof = _attacker(255, 190)  # the right ids, no key
    try:
        gcs.send(0, gcs.links[0].mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
        gcs.pump(0.3)
        for _ in range(10):
            _spoof(
                spoof,
                em.links[0].sock.getsockname(),
                spoof.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4),
            )
        n = gcs.count(0, "LOCAL_POSITION_NED")
        gcs.pump(0.5)
        assert gcs.count(0, "LOCAL_POSITION_NED") > n and _raw_count(spoof) == 0
    finally:
        spoof.close()
        gcs.close()


def test_a_listening_link_locks_onto_its_vehicle_not_a_heartbeat_flood():
    """The bridge's kind of link (udpin): a flood from system 42 does not divert what it sends."""
    em = _emulator("px4", n=1)
    gcs = Gcs(em)
    flood = _attacker(42, 1)
    link = gcs.links[0]
    try:
        assert gcs.pump(1.0, until=lambda: gcs.last(0, "HEARTBEAT"))
        vehicle = link.remote
        assert link.peer_system == 1 and vehicle == em.links[0].sock.getsockname()
        for _ in range(50):
            _spoof(
                flood,
                ("127.0.0.1", em.cfg.base_port),
                flood.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, 4),
            )
        gcs.pump(0.2)
        assert link.remote == vehicle
        gcs.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)  # the command still reaches the vehicle
        assert gcs.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED and em.ap.armed[0]
        assert _raw_count(flood, 0.2) == 0
    finally:
        flood.close()
        gcs.close()


# --- 3. exclusive ports --------------------------------------------------------------------
def test_a_second_bind_on_a_vehicle_port_fails_in_one_line():
    port = _port()
    first = Link.open(Endpoint("udpin", "127.0.0.1", port), 255, 190)
    try:
        with pytest.raises(BmoInputError) as err:
            Link.open(Endpoint("udpin", "127.0.0.1", port), 255, 190)
        text = str(err.value)
        assert str(port) in text and "in use" in text and "\n" not in text
        for opt in (socket.SO_REUSEADDR, socket.SO_REUSEPORT):  # even a process that asks to share
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, opt, 1)
            with pytest.raises(OSError):
                s.bind(("127.0.0.1", port))
            s.close()
    finally:
        first.close()
    sharer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # and the other way round
    sharer.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sharer.bind(("127.0.0.1", port))
    try:
        with pytest.raises(BmoInputError, match=f"UDP port {port} is already in use"):
            Link.open(Endpoint("udpin", "127.0.0.1", port), 255, 190)
    finally:
        sharer.close()


# --- 4. the vehicles' own geofence ----------------------------------------------------------
def test_geofence_is_off_by_default_and_nonfinite_setpoints_are_refused():
    for ap in (_autopilot("px4"), _autopilot("ardupilot")):
        assert tuple(ap.fence_limits()[0]) == (math.inf, math.inf, -math.inf)
        assert ap.inside_fence(np.array([[1e6, 0.0, 1e6]])).all()
    ap = _autopilot("px4")
    assert ap.setpoint_local(0, _sp_local((0.0, 0.0, -1e6)), 0.0)  # finite and no fence: followed, as PX4
    for bad in ((math.nan, 0.0, -2.0), (0.0, math.inf, -2.0), (0.0, 0.0, -math.inf)):
        assert not ap.setpoint_local(0, _sp_local(bad), 0.1)
    mav = M.MAVLink(None, 255, 190)
    for alt in (math.nan, math.inf):
        msg = mav.set_position_target_global_int_encode(
            0, 1, 1, M.MAV_FRAME_GLOBAL_INT, frames.POSITION_ONLY, 470000000, 80000000, alt, 0, 0, 0, 0, 0, 0, 0, 0
        )
        assert not ap.setpoint_global(0, msg, 0.2)
    assert np.isfinite(ap.sp_w[0]).all()


@pytest.mark.parametrize(
    "autopilot,params",
    [
        ("px4", {"GF_MAX_HOR_DIST": 10.0, "GF_MAX_VER_DIST": 20.0}),
        ("ardupilot", {"FENCE_ENABLE": 1.0, "FENCE_RADIUS": 30.0, "FENCE_ALT_MAX": 20.0, "FENCE_TYPE": 15.0}),
    ],
)
def test_geofence_refuses_setpoints_and_takeoffs_beyond_it(autopilot, params):
    ap = _autopilot(autopilot, params=params)
    hor = params.get("GF_MAX_HOR_DIST", params.get("FENCE_RADIUS"))
    ap.mode[0] = int(Mode.OFFBOARD)
    ap.armed[0] = True
    ap.pos_w[0] = (0.0, 0.0, 5.0)  # flying
    assert ap.setpoint_local(0, _sp_local((hor - 1.0, 0.0, -10.0)), 0.0)
    assert ap.goal_w[0] == pytest.approx((0.0, hor - 1.0, 10.0))
    for ned in ((hor + 1.0, 0.0, -10.0), (0.0, 0.0, -21.0), (0.0, 0.0, -1e30)):
        assert not ap.setpoint_local(0, _sp_local(ned), 0.1)
        assert ap.goal_w[0] == pytest.approx((0.0, hor - 1.0, 10.0))  # still the last good one
    if autopilot == "ardupilot":  # FENCE_TYPE bit 8: a floor (FENCE_ALT_MIN, -10 m)
        assert not ap.setpoint_local(0, _sp_local((0.0, 0.0, 50.0)), 0.2)
    ground = _autopilot(autopilot, params=params)
    ground.armed[0] = True
    ground.mode[0] = int(Mode.OFFBOARD)
    amsl = ground.origin_geo[0, 2] + 25.0
    assert (
        ground.command(
            0, M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan, amsl if autopilot == "px4" else 25.0), 0.0
        )
        == M.MAV_RESULT_DENIED
    )


@pytest.mark.parametrize(
    "autopilot,kind,name,value,expect",
    [
        ("px4", "quadrotor", "GF_ACTION", 0, "OFFBOARD"),
        ("px4", "quadrotor", "GF_ACTION", 1, "OFFBOARD"),
        ("px4", "quadrotor", "GF_ACTION", 2, "HOLD"),
        ("px4", "quadrotor", "GF_ACTION", 3, "RTL"),
        ("px4", "quadrotor", "GF_ACTION", 4, "disarmed"),
        ("px4", "quadrotor", "GF_ACTION", 5, "LAND"),
        ("ardupilot", "quadrotor", "FENCE_ACTION", 0, "OFFBOARD"),
        ("ardupilot", "quadrotor", "FENCE_ACTION", 1, "RTL"),
        ("ardupilot", "quadrotor", "FENCE_ACTION", 2, "LAND"),
        ("ardupilot", "quadrotor", "FENCE_ACTION", 4, "HOLD"),
        ("ardupilot", "waterbot", "FENCE_ACTION", 1, "RTL"),
        ("ardupilot", "waterbot", "FENCE_ACTION", 2, "HOLD"),
        ("px4", "bflybot", "GF_ACTION", 5, "HOLD"),  # a rover cannot land: it holds
    ],
)
def test_a_breach_takes_the_fence_action(autopilot, kind, name, value, expect):
    fence = {"GF_MAX_HOR_DIST": 30.0} if autopilot == "px4" else {"FENCE_ENABLE": 1.0, "FENCE_RADIUS": 30.0}
    ap = _autopilot(autopilot, kind, params=dict(fence, **{name: value}))
    ap.armed[0], ap.mode[0], ap.last_sp[0] = True, int(Mode.OFFBOARD), 0.0  # a fresh setpoint stream
    z = 5.0 if kind == "quadrotor" else 0.0
    vel = np.zeros((1, 3))
    ap.update(np.array([[29.0, 0.0, z]]), vel, 0.0)
    assert Mode(int(ap.mode[0])).name == "OFFBOARD" and not ap.breached[0]
    ap.update(np.array([[31.0, 0.0, z]]), vel, 0.1)
    assert ap.breached[0] and (0, "geofence breached") in ap.events
    if expect == "disarmed":
        assert not ap.armed[0]
    else:
        assert Mode(int(ap.mode[0])).name == expect and ap.armed[0]
    if expect == "RTL":
        assert np.allclose(ap.goal_w[0, :2], ap.home_w[0, :2])


def _px4_param_set(link, name, value):
    """PARAM_SET as PX4 wants it: INT32 parameters typed INT32 with the integer's bytes in the float."""
    from bmo3d.mavlink.params import TYPES, to_wire

    ptype = TYPES["px4"][name]
    wire = value if math.isnan(value) else to_wire(value, ptype, True)
    link.send(link.mav.param_set_encode(1, 1, name.encode(), wire, ptype))


def test_geofence_set_over_param_set_makes_a_flying_vehicle_return():
    em = _emulator("px4")
    gcs = Gcs(em)
    ap, link = em.ap, gcs.links[0]
    try:
        gcs.pump(0.1)
        from bmo3d.mavlink.params import from_wire

        for name, value in (("GF_MAX_HOR_DIST", -5.0), ("GF_MAX_HOR_DIST", math.nan), ("GF_ACTION", 9.0)):
            _px4_param_set(link, name, value)
            assert gcs.pump(1.0, until=lambda: gcs.last(0, "PARAM_VALUE"))
            pv = gcs.last(0, "PARAM_VALUE")
            assert pv is not None
            assert from_wire(pv.param_value, pv.param_type, True) == ap.params[0][name] != value or math.isnan(value)
            gcs.got.clear()
        assert ap.fence_limits()[0, 0] == math.inf  # refused: still off
        end = time.monotonic() + 0.3
        while time.monotonic() < end:  # a few setpoints, then offboard, arm
            link.send(_sp_local((0.0, 6.0, -3.0)))
            gcs.pump(0.05)
        gcs.cmd(0, M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
        assert gcs.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
        gcs.cmd(0, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert gcs.ack(0, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED

        def fly(until, seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                link.send(_sp_local((0.0, 6.0, -3.0)))
                if gcs.pump(0.05, until=until):
                    return True
            return False

        assert fly(lambda: em.backend.positions()[0, 0] > 5.0, 8.0)  # 6 m east of home
        for name, value in (("GF_ACTION", 3.0), ("GF_MAX_HOR_DIST", 4.0)):  # RTL beyond 4 m
            _px4_param_set(link, name, value)
        rtl = em.profile.custom_mode(Mode.RTL)
        assert fly(lambda: (hb := gcs.last(0, "HEARTBEAT")) is not None and hb.custom_mode == rtl, 3.0)
        assert ap.params[0]["GF_MAX_HOR_DIST"] == 4.0 and (0, "geofence breached") in ap.events
        assert not ap.setpoint_local(0, _sp_local((0.0, 6.0, -3.0)), time.monotonic())  # beyond: ignored
    finally:
        gcs.close()


def test_vehicle_fence_settings_are_checked():
    cfg = build(MavlinkCfg, {"vehicle_fence": {"GF_MAX_HOR_DIST": 50, "GF_ACTION": 3}}, "mavlink")
    assert cfg.vehicle_fence == {"GF_MAX_HOR_DIST": 50, "GF_ACTION": 3}
    for bad, key in (
        ({"GF_BOGUS": 1}, "GF_BOGUS"),
        ({"GF_MAX_HOR_DIST": -1}, "GF_MAX_HOR_DIST"),
        ({"FENCE_RADIUS": "far"}, "FENCE_RADIUS"),
        ({"GF_ACTION": True}, "GF_ACTION"),
    ):
        with pytest.raises(BmoInputError, match=rf"^mavlink\.vehicle_fence\.{key}: ") as err:
            build(MavlinkCfg, {"vehicle_fence": bad}, "mavlink")
        assert "\n" not in str(err.value)
    with pytest.raises(BmoInputError, match="autopilot parameter GF_MAX_HOR_DIST"):
        _autopilot("ardupilot", params={"GF_MAX_HOR_DIST": 5.0})


# --- 5. PX4 offboard entry (issue 10) -------------------------------------------------------
def _set_offboard(ap, t):
    return ap.command(0, M.MAV_CMD_DO_SET_MODE, (1, 6, 0, 0, 0, 0, 0), t)


def _stream(ap, t0, seconds, hz, ned=(1.0, 0.0, -2.0)):
    t = t0
    while t < t0 + seconds + 1e-9:
        ap.setpoint_local(0, _sp_local(ned), t)
        t += 1.0 / hz
    return t - 1.0 / hz  # time of the last setpoint


def test_px4_takes_offboard_while_the_last_setpoint_is_younger_than_com_of_loss_t():
    ap = _autopilot("px4")
    assert _set_offboard(ap, 0.0) == M.MAV_RESULT_TEMPORARILY_REJECTED  # no setpoint at all
    ap.setpoint_local(0, _sp_local((1.0, 0.0, -2.0)), 10.0)
    assert _set_offboard(ap, 10.0) == M.MAV_RESULT_ACCEPTED and ap.mode[0] == Mode.OFFBOARD  # one is enough

    stale = _autopilot("px4")
    stale.setpoint_local(0, _sp_local((1.0, 0.0, -2.0)), 0.0)
    assert _set_offboard(stale, 1.01) == M.MAV_RESULT_TEMPORARILY_REJECTED  # older than COM_OF_LOSS_T = 1 s
    slow = _autopilot("px4", params={"COM_OF_LOSS_T": 5.0})
    last = _stream(slow, 0.0, 3.0, 0.5)  # one every 2 s: fresh enough under a 5 s COM_OF_LOSS_T
    assert _set_offboard(slow, last + 1.9) == M.MAV_RESULT_ACCEPTED

    fenced = _autopilot("px4", params={"GF_MAX_VER_DIST": 5.0})
    last = _stream(fenced, 0.0, 2.0, 10.0, ned=(0.0, 0.0, -10.0))  # beyond the fence: not valid
    assert _set_offboard(fenced, last) == M.MAV_RESULT_TEMPORARILY_REJECTED


@pytest.mark.parametrize("action,expect", [(0, "HOLD"), (3, "RTL"), (4, "LAND"), (5, "HOLD"), (7, "disarmed")])
def test_px4_offboard_loss_takes_com_obl_rc_act(action, expect):
    ap = _autopilot("px4", params={"COM_OBL_RC_ACT": float(action)})
    ap.setpoint_local(0, _sp_local((0.0, 0.0, -3.0)), 0.0)
    assert _set_offboard(ap, 0.0) == M.MAV_RESULT_ACCEPTED
    ap.armed[0] = True
    ap.update(np.array([[0.0, 0.0, 3.0]]), np.zeros((1, 3)), 0.5)
    assert ap.mode[0] == Mode.OFFBOARD
    ap.update(np.array([[0.0, 0.0, 3.0]]), np.zeros((1, 3)), 1.2)  # no setpoint for COM_OF_LOSS_T
    assert (0, "offboard lost") in ap.events
    assert (not ap.armed[0]) if expect == "disarmed" else Mode(int(ap.mode[0])).name == expect


def test_ardupilot_guided_needs_no_stream():
    ap = _autopilot("ardupilot")
    assert ap.command(0, M.MAV_CMD_DO_SET_MODE, (1, 4, 0, 0, 0, 0, 0), 0.0) == M.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_each_vehicle_has_its_own_parameters(autopilot):
    """A PARAM_SET to system 3 changes system 3 only: its fence and its answers, not the others'."""
    from bmo3d.mavlink.params import TYPES, from_wire, to_wire

    em = _emulator(autopilot, n=4)
    gcs = Gcs(em)
    try:
        bytewise = autopilot == "px4"
        name, value = ("GF_MAX_HOR_DIST", 7.0) if bytewise else ("FENCE_RADIUS", 70.0)
        ptype = TYPES[autopilot][name]
        link = gcs.links[2]  # system 3
        link.send(link.mav.param_set_encode(3, 1, name.encode(), to_wire(value, ptype, bytewise), ptype))
        assert gcs.pump(1.0, until=lambda: gcs.last(2, "PARAM_VALUE") is not None)
        assert [em.ap.params[i][name] for i in range(4)] == [em.ap.params[0][name]] * 2 + [value, em.ap.params[3][name]]
        assert em.ap.params[0][name] != value
        for k in (0, 2):  # each answers its own value, with the firmware's type
            gcs.got.clear()
            gcs.send(k, gcs.links[k].mav.param_request_read_encode(k + 1, 1, name.encode(), -1))
            assert gcs.pump(1.0, until=lambda k=k: gcs.last(k, "PARAM_VALUE") is not None)
            pv = gcs.last(k, "PARAM_VALUE")
            assert pv is not None and pv.param_type == ptype
            assert from_wire(pv.param_value, ptype, bytewise) == em.ap.params[k][name]
        if bytewise:  # PX4's horizontal fence: vehicle 3 only
            limits = em.ap.fence_limits()
            assert limits[2, 0] == 7.0 and np.isinf(limits[[0, 1, 3], 0]).all()
            assert list(em.ap.fence_active()) == [False, False, True, False]
    finally:
        gcs.close()


# --- 6. the mission items a ground station uploads, flown as the firmware flies them ----------
def _fly_auto(ap, seconds, speed=4.0, dt=0.05, t0=0.0, until=None):
    """Point masses that close on the autopilot's goals at up to ``speed`` m/s; returns the path (T, N, 3)."""
    pos, path, t = ap.pos_w.copy(), [], t0
    while t < t0 + seconds:
        goals = ap.update(pos, np.zeros_like(pos), t)
        step = goals - pos
        dist = np.linalg.norm(step, axis=1, keepdims=True)
        pos = pos + step * np.minimum(1.0, speed * dt / np.maximum(dist, 1e-9))
        path.append(pos.copy())
        t += dt
        if until is not None and until():
            break
    return np.array(path)


def _mission_item(ap, seq, command, p=(0, 0, 0, 0), en=None, z=5.0, frame=None):
    from bmo3d.mavlink.missions import Item

    x = y = 0.0
    if en is not None:
        lat, lon, _ = frames.ned_to_geodetic(np.array([[en[1], en[0], 0.0]]), ap.swarm_origin)
        x, y = round(lat[0] * 1e7), round(lon[0] * 1e7)
    if frame is None:
        frame = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT if en is not None else M.MAV_FRAME_MISSION
    p1, p2, p3, p4 = (float(v) for v in p)
    return Item(seq, frame, command, 0, 1, (p1, p2, p3, p4), float(x), float(y), float(z), 0)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_auto_flies_jumps_speeds_delays_sets_home_and_lands(autopilot):
    """DO_JUMP (once back), DO_CHANGE_SPEED (2 m/s), NAV_DELAY (1 s), DO_SET_HOME (here), NAV_LAND at the end."""
    ap = _autopilot(autopilot)
    rules = ap.profile.mission_rules
    items = [
        (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0), (0.0, 0.0)),
        (M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), (10.0, 0.0)),
        (M.MAV_CMD_DO_CHANGE_SPEED, (1, 2.0, -1, 0), None),
        (M.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), (10.0, 10.0)),
        (M.MAV_CMD_DO_JUMP, (1, 1, 0, 0), None),  # back to the first waypoint, once
        (M.MAV_CMD_NAV_DELAY, (1.0, -1, -1, -1), None),
        (M.MAV_CMD_DO_SET_HOME, (1, 0, 0, 0), None),
        (M.MAV_CMD_NAV_LAND, (0, 0, 0, 0), (0.0, 10.0)),
    ]
    home = [_mission_item(ap, 0, M.MAV_CMD_NAV_WAYPOINT, en=(0.0, 0.0), z=0.0)] if ap.profile.mission_home_at_0 else []
    mission = home + [
        _mission_item(ap, len(home) + k, cmd, p, en, z=5.0 if en is not None else 0.0)
        for k, (cmd, p, en) in enumerate(items)
    ]
    mission = [
        m if m.command != M.MAV_CMD_DO_JUMP else m.__class__(**{**m.__dict__, "params": (1 + len(home), 1, 0, 0)})
        for m in mission
    ]
    assert all(rules.check_item(m, 0, True, len(mission)) == M.MAV_MISSION_ACCEPTED for m in mission)
    _upload_list(ap, 0, mission)
    ap.armed[0] = True
    assert ap.command(0, M.MAV_CMD_MISSION_START, (0,) * 7, 0.0) == M.MAV_RESULT_ACCEPTED
    path = _fly_auto(ap, 80.0, until=lambda: not ap.armed[0])
    assert not ap.armed[0] and (0, "landed, disarmed") in ap.events  # NAV_LAND at the end: down and disarmed
    assert path[-1, 0, :2] == pytest.approx((0.0, 10.0), abs=0.5)
    jumps = [e for _, e in ap.events if e.startswith("jump")]
    assert len(jumps) == 1  # once, then past it
    visits = np.sum(np.diff((np.linalg.norm(path[:, 0, :2] - (10.0, 0.0), axis=1) < 1.0).astype(int)) == 1)
    assert visits == 2  # the first waypoint, and again after the jump
    speeds = np.linalg.norm(np.diff(path[:, 0, :2], axis=0), axis=1) / 0.05
    off_wp1 = np.linalg.norm(path[:, 0, :2] - (10.0, 0.0), axis=1)
    k_wp1 = np.argmax(off_wp1 < 1.0)  # the first waypoint: DO_CHANGE_SPEED comes next
    k_speed = k_wp1 + np.argmax(off_wp1[k_wp1:] > 3.0)
    assert np.max(speeds[:k_wp1]) > 3.5  # before it: the vehicle's own 4 m/s
    assert np.max(speeds[k_speed : k_speed + 40]) <= 2.0 + 0.2  # the 4 m/s vehicle holds the mission's 2 m/s
    assert ap.home_w[0, :2] == pytest.approx((10.0, 10.0), abs=1.1)  # DO_SET_HOME here, after the delay
    assert ap.home_geo[0, 0] != ap.origin_geo[0, 0]  # HOME_POSITION moved, GPS_GLOBAL_ORIGIN stays
    assert (0, "home set") in ap.events


def _upload_list(ap, i, items):
    ap.missions._store(i, 0, items)
    ap.lists_changed()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_an_rtl_item_returns_home_and_lands(autopilot):
    ap = _autopilot(autopilot)
    home = [_mission_item(ap, 0, M.MAV_CMD_NAV_WAYPOINT, en=(0.0, 0.0), z=0.0)] if ap.profile.mission_home_at_0 else []
    n = len(home)
    mission = home + [
        _mission_item(ap, n, M.MAV_CMD_NAV_TAKEOFF, en=(0.0, 0.0), z=5.0),
        _mission_item(ap, n + 1, M.MAV_CMD_NAV_WAYPOINT, en=(8.0, 0.0), z=5.0),
        _mission_item(ap, n + 2, M.MAV_CMD_NAV_RETURN_TO_LAUNCH),
    ]
    _upload_list(ap, 0, mission)
    ap.armed[0] = True
    assert ap.command(0, M.MAV_CMD_MISSION_START, (0,) * 7, 0.0) == M.MAV_RESULT_ACCEPTED
    path = _fly_auto(ap, 60.0, until=lambda: not ap.armed[0])
    assert not ap.armed[0] and path[:, 0, 0].max() > 7.0 and path[-1, 0] == pytest.approx((0.0, 0.0, 0.0), abs=0.5)


def test_px4_rejects_a_mission_its_feasibility_check_refuses():
    ap = _autopilot("px4")
    for items, why in (
        ([_mission_item(ap, 0, M.MAV_CMD_CONDITION_DELAY, (3, 0, 0, 0))], "unsupported cmd: 112"),
        ([_mission_item(ap, 0, M.MAV_CMD_NAV_LAND, en=(1.0, 1.0))], "starts with landing"),
        ([_mission_item(ap, 0, M.MAV_CMD_NAV_WAYPOINT, z=5.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)], "too far"),
    ):
        _upload_list(ap, 0, items)
        ap.texts.clear()
        assert ap.command(0, M.MAV_CMD_MISSION_START, (0,) * 7, 0.0) == M.MAV_RESULT_TEMPORARILY_REJECTED
        assert any(why in text for _, _, text in ap.texts), ap.texts
