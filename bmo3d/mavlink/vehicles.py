"""The autopilot logic of a simulated swarm: its state, modes, geofence and setpoints, as arrays.

:class:`SwarmAutopilot` holds one row per vehicle (armed, mode, goal, last setpoint time...) and
answers the way PX4 or ArduPilot would where it matters to an off-board planner; the commands are
:mod:`bmo3d.mavlink.commands`, AUTO is :mod:`bmo3d.mavlink.auto_flight`, each vehicle's parameters
:mod:`bmo3d.mavlink.param_store`. It knows
nothing of sockets: :mod:`bmo3d.mavlink.emulator` feeds it decoded messages and reads its goals.
All positions here are world ENU metres; NED appears only in the message handlers' conversions.
"""

from __future__ import annotations

import math

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink import auto_flight, commands, frames
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.auto import FenceShapes, rally_points_w
from bmo3d.mavlink.battery import Batteries
from bmo3d.mavlink.command_params import BadParam, CommandParams  # noqa: F401  (re-exported)
from bmo3d.mavlink.missions import FENCE, MISSION, RALLY, Missions
from bmo3d.mavlink.param_store import ParamStore
from bmo3d.mavlink.profiles import Mode, Profile
from bmo3d.mission.autopilot_params import (  # noqa: F401  (re-exported)
    FENCE_PARAMS,
    PARAMS,
    check_fence_params,
    default_params,
    param_owner,
    param_problem,
)

R = mavlink  # MAV_RESULT_* and MAV_CMD_* live on the dialect module
IN_AIR_M = 0.25  # a quadrotor higher than this above its start is flying
REACHED_M = 0.3


