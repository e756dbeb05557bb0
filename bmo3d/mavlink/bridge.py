"""The bridge: one BMO planner flying vehicles over MAVLink, through the safety layer.

:class:`Bridge` opens one :class:`~bmo3d.mavlink.link.Link` per vehicle, waits for heartbeats,
aligns every vehicle's local NED frame to the swarm's ENU frame through its GPS_GLOBAL_ORIGIN,
then loops: read positions and fitness, run one BMO iteration (:mod:`bmo3d.bmo`, the same
equations as the simulator), filter the targets (:class:`~bmo3d.mavlink.safety.SafetyFilter`) and
stream them as position setpoints at ``setpoint_rate_hz`` per vehicle. Everything waits inside
:meth:`Bridge.pump`, so setpoints and heartbeats never stop while the bridge waits for an ACK.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmo3d import bmo
from bmo3d.errors import BmoInputError
from bmo3d.mavlink import frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.link import Endpoint, Link, setup_signing
from bmo3d.mavlink.profiles import MAV_TYPES, Mode, Profile
from bmo3d.mavlink.safety import SafetyFilter
from bmo3d.mavlink.tlog import TlogWriter

_KIND_OF_TYPE = {v: k for k, v in MAV_TYPES.items()}
_STREAMS = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
            M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 2.0, M.MAVLINK_MSG_ID_HOME_POSITION: 0.5}


class BridgeError(RuntimeError):
    """The vehicles did not do what the bridge needed (no heartbeat, refused a mode, ...)."""


@dataclass
class BridgeOptions:
    autopilot: str = "px4"
    arm: bool = False
    dry_run: bool = False
    log_dir: str | None = None
    signing_key: bytes | None = None


class Vehicle:
    """What the bridge knows of one vehicle (index ``k`` in the swarm)."""

    def __init__(self, k: int, link: Link, endpoint: Endpoint):
        self.k, self.link, self.endpoint = k, link, endpoint
        self.sysid: int | None = None
        self.mav_type: int | None = None
        self.last_hb = -math.inf
        self.custom_mode = 0
        self.armed = False
        self.local_ned = None  # (3,) latest LOCAL_POSITION_NED
        self.origin = None  # (lat, lon, alt) GPS_GLOBAL_ORIGIN
        self.fit = math.nan
        self.fit_time = -math.inf
        self.landed_state = 0
        self.acks: dict[int, int] = {}
        self.lost = False
        self.retired = False  # came back after being lost: told to hold/return, no longer planned
        self.setpoints_sent = 0


class Bridge:
    """Fly BMO on the vehicles at ``endpoints`` for ``mission``.

    Args:
        mission: a :class:`bmo3d.mission.Mission` (BMO parameters, success radius, vehicle type).
        settings: its :class:`~bmo3d.mavlink.settings.MavlinkCfg`; fence: the resolved geofence.
        field: the mission's field (fitness for a dry run, and the sources for the metrics).
    """

    def __init__(self, mission, settings, endpoints: list[Endpoint], options: BridgeOptions, fence, field=None,
                 altitude: float | None = None, max_step: float = 0.2, min_separation: float = 0.2):
        self.mission, self.cfg, self.opt, self.field = mission, settings, options, field
        self.kind = mission.vehicles.type
        self.profile = Profile(options.autopilot, self.kind)
        self.flies = self.profile.flies
        self.altitude = altitude
        self.safety = SafetyFilter(fence, max_step, min_separation, self.flies)
        self.vehicles: list[Vehicle] = []
        log = Path(options.log_dir) if options.log_dir else None
        for k, ep in enumerate(endpoints):
            tlog = TlogWriter(log / f"vehicle{k + 1}.tlog") if log else None
            link = Link.open(ep, settings.gcs_system_id, M.MAV_COMP_ID_MISSIONPLANNER, tlog=tlog)
            setup_signing(link.mav, options.signing_key, link_id=k)
            self.vehicles.append(Vehicle(k, link, ep))
        n = len(self.vehicles)
        import selectors
        self.selector = selectors.DefaultSelector()
        for v in self.vehicles:
            self.selector.register(v.link.sock, selectors.EVENT_READ, v)
        self.offset_w = np.zeros((n, 3))  # (N, 3) each vehicle's local origin in the swarm frame
        self.targets_w = np.full((n, 3), np.nan)  # (N, 3) what is streamed (after safety)
        self.streaming = np.zeros(n, dtype=bool)
        period = 1.0 / settings.setpoint_rate_hz
        self.period = period
        self.next_sp = time.monotonic() + period * np.arange(n) / max(n, 1)  # staggered
        self.next_hb = time.monotonic()
        self.events: list[tuple[float, int, str]] = []
        self.t_start = time.monotonic()

    # --- the wait loop ------------------------------------------------------------------
    def pump(self, seconds: float = 0.0, until=None) -> bool:
        """Serve the links for up to ``seconds`` (or until ``until()`` is true); True if ``until`` was met."""
        end = time.monotonic() + seconds
        while True:
            if until is not None and until():
                return True
            now = time.monotonic()
            if now >= end:
                return until is None
            wait = min(end - now, max(0.0, float(self.next_sp.min()) - now) if self.streaming.any() else 0.02, 0.02)
            for key, _ in self.selector.select(wait):
                v = key.data
                for msg in v.link.receive():
                    self._handle(v, msg)
            self._tick(time.monotonic())

    def _tick(self, now: float) -> None:
        if now >= self.next_hb:
            self.next_hb = now + 1.0
            for v in self.vehicles:
                v.link.send(v.link.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        for v in self.vehicles:
            if v.sysid is not None and not v.lost and now - v.last_hb > self.cfg.lost_after_s:
                v.lost = True
                self._event(v, "lost (no heartbeat)")
        due = np.flatnonzero(self.streaming & (self.next_sp <= now))
        for k in due:
            self.next_sp[k] = max(self.next_sp[k] + self.period, now)
            v = self.vehicles[k]
            if not v.lost and not v.retired:
                self._send_setpoint(v, self.targets_w[k])

    def _send_setpoint(self, v: Vehicle, target_w: np.ndarray) -> None:
        ned = frames.enu_to_ned(target_w - self.offset_w[v.k])
        if not np.isfinite(ned).all() or self.opt.dry_run:
            return  # never NaN on the wire; a dry run sends no setpoints
        ms = int((time.monotonic() - self.t_start) * 1000) & 0xFFFFFFFF
        v.link.send(v.link.mav.set_position_target_local_ned_encode(
            ms, v.sysid, 1, M.MAV_FRAME_LOCAL_NED, frames.POSITION_ONLY,
            float(ned[0]), float(ned[1]), float(ned[2]), 0, 0, 0, 0, 0, 0, 0, 0))
        v.setpoints_sent += 1

    def _handle(self, v: Vehicle, msg) -> None:
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        t = msg.get_type()
        if v.sysid is None:
            if t == "HEARTBEAT" and comp == 1 and msg.autopilot != M.MAV_AUTOPILOT_INVALID:
                v.sysid, v.mav_type = src, msg.type
                self._event(v, f"heartbeat from system {src} ({_KIND_OF_TYPE.get(msg.type, msg.type)})")
            else:
                return
        if src != v.sysid:
            return  # another system on this link
        if t == "HEARTBEAT" and comp == 1:
            v.last_hb = time.monotonic()
            v.custom_mode = msg.custom_mode
            v.armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if v.lost:
                v.lost = False
                if not v.retired:
                    v.retired = True
                    if self.opt.dry_run:  # a dry run commands nothing, not even a returning vehicle
                        self._event(v, f"back after loss: would be told to {self.cfg.on_return} (dry run)")
                    else:
                        self._event(v, f"back after loss: told to {self.cfg.on_return}")
                        self._send_mode(v, Mode.RTL if self.cfg.on_return == "rtl" else Mode.HOLD)
        elif t == "LOCAL_POSITION_NED":
            v.local_ned = np.array([msg.x, msg.y, msg.z])
        elif t == "GPS_GLOBAL_ORIGIN":
            v.origin = (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)
            self.offset_w[v.k] = frames.origin_offset_enu(v.origin, self.cfg.origin)
        elif t == "NAMED_VALUE_FLOAT":
            name = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="ignore")
            if name.rstrip("\x00") == "bmo_fit" and math.isfinite(msg.value):
                v.fit, v.fit_time = float(msg.value), time.monotonic()
        elif t == "EXTENDED_SYS_STATE":
            v.landed_state = msg.landed_state
        elif t == "COMMAND_ACK":
            v.acks[msg.command] = msg.result

    def _event(self, v: Vehicle, what: str) -> None:
        self.events.append((time.monotonic() - self.t_start, v.k, what))

    # --- commands -----------------------------------------------------------------------
    def _send_command(self, v: Vehicle, cmd: int, *p: float) -> None:
        p = list(p) + [0.0] * (7 - len(p))
        v.acks.pop(cmd, None)
        v.link.send(v.link.mav.command_long_encode(v.sysid, 1, cmd, 0, *p))

    def command_all(self, vehicles: list[Vehicle], cmd: int, *p: float, timeout: float = 3.0, tries: int = 3) -> dict:
        """Send ``cmd`` to each vehicle, resending until it is ACKed; returns {k: MAV_RESULT or None}."""
        pending = [v for v in vehicles if v.sysid is not None]
        results = {v.k: None for v in vehicles}
        for _ in range(tries):
            for v in pending:
                self._send_command(v, cmd, *p)
            self.pump(timeout / tries, until=lambda: all(cmd in v.acks for v in pending))
            for v in pending:
                if cmd in v.acks:
                    results[v.k] = v.acks[cmd]
            pending = [v for v in pending if cmd not in v.acks]
            if not pending:
                break
        return results

    def _send_mode(self, v: Vehicle, mode: Mode) -> None:
        if mode == Mode.RTL:
            self._send_command(v, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        elif mode == Mode.LAND and self.flies:
            self._send_command(v, M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        else:
            self._send_command(v, M.MAV_CMD_DO_SET_MODE, *self.profile.set_mode_params(mode))

    def set_mode_all(self, vehicles, mode: Mode, timeout: float = 3.0) -> dict:
        if mode == Mode.RTL:
            return self.command_all(vehicles, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, timeout=timeout)
        if mode == Mode.LAND and self.flies:
            return self.command_all(vehicles, M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan,
                                    timeout=timeout)
        if mode == Mode.LAND:
            mode = Mode.HOLD
        return self.command_all(vehicles, M.MAV_CMD_DO_SET_MODE, *self.profile.set_mode_params(mode), timeout=timeout)

    # --- state --------------------------------------------------------------------------
    def active(self) -> list[Vehicle]:
        return [v for v in self.vehicles if v.sysid is not None and not v.lost and not v.retired]

    def positions_w(self) -> np.ndarray:
        """(N, 3) every vehicle's position in the swarm ENU frame (NaN where unknown)."""
        out = np.full((len(self.vehicles), 3), np.nan)
        for v in self.vehicles:
            if v.local_ned is not None and v.origin is not None:
                out[v.k] = frames.ned_to_enu(v.local_ned) + self.offset_w[v.k]
        return out

    def mode_of(self, v: Vehicle) -> Mode | None:
        return self.profile.decode(v.custom_mode)

    # --- the sequence -------------------------------------------------------------------
    def connect(self, timeout: float | None = None) -> None:
        """Wait for every vehicle's heartbeat, ask for the streams, wait for position and origin."""
        timeout = self.cfg.connect_timeout_s if timeout is None else timeout
        if not self.pump(timeout, until=lambda: all(v.sysid is not None for v in self.vehicles)):
            missing = [str(v.endpoint) for v in self.vehicles if v.sysid is None]
            raise BridgeError(f"no heartbeat from {', '.join(missing)} within {timeout:.0f} s")
        for v in self.vehicles:
            kind = _KIND_OF_TYPE.get(v.mav_type)
            if kind != self.kind:
                raise BridgeError(f"{v.endpoint}: system {v.sysid} is a {kind or v.mav_type}, the mission flies {self.kind}")
        for msg_id, hz in _STREAMS.items():
            self.command_all(self.vehicles, M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz, timeout=1.5)
        self.command_all(self.vehicles, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, timeout=1.5)
        ready = lambda: all(v.local_ned is not None and v.origin is not None for v in self.vehicles)  # noqa: E731
        if not self.pump(timeout, until=ready):
            missing = [str(v.endpoint) for v in self.vehicles if v.local_ned is None or v.origin is None]
            raise BridgeError(f"no LOCAL_POSITION_NED and GPS_GLOBAL_ORIGIN from {', '.join(missing)}")

    def hold_here(self) -> None:
        """Stream each vehicle's current position (at flying height for a flying vehicle in the air)."""
        p = self.positions_w()
        self.targets_w = self.safety(p, p) if not self.flies else p.copy()
        self.streaming[:] = True

    def engage(self) -> None:
        """Stream first, then the mode, then arm (only with ``--arm``) and climb where it flies."""
        if self.opt.dry_run:
            return
        vs = self.active()
        self.hold_here()
        self.pump(0.6)  # PX4 wants a setpoint stream before OFFBOARD
        res = self.set_mode_all(vs, Mode.OFFBOARD)
        refused = [v.k for v in vs if res[v.k] != M.MAV_RESULT_ACCEPTED]
        if refused:
            raise BridgeError(f"vehicles {[k + 1 for k in refused]} refused {'OFFBOARD' if self.opt.autopilot == 'px4' else 'GUIDED'}")
        if self.opt.arm:
            res = self.command_all(vs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            refused = [v.k for v in vs if res[v.k] != M.MAV_RESULT_ACCEPTED]
            if refused:
                raise BridgeError(f"vehicles {[k + 1 for k in refused]} refused to arm")
        elif not self.pump(self.cfg.takeoff_timeout_s, until=lambda: all(v.armed for v in self.active())):
            raise BridgeError("vehicles not armed: arm them yourself or pass --arm")
        if self.flies:
            self._climb(vs)

    def _climb(self, vs) -> None:
        alt = self.altitude
        if self.opt.autopilot == "ardupilot":
            res = self.command_all(vs, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                                   float(alt - 0.0), timeout=3.0)
            if any(res[v.k] != M.MAV_RESULT_ACCEPTED for v in vs):
                raise BridgeError("takeoff refused")
        t = self.positions_w()
        t[:, 2] = alt  # PX4: the offboard setpoint above the vehicle is the takeoff
        self.targets_w = np.where(np.isfinite(t), t, self.targets_w)
        climbed = lambda: all(self.positions_w()[v.k, 2] > alt - 0.5 for v in self.active())  # noqa: E731
        if not self.pump(self.cfg.takeoff_timeout_s, until=climbed):
            raise BridgeError(f"vehicles did not reach {alt} m")
        if self.opt.autopilot == "px4":
            bad = [v for v in self.active() if self.mode_of(v) != Mode.OFFBOARD]
            if bad:
                self.set_mode_all(bad, Mode.OFFBOARD)

    def fitness(self, positions_w: np.ndarray, t: float) -> np.ndarray:
        """(N,) fitness: the vehicles' published ``bmo_fit`` (model for a dry run or when unpublished)."""
        n = len(self.vehicles)
        f = np.array([v.fit for v in self.vehicles])
        if self.opt.dry_run or not np.isfinite(f).all():
            if self.field is not None:
                d = getattr(self.field, "dim", 2)
                model = np.asarray(self.field.value(np.nan_to_num(positions_w[:, :d]), t), dtype=float)
                f = model if self.opt.dry_run else np.where(np.isfinite(f), f, model)
        return np.where(np.isfinite(f), f, -np.inf)[:n]

    def iterate(self, uv: np.ndarray, t: float) -> np.ndarray:
        """One BMO iteration over the active vehicles; updates the streamed targets; returns the new UV."""
        b = self.mission.bmo
        act = np.array([v.k for v in self.active()], dtype=int)
        if len(act) == 0:
            return uv
        p = self.positions_w()
        d = getattr(self.field, "dim", 2) if self.field is not None else 2
        f = self.fitness(p, t)
        uv = uv.copy()
        uv[act] = bmo.update_uv(uv[act], np.where(np.isfinite(f[act]), f[act], 0.0), b.b1, b.b2)
        x = p[act, :d]
        lm = bmo.select_lmates(uv[act], f[act], x)
        new = bmo.move(x, lm, b.step_size)
        t_w = p[act].copy()
        t_w[:, :d] = new
        if self.flies and d == 2:
            t_w[:, 2] = self.altitude
        safe = self.safety(t_w, p[act])
        self.targets_w[act] = np.where(np.isfinite(safe), safe, self.targets_w[act])
        return uv

    def arrived(self, tol: float) -> bool:
        p = self.positions_w()
        act = [v.k for v in self.active()]
        d = np.linalg.norm((p[act] - self.targets_w[act])[:, :2], axis=1)
        return bool(np.all(d[np.isfinite(d)] < tol))

    def stop(self, policy: str | None = None) -> dict:
        """Hold, land or return every vehicle still answering (the exit policy); stop streaming."""
        policy = policy or self.cfg.on_exit
        self.streaming[:] = False
        if self.opt.dry_run:
            return {}
        mode = {"hold": Mode.HOLD, "land": Mode.LAND, "rtl": Mode.RTL}[policy]
        vs = [v for v in self.vehicles if v.sysid is not None and not v.lost]
        res = self.set_mode_all(vs, mode, timeout=3.0)
        for v in vs:
            self._event(v, f"{policy}: {'acknowledged' if res[v.k] == M.MAV_RESULT_ACCEPTED else res[v.k]}")
        return res

    def close(self) -> None:
        self.selector.close()
        for v in self.vehicles:
            v.link.close()


def parse_endpoints(text: str) -> list[Endpoint]:
    items = [s for s in text.split(",") if s.strip()]
    if not items:
        raise BmoInputError("--vehicles: expected ENDPOINT[,ENDPOINT...]")
    return [Endpoint.parse(s) for s in items]
