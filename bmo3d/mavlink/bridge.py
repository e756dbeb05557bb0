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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink import frames, sequence
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.link import Endpoint, Link, setup_signing
from bmo3d.mavlink.profiles import Mode, Profile
from bmo3d.mavlink.remote import (  # noqa: F401  (re-exported: their home was here)
    WAIT_REPORT_S,
    BridgeError,
    ConnectTimeout,
    Vehicle,
    fmt,
    parse_endpoints,
)
from bmo3d.mavlink.tlog import TlogWriter
from bmo3d.mission.world import mission_planner
from bmo3d.safety.layer import BarrierCfg, Fence, barrier_filter, min_pairwise_distance
from bmo3d.sim.kinds import MAVLINK_KINDS, kind_spec
from bmo3d.sim.separation import spread_targets

#: Positions farther than this from the swarm origin (m) are taken for junk, not for a vehicle.
ABSURD_M = 1e6

log = logging.getLogger(__name__)


#: The messages the bridge reads; the rest of a vehicle's telemetry (ATTITUDE at 15 Hz on PX4, VFR_HUD...)
#: is skipped on its header, undecoded, so a hundred vehicles' streams do not eat the setpoint loop.
_READS = frozenset(
    {
        M.MAVLINK_MSG_ID_HEARTBEAT,
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
        M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        M.MAVLINK_MSG_ID_COMMAND_ACK,
    }
)


@dataclass
class BridgeCfg:
    autopilot: str = "px4"
    arm: bool = False
    dry_run: bool = False
    log_dir: str | None = None
    signing_key: bytes | None = None
    seed: int | None = None  # the planner's radio seed (default the mission's)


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
        downwash = bool(getattr(getattr(mission, "physics", None), "downwash", False))
        self.barrier = barrier or carrot_barrier(settings, min_separation, self.kind, downwash)
        self.vehicles: list[Vehicle] = []
        log = Path(options.log_dir) if options.log_dir else None
        for k, ep in enumerate(endpoints):
            tlog = TlogWriter(log / f"vehicle{k + 1}.tlog") if log else None
            link = Link.open(ep, settings.gcs_system_id, M.MAV_COMP_ID_MISSIONPLANNER, tlog=tlog)
            setup_signing(link.mav, options.signing_key, link_id=k)
            link.keep = _READS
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
        self.say: Callable[[str], None] | None = None  # where the bridge tells what it waits for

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
            metric = p[act, :dims] * self.barrier.stretch(dims)  # the ellipsoid's, with downwash
            self.min_distance = min(self.min_distance, min_pairwise_distance(metric))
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
                self._event(v, f"heartbeat from system {src} ({sequence.KIND_OF_TYPE.get(msg.type, msg.type)})")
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
                self._exclude(v, f"reported an impossible position {fmt(ned)}")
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
                self._exclude(v, f"reported a GPS origin {fmt(origin)} that is not near the swarm's")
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

    # --- the sequence (bmo3d.mavlink.sequence) -----------------------------------------
    def connect(self, timeout: float | None = None) -> None:
        """Wait for every vehicle's heartbeat, ask for the streams, wait for position and origin
        (raises :class:`ConnectTimeout` when they do not all answer within ``timeout``)."""
        sequence.connect(self, timeout)

    def hold_here(self) -> None:
        """Fly every vehicle to where it is now (on the ground, before arming: the pre-arm stream)."""
        sequence.hold_here(self)

    def engage(self) -> None:
        """Stream first, then the mode, then arm (only with ``--arm``) and climb where it flies."""
        sequence.engage(self)

    def stop(self, policy: str | None = None) -> dict:
        """Hold, land or return every vehicle still answering (the exit policy); stop streaming."""
        return sequence.stop(self, policy)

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

    def close(self) -> None:
        self.selector.close()
        for v in self.vehicles:
            v.link.close()


def carrot_barrier(settings, min_separation: float, kind: str, downwash: bool = False) -> BarrierCfg:
    """The safety layer's constants for carrots ``carrot_s`` ahead: the safety radius is
    ``min_separation`` plus room for a vehicle's tracking error over one report period; with
    ``downwash`` the kind's ellipsoid (``SafetySpec.vertical_separation``), in the same proportion."""
    spec = kind_spec(kind)
    if spec.safety is None or spec.mavlink_speed is None:
        raise BmoInputError(f"vehicle kind {kind!r}: not a MAVLink vehicle; expected one of {', '.join(MAVLINK_KINDS)}")
    horizon = settings.carrot_s
    v_max = settings.max_speed if settings.max_speed is not None else spec.mavlink_speed
    gamma = min(spec.safety.gamma, 1.0 / horizon)
    radius = min_separation * (1.0 + settings.separation_margin)
    vertical = spec.safety.vertical_separation if downwash else None
    return BarrierCfg(
        radius=radius,
        gamma=gamma,
        dt=horizon,
        v_max=v_max,
        vertical_radius=None if vertical is None else radius * vertical / spec.safety.min_separation,
    )