class SwarmAutopilot:
    """Autopilot state of N vehicles of one kind under one autopilot."""

    def __init__(self, profile: Profile, start_w: np.ndarray, origin, params: dict | None = None):
        self.profile = profile
        self.n = len(start_w)
        self.origin_w = np.array(start_w, dtype=float)  # (N, 3) ENU: each vehicle's local frame origin, fixed
        self.home_w = self.origin_w.copy()  # (N, 3) ENU: home (RTL, fence, relative altitudes); DO_SET_HOME moves it
        self.ground_z = self.home_w[:, 2].copy()  # (N,)
        self.swarm_origin = tuple(float(v) for v in origin)  # geodetic of world (0, 0, 0)
        lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(self.home_w), self.swarm_origin)
        self.origin_geo = np.stack([lat, lon, alt], axis=1)  # (N, 3) lat deg, lon deg, alt m AMSL (GPS_GLOBAL_ORIGIN)
        self.home_geo = self.origin_geo.copy()  # (N, 3) home's (HOME_POSITION)
        for name, value in (params or {}).items():
            problem = param_problem(profile.autopilot, name, value)
            if problem:
                raise BmoInputError(f"autopilot parameter {name}: {problem}")
        initial = dict(default_params(profile.autopilot), **{k: float(v) for k, v in (params or {}).items()})
        self.params = ParamStore(self.n, initial)  # each vehicle's own: ``params[i][name]``
        self._limits = np.zeros((self.n, 3))  # (N, 3) each vehicle's fence limits, derived from its parameters
        self._upload_on = np.zeros(self.n, dtype=bool)  # (N,) whether it enforces an uploaded fence
        self.armed = np.zeros(self.n, dtype=bool)
        self.mode = np.full(self.n, int(profile.boot_mode))
        self.goal_w = self.home_w.copy()  # (N, 3) where each vehicle is trying to be
        self.last_sp = np.full(self.n, -math.inf)  # (N,) wall time of the last valid setpoint
        self.breached = np.zeros(self.n, dtype=bool)  # (N,) outside the vehicle's own geofence
        self.sp_w = np.full((self.n, 3), np.nan)  # (N, 3) the last setpoint, ENU
        self.rtl_descending = np.zeros(self.n, dtype=bool)
        self.pos_w = self.home_w.copy()  # latest state, refreshed by update()
        self.events: list[tuple[int, str]] = []  # (vehicle, what) for tests and logs
        self.texts: list[tuple[int, int, str]] = []  # (vehicle, MAV_SEVERITY, text): STATUSTEXT to send
        self.missions = Missions(self.n, dict(profile.mission_limits), profile.mission_home_at_0, profile.mission_rules)
        self.fences: list[FenceShapes | None] = [None] * self.n  # each vehicle's uploaded fence
        self.rally: list[np.ndarray] = [np.zeros((0, 2))] * self.n  # (K, 2) each vehicle's rally points
        self.reached: list[tuple[int, int]] = []  # (vehicle, seq): MISSION_ITEM_REACHED to send
        self.item_since = np.full(self.n, math.inf)  # (N,) when the current AUTO item's point was reached
        self.battery = Batteries(self.n)
        self.auto_target_w = self.home_w.copy()  # (N, 3) the current AUTO item's point
        self.auto_speed = np.full(self.n, math.nan)  # (N,) m/s set by DO_CHANGE_SPEED (NaN: the vehicle's own)
        self.jumps: dict[tuple[int, int], int] = {}  # (vehicle, DO_JUMP item) -> jumps done
        self._last_update = -math.inf

    # --- geometry helpers -------------------------------------------------------------
    def local_ned(self, i, p_w):
        return frames.enu_to_ned(np.asarray(p_w) - self.origin_w[i])

    def world_from_ned(self, i, p_ned):
        return frames.ned_to_enu(np.asarray(p_ned, dtype=float)) + self.origin_w[i]

    def in_air(self) -> np.ndarray:
        if not self.profile.flies:
            return np.zeros(self.n, dtype=bool)
        return self.pos_w[:, 2] - self.ground_z > IN_AIR_M

    def _derived(self) -> None:
        """Refresh what each vehicle's parameters decide (fence limits, uploaded fence on) for changed rows."""
        for i in self.params.dirty:
            q = self.params[i]
            self._limits[i] = self.profile.fence_limits(q)
            self._upload_on[i] = self.profile.uploaded_fence_on(q)
        self.params.dirty.clear()

    def fence_limits(self) -> np.ndarray:
        """(N, 3) each vehicle's own geofence around home: max horizontal m, max height m, min height m; inf = none."""
        self._derived()
        return self._limits

    def inside_fence(self, p_w, i: int | None = None):
        """Whether points lie inside the vehicles' own geofence: ``p_w`` (N, 3) for all, or (3,) for vehicle ``i``.

        The parameters' fence around home, and an uploaded fence (mission type 1) where the vehicle
        enforces it (``Profile.uploaded_fence_on``)."""
        if i is not None and np.shape(p_w) == (3,):
            return np.asarray(self._inside_one(i, *(float(v) for v in p_w)))
        limits = self.fence_limits() if i is None else self.fence_limits()[i]
        hor, top, bottom = limits[..., 0], limits[..., 1], limits[..., 2]
        p = np.asarray(p_w, dtype=float)
        d = p - (self.home_w if i is None else self.home_w[i])
        ok = np.linalg.norm(d[..., :2], axis=-1) <= hor
        if self.profile.flies:
            ok &= (d[..., 2] <= top) & (d[..., 2] >= bottom)
        if i is not None:
            f = self.fences[i]
            return ok & f.contains(p[:2]) if f and self._upload_on[i] else ok
        if self._upload_on.any():
            ok = np.array(ok, copy=True)
            for k, f in enumerate(self.fences):
                if f is not None and self._upload_on[k]:  # only vehicles with an uploaded fence they enforce
                    ok[k] &= bool(f.contains(p[k, :2]))
        return ok

    def _inside_one(self, i: int, x: float, y: float, z: float) -> bool:
        """Whether one point lies inside vehicle ``i``'s geofence (scalar work: it runs per setpoint)."""
        hor, top, bottom = self.fence_limits()[i].tolist()
        hx, hy, hz = self.home_w[i].tolist()
        ok = math.hypot(x - hx, y - hy) <= hor
        if self.profile.flies:
            ok = ok and bottom <= z - hz <= top
        f = self.fences[i]
        if ok and f is not None and self._upload_on[i]:
            ok = bool(f.contains(np.array((x, y))))
        return bool(ok)

    def fence_active(self) -> np.ndarray:
        """(N,) whether each vehicle has a geofence to keep (its parameters' or an enforced upload)."""
        on = np.asarray(np.isfinite(self.fence_limits()).any(axis=1))
        if self._upload_on.any():
            on |= self._upload_on & np.array([f is not None for f in self.fences])
        return on

    def lists_changed(self) -> None:
        """Rebuild the fence and rally geometry of the lists stored since the last call."""
        for i, mtype in self.missions.changed:
            items = self.missions.stores[i][mtype]
            if mtype == FENCE:
                shapes = FenceShapes(items, self.swarm_origin, self.profile.fence_inclusion_any)
                self.fences[i] = shapes if shapes else None
            elif mtype == RALLY:
                self.rally[i] = rally_points_w(items, self.swarm_origin)
            elif mtype == MISSION:
                commands.new_mission(self, i)
                if self.mode[i] == Mode.AUTO and not self.missions.has_mission(i):
                    self._set_mode(i, Mode.HOLD)
        self.missions.changed.clear()

    def offboard_ready(self, i: int, now: float) -> bool:
        """PX4's OffboardChecks: the last valid setpoint is younger than COM_OF_LOSS_T (one is enough)."""
        loss = self.profile.offboard_loss_param
        return loss is not None and now - self.last_sp[i] <= self.params[i][loss]

    def landed_state(self) -> np.ndarray:
        """MAV_LANDED_STATE per vehicle."""
        s = np.where(self.in_air(), mavlink.MAV_LANDED_STATE_IN_AIR, mavlink.MAV_LANDED_STATE_ON_GROUND)
        if self.profile.flies:
            s = np.where(self.armed & (self.mode == Mode.TAKEOFF), mavlink.MAV_LANDED_STATE_TAKEOFF, s)
            landing = (self.mode == Mode.LAND) | self.rtl_descending
            s = np.where(self.in_air() & landing, mavlink.MAV_LANDED_STATE_LANDING, s)
        return s

    def _set_mode(self, i: int, mode: Mode) -> None:
        self.mode[i] = int(mode)
        self.rtl_descending[i] = False
        p = self.pos_w[i]
        if mode in (Mode.HOLD, Mode.MANUAL):
            self.goal_w[i] = p
        elif mode == Mode.OFFBOARD:
            ok = self.profile.offboard_needs_stream and np.isfinite(self.sp_w[i]).all()
            self.goal_w[i] = self.sp_w[i] if ok else p
        elif mode == Mode.LAND:
            self.goal_w[i] = (p[0], p[1], self.ground_z[i] - 0.05)
        elif mode == Mode.RTL:
            z = max(p[2], self.ground_z[i] + self.rtl_alt(i)) if self.profile.flies else self.ground_z[i]
            spots = np.vstack([self.home_w[i, :2], self.rally[i]])  # home or the nearest rally point
            x, y = spots[np.argmin(np.linalg.norm(spots - p[:2], axis=1))]
            self.goal_w[i] = (x, y, z)
        elif mode == Mode.AUTO:
            auto_flight.goal(self, i)
        self.events.append((i, f"mode {mode.name}"))

    def rtl_alt(self, i: int) -> float:
        """Vehicle ``i``'s RTL height above home (m)."""
        return self.profile.rtl_alt(self.params[i])

    def _takeoff(self, i: int, height: float) -> None:
        p = self.pos_w[i]
        self.mode[i] = int(Mode.TAKEOFF)
        self.goal_w[i] = (p[0], p[1], self.ground_z[i] + max(1.0, height))
        self.events.append((i, f"takeoff {height:.1f}"))

    # --- commands (bmo3d.mavlink.commands) ---------------------------------------------
    def command(self, i: int, cmd: int, p, now: float) -> int:
        """Handle one COMMAND_LONG/COMMAND_INT (params p1..p7) for vehicle i; returns MAV_RESULT.

        A parameter the command needs that is NaN, inf, out of range or not an integer is DENIED,
        as PX4 and ArduPilot answer; parameters a command does not use are never read.
        """
        return commands.command(self, i, cmd, p, now)

    def guided_item(self, i: int, item) -> int:
        """ArduPilot's GUIDED target as a MISSION_ITEM(_INT) with current = 2 (MAVProxy's ``guided``)."""
        return commands.guided_item(self, i, item)

    # --- setpoints ----------------------------------------------------------------------
    def setpoint_local(self, i: int, msg, now: float) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED: True when accepted as a position setpoint."""
        if not frames.mask_uses_position(msg.type_mask):
            return False
        north, east, down = float(msg.x), float(msg.y), float(msg.z)
        if not (math.isfinite(north) and math.isfinite(east) and math.isfinite(down)):
            return False
        if msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED:
            ox, oy, oz = self.origin_w[i].tolist()
        elif msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_OFFSET_NED and self.profile.accepts_offset_ned:
            ox, oy, oz = self.pos_w[i].tolist()
        else:
            return False
        return self._accept_setpoint(i, (ox + east, oy + north, oz - down), now)  # NED to ENU, one vehicle

    def setpoint_global(self, i: int, msg, now: float) -> bool:
        """SET_POSITION_TARGET_GLOBAL_INT (AMSL, relative or terrain altitude)."""
        if not frames.mask_uses_position(msg.type_mask):
            return False
        lat, lon, alt = msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt)
        if not all(math.isfinite(v) for v in (lat, lon, alt)) or abs(lat) > 90 or abs(lon) > 180:
            return False
        frame = msg.coordinate_frame
        if frame in (
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        ):
            alt = alt + self.home_geo[i, 2]
        elif frame not in (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL):
            return False
        # about the swarm origin, as the emulator reports positions: a lat/lon sent back lands where it was read
        ned = frames.geodetic_to_ned(lat, lon, alt, self.swarm_origin)
        x, y, z = (float(v) for v in frames.ned_to_enu(ned))
        return self._accept_setpoint(i, (x, y, z), now)

    def _in_air(self, i: int) -> bool:
        """Vehicle ``i`` flies (one vehicle's :meth:`in_air`, without the swarm's array)."""
        return self.profile.flies and float(self.pos_w[i, 2]) - float(self.ground_z[i]) > IN_AIR_M

    def _accept_setpoint(self, i: int, p: tuple[float, float, float], now: float) -> bool:
        """One vehicle's position setpoint ``p`` (world ENU): scalar work only, it runs per message."""
        x, y, z = p
        if not self.profile.flies:
            z = float(self.ground_z[i])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return False
        if not self._inside_one(i, x, y, z):  # the autopilot's own fence: a target beyond it is ignored
            self.events.append((i, "setpoint outside the geofence ignored"))
            return False
        prof = self.profile
        if prof.offboard_needs_stream:  # PX4 listens to the stream in any mode: it is what permits OFFBOARD
            self.sp_w[i] = (x, y, z)
            self.last_sp[i] = now
        mode = self.mode[i]
        if prof.takeoff_in_guided and mode == Mode.TAKEOFF and self._in_air(i):
            self.mode[i] = mode = int(Mode.OFFBOARD)  # ArduCopter: a GUIDED target ends the takeoff climb
        if mode != Mode.OFFBOARD:
            return prof.offboard_needs_stream
        if not prof.offboard_needs_stream:
            if prof.takeoff_in_guided and prof.flies and not self._in_air(i):
                return False  # ArduCopter: take off (command 22) before GUIDED setpoints move it
            self.sp_w[i] = (x, y, z)
            self.last_sp[i] = now
        self.goal_w[i] = (x, y, z)
        return True

    def _check_fence(self) -> None:
        """A vehicle that has just left its own geofence takes the fence action of its parameters."""
        outside = self.armed & ~self.inside_fence(self.pos_w)
        if self.profile.flies:
            outside &= self.in_air()
        new = outside & ~self.breached
        self.breached = outside
        if not new.any():
            return
        for i in np.flatnonzero(new):
            i = int(i)
            what = self.profile.fence_action(self.params[i], self.profile.flies)
            self.events.append((i, "geofence breached"))
            if what == "disarm":
                self.armed[i] = False
                self.events.append((i, "flight termination"))
            elif isinstance(what, Mode) and Mode(int(self.mode[i])) not in (Mode.LAND, Mode.RTL):
                self._set_mode(i, what if self.profile.supports(what) else Mode.HOLD)

    # --- the per-tick update, vectorised ------------------------------------------------
    def update(self, pos_w: np.ndarray, vel_w: np.ndarray, now: float) -> np.ndarray:
        """Advance the state machine with the latest positions; returns the goals ``(N, 3)``."""
        self.pos_w = np.asarray(pos_w, dtype=float)
        mode = self.mode
        loss = self.profile.offboard_loss_param
        if loss is not None:  # PX4 offboard loss: COM_OF_LOSS_T without setpoints -> COM_OBL_RC_ACT
            lost = (mode == Mode.OFFBOARD) & (now - self.last_sp > self.params.column(loss))
            for i in np.flatnonzero(lost):
                i = int(i)
                what = self.profile.offboard_loss_action(self.params[i])
                self.events.append((i, "offboard lost"))
                if what == "disarm":
                    self.armed[i] = False
                    self._set_mode(i, Mode.HOLD)
                else:
                    self._set_mode(i, what if isinstance(what, Mode) and self.profile.supports(what) else Mode.HOLD)
        self._check_fence()
        self.battery.drain(now, self.armed, self.in_air())
        for i in np.flatnonzero((mode == Mode.AUTO) & self.armed):  # the few flying a mission
            auto_flight.step(self, int(i), now)
        auto_flight.lead(self, now)
        self._last_update = now
        d = self.goal_w - self.pos_w
        reached = np.linalg.norm(d, axis=1) < REACHED_M
        flat = np.linalg.norm(d[:, :2], axis=1) < REACHED_M
        if self.profile.flies:
            done = (mode == Mode.TAKEOFF) & self.armed & reached
            for i in np.flatnonzero(done):
                if self.profile.takeoff_in_guided:
                    self.mode[i] = int(Mode.OFFBOARD)  # ArduCopter stays in GUIDED at the takeoff point
                else:
                    self._set_mode(int(i), Mode.HOLD)
            descend = (mode == Mode.RTL) & ~self.rtl_descending & flat
            self.goal_w[descend, 2] = self.ground_z[descend] - 0.05
            self.rtl_descending |= descend
            touchdown = self.armed & ((mode == Mode.LAND) | self.rtl_descending) & ~self.in_air()
            touchdown &= np.abs(vel_w[:, 2]) < 0.2
            for i in np.flatnonzero(touchdown):
                self.armed[i] = False
                self.events.append((int(i), "landed, disarmed"))
        else:
            home = (mode == Mode.RTL) & flat
            for i in np.flatnonzero(home):
                self._set_mode(int(i), Mode.HOLD)
        goals = self.goal_w.copy()
        goals[~self.armed] = self.pos_w[~self.armed]  # unpowered: nowhere to go
        if self.profile.flies:
            idle = self.armed & ~self.in_air() & ~np.isin(mode, (Mode.TAKEOFF, Mode.OFFBOARD, Mode.AUTO))
            goals[idle] = self.pos_w[idle]
        return goals
