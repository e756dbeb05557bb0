"""The bridge's sequence around the flight: connect (heartbeats, streams, origins, the fence), hold, engage
(OFFBOARD/GUIDED, arm, climb) and stop (the exit policy), as functions of a :class:`~bmo3d.mavlink.bridge.Bridge`.

Everything waits inside ``Bridge.pump``, so setpoints and heartbeats never stop while the sequence waits
for an ACK; what it waits for is said every WAIT_REPORT_S through ``Bridge.say`` (the command line: stderr).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.profiles import MAV_TYPES, Mode
from bmo3d.mavlink.remote import WAIT_REPORT_S, BridgeError, ConnectTimeout, fmt, span

if TYPE_CHECKING:
    from bmo3d.mavlink.bridge import Bridge

KIND_OF_TYPE = {v: k for k, v in MAV_TYPES.items()}
#: What the bridge asks every vehicle to stream (SET_MESSAGE_INTERVAL), message id -> Hz.
STREAMS = {
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 2.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
}


def wait_saying(b: Bridge, seconds: float, until, what) -> bool:
    """:meth:`pump` until ``until()`` for up to ``seconds``, telling ``say`` every WAIT_REPORT_S
    what is still awaited (``what(left_s)``, a sentence)."""
    end = time.monotonic() + seconds
    while True:
        left = end - time.monotonic()
        if b.say is not None:
            b.say(what(max(0.0, left)))
        if b.pump(min(WAIT_REPORT_S, max(0.0, left)), until=until):
            return True
        if time.monotonic() >= end:
            return False


def connect(b: Bridge, timeout: float | None = None) -> None:
    """Wait for every vehicle's heartbeat, ask for the streams, wait for position and origin.

    Says what it waits for through ``b.say`` (the command line: stderr) and raises
    :class:`ConnectTimeout` when the vehicles do not all answer within ``timeout``."""
    timeout = b.cfg.connect_timeout_s if timeout is None else timeout

    def waiting(left):
        seen = sum(v.sysid is not None for v in b.vehicles)
        missing = [v.endpoint for v in b.vehicles if v.sysid is None]
        return (
            f"waiting for heartbeats: {seen}/{len(b.vehicles)} vehicles heard, "
            f"listening on {span(missing)} ({left:.0f} s left)"
        )

    if not wait_saying(b, timeout, lambda: all(v.sysid is not None for v in b.vehicles), waiting):
        missing = [v.endpoint for v in b.vehicles if v.sysid is None]
        raise ConnectTimeout(
            f"no heartbeat from {len(missing)} of {len(b.vehicles)} vehicles ({span(missing)}) "
            f"within {timeout:g} s: is the simulator or the vehicle running and sending there?"
        )
    for v in b.vehicles:
        kind = None if v.mav_type is None else KIND_OF_TYPE.get(v.mav_type)
        if kind != b.kind:
            raise BridgeError(f"{v.endpoint}: system {v.sysid} is a {kind or v.mav_type}, the mission flies {b.kind}")
    for msg_id, hz in STREAMS.items():
        b.command_all(b.vehicles, M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz, timeout=1.5)

    # PX4 sends GPS_GLOBAL_ORIGIN when it changes or when asked: ask again until each vehicle answers
    def ready():
        return all(v.local_ned is not None and v.origin is not None for v in b.vehicles if not v.excluded)

    end = time.monotonic() + timeout
    while not ready() and time.monotonic() < end:
        asking = [v for v in b.vehicles if v.origin is None and not v.excluded]
        for v in asking:
            b._send_command(v, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
        b.pump(min(1.0, max(0.0, end - time.monotonic())), until=ready)
    if not ready():
        missing = [str(v.endpoint) for v in b.vehicles if not v.excluded and (v.local_ned is None or v.origin is None)]
        raise ConnectTimeout(f"no LOCAL_POSITION_NED and GPS_GLOBAL_ORIGIN from {', '.join(missing)}")
    if not b.active():
        raise BridgeError(
            "no vehicle left to fly: " + "; ".join(f"vehicle {v.k + 1} {v.excluded}" for v in b.vehicles if v.excluded)
        )
    p = b.positions_w()
    outside = [v for v in b.active() if not b.fence.contains(p[v.k : v.k + 1], vertical=False)[0]]
    if outside:
        v = outside[0]
        raise BridgeError(
            f"vehicle {v.k + 1} ({v.endpoint}) is at {fmt(p[v.k, :2])} m, outside the geofence "
            f"{b.fence.describe()}: move it inside or widen [mavlink.geofence]"
        )


def hold_here(b: Bridge) -> None:
    """Fly every vehicle to where it is now (through the safety layer); on the ground, before arming,
    stream its own position (the pre-arm stream PX4 needs before OFFBOARD)."""
    p = b.positions_w()
    b.goals_w = p.copy()
    b.prearm[:] = False
    if b.flies:
        b.prearm[:] = [not v.armed and (not np.isfinite(p[v.k, 2]) or p[v.k, 2] < b.fence.floor) for v in b.vehicles]
    b._control()
    b.streaming = True


def enter_offboard(b: Bridge, vs) -> None:
    """OFFBOARD (PX4) or GUIDED (ArduPilot), as PX4's documentation asks: after more than 1 s of
    setpoints at more than 2 Hz, and again while the vehicle answers TEMPORARILY_REJECTED."""
    b.pump(1.2)  # > 1 s of setpoints at setpoint_rate_hz >= 10 Hz
    end = time.monotonic() + b.cfg.offboard_timeout_s
    pending, res = list(vs), {}
    while pending:
        res.update(b.set_mode_all(pending, Mode.OFFBOARD))
        pending = [v for v in pending if res[v.k] != M.MAV_RESULT_ACCEPTED]
        final = [v for v in pending if res[v.k] not in (M.MAV_RESULT_TEMPORARILY_REJECTED, None)]
        if final or (pending and time.monotonic() >= end):
            raise BridgeError(
                f"vehicles {[v.k + 1 for v in pending]} refused {b.profile.offboard_name} "
                f"(MAV_RESULT {[res[v.k] for v in pending]})"
            )
        if pending:
            b.pump(0.5)


def engage(b: Bridge) -> None:
    """Stream first, then the mode, then arm (only with ``--arm``) and climb where it flies."""
    if b.opt.dry_run:
        return
    vs = b.active()
    hold_here(b)
    enter_offboard(b, vs)
    if b.opt.arm:
        res = b.command_all(vs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        refused = [v.k for v in vs if res[v.k] != M.MAV_RESULT_ACCEPTED]
        if refused:
            raise BridgeError(f"vehicles {[k + 1 for k in refused]} refused to arm")
    elif not b.pump(b.cfg.takeoff_timeout_s, until=lambda: all(v.armed for v in b.active())):
        raise BridgeError("vehicles not armed: arm them yourself or pass --arm")
    if b.flies:
        climb(b, vs)


def climb(b: Bridge, vs) -> None:
    alt = b.altitude
    if alt is None:
        raise BridgeError("no altitude to climb to: the bridge was made without one")
    if b.profile.takeoff_in_guided:  # ArduCopter climbs on NAV_TAKEOFF, inside GUIDED
        res = b.command_all(
            vs, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, float(alt - 0.0), timeout=3.0
        )
        if any(res[v.k] != M.MAV_RESULT_ACCEPTED for v in vs):
            raise BridgeError("takeoff refused")
    p = b.positions_w()
    goals = np.where(np.isfinite(p), p, b.goals_w)
    goals[:, 2] = alt  # otherwise (PX4) the offboard setpoint above the vehicle is the takeoff
    b.goals_w = goals
    b.prearm[:] = False  # armed: from now on every setpoint goes through the safety layer
    climbed = lambda: all(b.positions_w()[v.k, 2] > alt - 0.5 for v in b.active())  # noqa: E731
    if not b.pump(b.cfg.takeoff_timeout_s, until=climbed):
        raise BridgeError(f"vehicles did not reach {alt} m")
    if not b.profile.takeoff_in_guided:  # PX4 may have left OFFBOARD on the way up
        bad = [v for v in b.active() if b.mode_of(v) != Mode.OFFBOARD]
        if bad:
            b.set_mode_all(bad, Mode.OFFBOARD)


def stop(b: Bridge, policy: str | None = None) -> dict:
    """Hold, land or return every vehicle still answering (the exit policy); stop streaming."""
    policy = policy or b.cfg.on_exit
    b.streaming = False
    if b.opt.dry_run:
        return {}
    mode = {"hold": Mode.HOLD, "land": Mode.LAND, "rtl": Mode.RTL}[policy]
    vs = [v for v in b.vehicles if v.sysid is not None and not v.lost]
    res = b.set_mode_all(vs, mode, timeout=3.0)
    for v in vs:
        b._event(v, f"{policy}: {'acknowledged' if res[v.k] == M.MAV_RESULT_ACCEPTED else res[v.k]}")
    return res
