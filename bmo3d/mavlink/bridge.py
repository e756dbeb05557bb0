"""The bridge: the one BMO planner flying vehicles over MAVLink, through the one safety layer.

:class:`Bridge` opens one :class:`~bmo3d.mavlink.link.Link` per vehicle, waits for heartbeats,
aligns every vehicle's local NED frame to the swarm's ENU frame through its GPS_GLOBAL_ORIGIN,
then loops: read positions and fitness, run one BMO iteration (:class:`bmo3d.algorithm.planner.MissionPlanner`,
the very planner of ``bmo3d run``, radio model included) to get each vehicle's goal, and fly the
vehicles there by *carrots*: at ``setpoint_rate_hz`` the nominal velocity toward each goal goes
through the barrier-certificate filter (:func:`bmo3d.safety.layer.barrier_filter`) and each vehicle is sent
the point ``carrot_s`` ahead along its safe velocity. Straight lines from the vehicles to their
carrots never come closer than the safety radius and never leave the fence, so a PX4 that flies
straight at its setpoint keeps clear. Everything waits inside :meth:`Bridge.pump`, so setpoints and
heartbeats never stop while the bridge waits for an ACK.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink import frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.link import Endpoint, Link, setup_signing
from bmo3d.mavlink.profiles import MAV_TYPES, Mode, Profile
from bmo3d.mavlink.tlog import TlogWriter
from bmo3d.mission.world import mission_planner
from bmo3d.safety.layer import BarrierCfg, Fence, barrier_filter, min_pairwise_distance
from bmo3d.sim.kinds import MAVLINK_KINDS, kind_spec
from bmo3d.sim.separation import spread_targets

#: Positions farther than this from the swarm origin (m) are taken for junk, not for a vehicle.
ABSURD_M = 1e6

_KIND_OF_TYPE = {v: k for k, v in MAV_TYPES.items()}
_STREAMS = {
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 2.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
}

log = logging.getLogger(__name__)


class BridgeError(RuntimeError):
    """The vehicles did not do what the bridge needed (no heartbeat, refused a mode, ...)."""


@dataclass
class BridgeCfg:
    autopilot: str = "px4"
    arm: bool = False
    dry_run: bool = False
    log_dir: str | None = None
    signing_key: bytes | None = None
    seed: int | None = None  # the planner's radio seed (default the mission's)


class Vehicle:
    """What the bridge knows of one vehicle (index ``k`` in the swarm)."""

    def __init__(self, k: int, link: Link, endpoint: Endpoint):
        self.k, self.link, self.endpoint = k, link, endpoint
        self.sysid: int | None = None
        self.mav_type: int | None = None
        self.last_hb = -math.inf
        self.custom_mode = 0
        self.armed = False
        self.local_ned: np.ndarray | None = None  # (3,) latest LOCAL_POSITION_NED
        self.origin: tuple[float, float, float] | None = None  # (lat, lon, alt) GPS_GLOBAL_ORIGIN
        self.fit = math.nan
        self.fit_time = -math.inf
        self.landed_state = 0
        self.acks: dict[int, int] = {}
        self.lost = False
        self.retired = False  # came back after being lost: told to hold/return, no longer planned
        self.excluded: str | None = None  # why the bridge stopped planning for it (junk position, ...)
        self.setpoints_sent = 0
        self.setpoints_outside = 0  # setpoints sent outside the fence (only the documented pre-arm ones)

    @property
    def system(self) -> int:
        """Its MAVLink system id (known once its first heartbeat came)."""
        if self.sysid is None:
            raise BridgeError(f"{self.endpoint}: no heartbeat yet")
        return self.sysid


class Bridge:
    """Fly BMO on the vehicles at ``endpoints`` for ``mission``.

    Args:
        mission: a :class:`bmo3d.mission.schema.Mission` (BMO parameters, success radius, vehicle type).
        settings: its :class:`~bmo3d.mission.mavlink_cfg.MavlinkCfg`; fence: the resolved geofence.
        field: the mission's field (fitness for a dry run, and the sources for the metrics).
    """

    def __init__(
        self,
        mission,
        settings,
        endpoints: list[Endpoint],
        options: BridgeCfg,
        fence: Fence,
        field=None,
        altitude: float | None = None,
        barrier: BarrierCfg | None = None,
        min_separation: float = 1.5,
    ):
        self.mission, self.cfg, self.opt, self.field = mission, settings, options, field
        self.kind = mission.vehicles.type
        self.profile = Profile(options.autopilot, self.kind)
        self.flies = self.profile.flies
        self.altitude = altitude
        self.fence = fence
        self.min_separation = float(min_separation)  # what the vehicles must keep (centre distance, m)
        self.barrier = barrier or carrot_barrier(settings, min_separation, self.kind)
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
        from bmo3d.mission.world import run_streams

        seed = mission.seed if options.seed is None else int(options.seed)
        self.planner = mission_planner(mission, run_streams(seed).radio, n)
        self.offset_w = np.zeros((n, 3))  # (N, 3) each vehicle's local origin in the swarm frame
        self.goals_w = np.full((n, 3), np.nan)  # (N, 3) where each vehicle is being flown
        self.targets_w = np.full((n, 3), np.nan)  # (N, 3) the carrots streamed (after safety)
        self.prearm = np.zeros(n, dtype=bool)  # streaming the vehicle's own position on the ground
        self.streaming = False
        self.period = 1.0 / settings.setpoint_rate_hz
        self.next_sp = time.monotonic()
        self.next_hb = time.monotonic()
        self.events: list[tuple[float, int, str]] = []
        self.t_start = time.monotonic()
        self.min_distance = math.inf  # smallest centre distance between two flying vehicles reported (m)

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
            wait = min(end - now, max(0.0, self.next_sp - now) if self.streaming else 0.02, 0.02)
            for key, _ in self.selector.select(wait):
                v = key.data
                for msg in v.link.receive():
                    self._handle(v, msg)
            self._tick(time.monotonic())

    def _tick(self, now: float) -> None:
        if now >= self.next_hb:
            self.next_hb = now + 1.0
            for v in self.vehicles:
                v.link.send(
                    v.link.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
                )
        for v in self.vehicles:
            if v.sysid is not None and not v.lost and now - v.last_hb > self.cfg.lost_after_s:
                v.lost = True
                self._event(v, "lost (no heartbeat)")
        if self.streaming and now >= self.next_sp:
            self.next_sp = max(self.next_sp + self.period, now)
            self._control()
            for v in self.active():
                self._send_setpoint(v, self.targets_w[v.k])

    def _control(self) -> None:
        """One control period: safe velocities toward the goals, and the carrots along them."""
        p = self.positions_w()
        act = np.zeros(len(self.vehicles), dtype=bool)
        act[[v.k for v in self.active()]] = True
        act &= np.isfinite(p).all(axis=1)
        if not act.any():
            return
        dims = 3 if self.flies else 2
        if act.sum() >= 2:
            self.min_distance = min(self.min_distance, min_pairwise_distance(p[act, :dims]))
        goal = np.where(np.isfinite(self.goals_w), self.goals_w, p)
        horizon = self.barrier.dt
        v_nom = (goal - p)[:, :dims] / horizon
        speed = np.linalg.norm(v_nom, axis=1, keepdims=True)
        v_nom *= np.minimum(1.0, self.barrier.v_max / np.maximum(speed, 1e-12))
        idx = np.flatnonzero(act)
        out = barrier_filter(
            p[idx, :dims], np.nan_to_num(v_nom[idx]), self.barrier, self.fence, active=~self.prearm[idx]
        )
        carrot = p[idx].copy()
        carrot[:, :dims] += out.u * horizon
        carrot[:, :dims] = np.where(
            self.fence.contains(carrot, vertical=self.flies)[:, None],
            carrot[:, :dims],
            self.fence.clamp(carrot, vertical=self.flies)[:, :dims],
        )
        # the one documented exception: before arming, a vehicle on the ground streams where it stands
        carrot[self.prearm[idx]] = p[idx][self.prearm[idx]]
        self.targets_w[idx] = carrot

    def _send_setpoint(self, v: Vehicle, target_w: np.ndarray) -> None:
        ned = frames.enu_to_ned(target_w - self.offset_w[v.k])
        if not np.isfinite(ned).all() or self.opt.dry_run:
            return  # never NaN on the wire; a dry run sends no setpoints
        if not self.fence.contains(target_w[None, :], tol=1e-6, vertical=self.flies)[0]:
            v.setpoints_outside += 1
        ms = int((time.monotonic() - self.t_start) * 1000) & 0xFFFFFFFF
        v.link.send(
            v.link.mav.set_position_target_local_ned_encode(
                ms,
                v.system,
                1,
                M.MAV_FRAME_LOCAL_NED,
                frames.POSITION_ONLY,
                float(ned[0]),
                float(ned[1]),
                float(ned[2]),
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
            ned = np.array([msg.x, msg.y, msg.z], dtype=float)
            if not (np.isfinite(ned).all() and np.abs(ned).max() < ABSURD_M):
                self._exclude(v, f"reported an impossible position {_fmt(ned)}")
            else:
                v.local_ned = ned
        elif t == "GPS_GLOBAL_ORIGIN":
            origin = (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)
            offset = (
                frames.origin_offset_enu(origin, self.cfg.origin)
                if abs(origin[0]) <= 90 and abs(origin[1]) <= 180 and abs(origin[2]) < 1e5
                else np.full(3, np.inf)
            )
            if not (np.isfinite(offset).all() and np.abs(offset).max() < ABSURD_M):
                self._exclude(v, f"reported a GPS origin {_fmt(origin)} that is not near the swarm's")
            else:
                v.origin = origin
                self.offset_w[v.k] = offset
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
        log.info("vehicle %d: %s", v.k + 1, what)

    def _exclude(self, v: Vehicle, why: str) -> None:
        """Stop planning for ``v`` (it keeps its heartbeats, it is told nothing more)."""
        if v.excluded is None:
            v.excluded = why
            self._event(v, f"excluded: {why}")

    # --- commands -----------------------------------------------------------------------
    def _send_command(self, v: Vehicle, cmd: int, *p: float) -> None:
        params = [*p, *[0.0] * (7 - len(p))]
        v.acks.pop(cmd, None)
        v.link.send(v.link.mav.command_long_encode(v.system, 1, cmd, 0, *params))

    def command_all(self, vehicles: list[Vehicle], cmd: int, *p: float, timeout: float = 3.0, tries: int = 3) -> dict:
        """Send ``cmd`` to each vehicle, resending until it is ACKed; returns {k: MAV_RESULT or None}."""
        pending = [v for v in vehicles if v.sysid is not None]
        results: dict[int, int | None] = {v.k: None for v in vehicles}
        for _ in range(tries):
            for v in pending:
                self._send_command(v, cmd, *p)
            self.pump(timeout / tries, until=lambda pending=pending: all(cmd in v.acks for v in pending))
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
            return self.command_all(
                vehicles, M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, timeout=timeout
            )
        if mode == Mode.LAND:
            mode = Mode.HOLD
        return self.command_all(vehicles, M.MAV_CMD_DO_SET_MODE, *self.profile.set_mode_params(mode), timeout=timeout)

    # --- state --------------------------------------------------------------------------
    def active(self) -> list[Vehicle]:
        return [v for v in self.vehicles if v.sysid is not None and not v.lost and not v.retired and not v.excluded]

    def positions_w(self) -> np.ndarray:
        """(N, 3) every vehicle's position in the swarm ENU frame (NaN where unknown)."""
        out = np.full((len(self.vehicles), 3), np.nan)
        for v in self.vehicles:
            if v.local_ned is not None and v.origin is not None and not v.excluded:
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
            kind = None if v.mav_type is None else _KIND_OF_TYPE.get(v.mav_type)
            if kind != self.kind:
                raise BridgeError(
                    f"{v.endpoint}: system {v.sysid} is a {kind or v.mav_type}, the mission flies {self.kind}"
                )
        for msg_id, hz in _STREAMS.items():
            self.command_all(self.vehicles, M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz, timeout=1.5)

        # PX4 sends GPS_GLOBAL_ORIGIN when it changes or when asked: ask again until each vehicle answers
        def ready():
            return all(v.local_ned is not None and v.origin is not None for v in self.vehicles if not v.excluded)

        end = time.monotonic() + timeout
        while not ready() and time.monotonic() < end:
            asking = [v for v in self.vehicles if v.origin is None and not v.excluded]
            for v in asking:
                self._send_command(v, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
            self.pump(min(1.0, max(0.0, end - time.monotonic())), until=ready)
        if not ready():
            missing = [
                str(v.endpoint) for v in self.vehicles if not v.excluded and (v.local_ned is None or v.origin is None)
            ]
            raise BridgeError(f"no LOCAL_POSITION_NED and GPS_GLOBAL_ORIGIN from {', '.join(missing)}")
        if not self.active():
            raise BridgeError(
                "no vehicle left to fly: "
                + "; ".join(f"vehicle {v.k + 1} {v.excluded}" for v in self.vehicles if v.excluded)
            )
        p = self.positions_w()
        outside = [v for v in self.active() if not self.fence.contains(p[v.k : v.k + 1], vertical=False)[0]]
        if outside:
            v = outside[0]
            raise BridgeError(
                f"vehicle {v.k + 1} ({v.endpoint}) is at {_fmt(p[v.k, :2])} m, outside the geofence "
                f"{self.fence.describe()}: move it inside or widen [mavlink.geofence]"
            )

    def hold_here(self) -> None:
        """Fly every vehicle to where it is now (through the safety layer); on the ground, before arming,
        stream its own position (the pre-arm stream PX4 needs before OFFBOARD)."""
        p = self.positions_w()
        self.goals_w = p.copy()
        self.prearm[:] = False
        if self.flies:
            self.prearm[:] = [
                not v.armed and (not np.isfinite(p[v.k, 2]) or p[v.k, 2] < self.fence.floor) for v in self.vehicles
            ]
        self._control()
        self.streaming = True

    def _enter_offboard(self, vs) -> None:
        """OFFBOARD (PX4) or GUIDED (ArduPilot), as PX4's documentation asks: after more than 1 s of
        setpoints at more than 2 Hz, and again while the vehicle answers TEMPORARILY_REJECTED."""
        self.pump(1.2)  # > 1 s of setpoints at setpoint_rate_hz >= 10 Hz
        end = time.monotonic() + self.cfg.offboard_timeout_s
        pending, res = list(vs), {}
        while pending:
            res.update(self.set_mode_all(pending, Mode.OFFBOARD))
            pending = [v for v in pending if res[v.k] != M.MAV_RESULT_ACCEPTED]
            final = [v for v in pending if res[v.k] not in (M.MAV_RESULT_TEMPORARILY_REJECTED, None)]
            if final or (pending and time.monotonic() >= end):
                raise BridgeError(
                    f"vehicles {[v.k + 1 for v in pending]} refused {self.profile.offboard_name} "
                    f"(MAV_RESULT {[res[v.k] for v in pending]})"
                )
            if pending:
                self.pump(0.5)

    def engage(self) -> None:
        """Stream first, then the mode, then arm (only with ``--arm``) and climb where it flies."""
        if self.opt.dry_run:
            return
        vs = self.active()
        self.hold_here()
        self._enter_offboard(vs)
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
        if alt is None:
            raise BridgeError("no altitude to climb to: the bridge was made without one")
        if self.profile.takeoff_in_guided:  # ArduCopter climbs on NAV_TAKEOFF, inside GUIDED
            res = self.command_all(
                vs, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, float(alt - 0.0), timeout=3.0
            )
            if any(res[v.k] != M.MAV_RESULT_ACCEPTED for v in vs):
                raise BridgeError("takeoff refused")
        p = self.positions_w()
        goals = np.where(np.isfinite(p), p, self.goals_w)
        goals[:, 2] = alt  # otherwise (PX4) the offboard setpoint above the vehicle is the takeoff
        self.goals_w = goals
        self.prearm[:] = False  # armed: from now on every setpoint goes through the safety layer
        climbed = lambda: all(self.positions_w()[v.k, 2] > alt - 0.5 for v in self.active())  # noqa: E731
        if not self.pump(self.cfg.takeoff_timeout_s, until=climbed):
            raise BridgeError(f"vehicles did not reach {alt} m")
        if not self.profile.takeoff_in_guided:  # PX4 may have left OFFBOARD on the way up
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

    def plan(self, positions_w: np.ndarray, fitness: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """One iteration of the mission's planner -> (N, 3) goals, spread to the safety radius.

        The same :class:`~bmo3d.algorithm.planner.MissionPlanner` as ``bmo3d run``: fed the same positions and
        readings, it gives the same goals (radio range, message loss and adaptive steps included).
        """
        x = np.where(np.isfinite(positions_w), positions_w, 0.0)
        f = np.where(np.isfinite(fitness), fitness, 0.0)
        plan = self.planner.plan(x, f, alive, x)
        return self.planner.goals(x, plan, self.altitude if self.flies else None)

    def iterate(self, t: float) -> None:
        """One BMO iteration over the active vehicles: their new goals (streamed as safe carrots)."""
        act = np.zeros(len(self.vehicles), dtype=bool)
        act[[v.k for v in self.active()]] = True
        p = self.positions_w()
        act &= np.isfinite(p).all(axis=1)
        if not act.any():
            return
        goals = self.plan(p, self.fitness(p, t), act)
        planar = not self.flies or self.planner.dim == 2
        goals[act] = spread_targets(goals[act], p[act], self.barrier.radius * 1.1, planar)
        self.goals_w[act] = goals[act]

    def arrived(self, tol: float) -> bool:
        """Whether every active vehicle is within ``tol`` (horizontally) of its goal."""
        p = self.positions_w()
        act = [v.k for v in self.active()]
        d = np.linalg.norm((p[act] - self.goals_w[act])[:, :2], axis=1)
        return bool(np.all(d[np.isfinite(d)] < tol))

    def stop(self, policy: str | None = None) -> dict:
        """Hold, land or return every vehicle still answering (the exit policy); stop streaming."""
        policy = policy or self.cfg.on_exit
        self.streaming = False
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


def carrot_barrier(settings, min_separation: float, kind: str) -> BarrierCfg:
    """The safety layer's constants for carrots ``carrot_s`` ahead: the safety radius is
    ``min_separation`` plus room for a vehicle's tracking error over one report period."""
    spec = kind_spec(kind)
    if spec.safety is None or spec.mavlink_speed is None:
        raise BmoInputError(f"vehicle kind {kind!r}: not a MAVLink vehicle; expected one of {', '.join(MAVLINK_KINDS)}")
    horizon = settings.carrot_s
    v_max = settings.max_speed if settings.max_speed is not None else spec.mavlink_speed
    gamma = min(spec.safety.gamma, 1.0 / horizon)
    return BarrierCfg(radius=min_separation * (1.0 + settings.separation_margin), gamma=gamma, dt=horizon, v_max=v_max)


def _fmt(values) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in values) + ")"


def parse_endpoints(text: str) -> list[Endpoint]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise BmoInputError("--vehicles: expected ENDPOINT[,ENDPOINT...]")
    endpoints = [Endpoint.parse(s) for s in items]
    seen = {}
    for text_, ep in zip(items, endpoints, strict=True):
        if str(ep) in seen:
            raise BmoInputError(f"--vehicles: {text_} is given twice (as {seen[str(ep)]}); one endpoint per vehicle")
        seen[str(ep)] = text_
    return endpoints
