"""Simulated vehicles on MAVLink: every robot of a :class:`VehicleBackend` as its own MAVLink 2 system.

One thread, one ``selectors`` loop for the whole swarm: vehicle i (system id i+1, component 1)
sends to ``host:(base_port + i)`` the way PX4 SITL does, and answers whoever writes back. Physics
runs in real time; telemetry goes out at the autopilot's rates (PX4) or only as requested
(ArduPilot, SET_MESSAGE_INTERVAL); state per vehicle lives in arrays (:mod:`bmo3d.mavlink.vehicles`).
A vehicle follows only its ground station (``gcs_system_id``, and signed frames when signing is on),
and every command parameter is read through :class:`~bmo3d.mavlink.vehicles.CommandParams`: a NaN,
inf or out-of-range one is DENIED, never a crash of the swarm.
"""

from __future__ import annotations

import math
import selectors
import socket
import time
from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink import frames
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.backend import VehicleBackend
from bmo3d.mavlink.link import Link, setup_signing
from bmo3d.mavlink.profiles import Mode, Profile
from bmo3d.mavlink.vehicles import BadParam, CommandParams, SwarmAutopilot, param_problem

#: The PX4 SITL default location (Zurich), the geodetic position of world (0, 0, 0).
DEFAULT_ORIGIN = (47.397742, 8.545594, 488.0)
FIT_NAME = b"bmo_fit"

M = mavlink
#: Streamed messages, in column order of the rate table (default rates: ``Profile.stream_rates``).
STREAMS = (
    M.MAVLINK_MSG_ID_HEARTBEAT,
    M.MAVLINK_MSG_ID_SYS_STATUS,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    M.MAVLINK_MSG_ID_ATTITUDE,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    M.MAVLINK_MSG_ID_BATTERY_STATUS,  # sent when the world has batteries ([physics.battery])
)
_ONE_SHOT = {M.MAVLINK_MSG_ID_AUTOPILOT_VERSION}
MAX_RATE_HZ = 100.0
MAX_MSG_ID = 2**24 - 1  # MAVLink 2 message ids are 24-bit


@dataclass
class EmulatorCfg:
    autopilot: str = "px4"
    host: str = "127.0.0.1"
    base_port: int = 14540
    origin: tuple = DEFAULT_ORIGIN  # geodetic (lat, lon, alt AMSL) of world (0, 0, 0)
    signing_key: bytes | None = None
    params: dict = dc_field(default_factory=dict)  # autopilot parameters, e.g. {"COM_OF_LOSS_T": 1.0}
    realtime: float = 1.0  # simulated seconds per wall second
    seed: int = 0
    gcs_system_id: int | None = 255  # the vehicles follow this system only (None: the first heartbeat's)


class Emulator:
    """N simulated vehicles speaking MAVLink over loopback UDP.

    Args:
        backend: the simulator (e.g. :class:`~bmo3d.mavlink.backend.WorldBackend` of a MuJoCo world).
        config: ports, autopilot, origin, signing.
        field: optional :class:`~bmo3d.fields.Field`; its value at each vehicle is NAMED_VALUE_FLOAT "bmo_fit".
    """

    def __init__(self, backend: VehicleBackend, config: EmulatorCfg | None = None, field=None):
        self.backend = backend
        self.cfg = cfg = config or EmulatorCfg()
        self.profile = Profile(cfg.autopilot, backend.kind)
        self.field = field
        n = backend.n
        self.ap = SwarmAutopilot(self.profile, backend.positions(), cfg.origin, cfg.params)
        self.default_rates = np.array([self.profile.stream_rates.get(m, 0.0) for m in STREAMS])  # (M,) Hz
        self.rates = np.tile(self.default_rates, (n, 1))  # (N, M) Hz, 0 = off
        rng = np.random.default_rng(cfg.seed)
        self._phase = rng.random((n, len(STREAMS)))  # spreads the vehicles' sends over each period
        self.next_due = np.full((n, len(STREAMS)), math.inf)
        self.links: list[Link] = []
        self.selector = selectors.DefaultSelector()
        for i in range(n):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind((cfg.host, 0))
            sock.setblocking(False)
            link = Link(sock, i + 1, 1, remote=(cfg.host, cfg.base_port + i), peer_system=cfg.gcs_system_id)
            setup_signing(link.mav, cfg.signing_key, link_id=i)
            self.links.append(link)
            self.selector.register(sock, selectors.EVENT_READ, i)
        self.t0: float | None = None  # wall time of start()
        self.steps = 0
        self.ignored = np.zeros(n, dtype=int)  # messages for another system
        self.link_down = np.zeros(n, dtype=bool)  # (N,) radio out: nothing sent or heard (tests, faults)
        self.sp_times: list[list[float]] = [[] for _ in range(n)]  # arrival of valid setpoints
        self.closed = False

    # --- the loop ---------------------------------------------------------------------
    def start(self) -> None:
        now = time.monotonic()
        self.t0 = now
        self.next_due = np.where(self.rates > 0, now + self._phase / np.maximum(self.rates, 1e-9), math.inf)
        self.next_due[:, 0] = now + 0.05 * self._phase[:, 0]  # first heartbeat right away

    def run(self, duration: float | None = None, stop=None) -> None:
        """Serve until ``duration`` seconds pass or ``stop()`` (or ``stop.is_set()``) is true."""
        if self.t0 is None:
            self.start()
        end = math.inf if duration is None else time.monotonic() + duration
        check = getattr(stop, "is_set", stop)
        while time.monotonic() < end and not (check and check()):
            self.poll(0.01)

    def poll(self, max_wait: float = 0.01) -> None:
        """One turn: wait for packets (up to ``max_wait``), handle them, step physics, send telemetry."""
        if self.t0 is None:
            self.start()
        now = time.monotonic()
        wait = min(max_wait, max(0.0, float(self.next_due.min()) - now), self.backend.dt)
        for key, _ in self.selector.select(wait):
            i = key.data
            for msg in self.links[i].receive():
                if not self.link_down[i]:
                    self._handle(i, msg, time.monotonic())
        now = time.monotonic()
        self._physics(now)
        self._telemetry(now)

    def _elapsed(self, now: float) -> float:
        """Wall seconds since :meth:`start` (0 before it)."""
        return 0.0 if self.t0 is None else now - self.t0

    def _physics(self, now: float) -> None:
        dt = self.backend.dt
        due = int(self._elapsed(now) * self.cfg.realtime / dt) - self.steps
        if due <= 0:
            return
        max_steps = max(1, int(0.1 / dt))
        if due > max_steps:  # fell behind (a loaded machine): drop the backlog, stay real-time from here
            self.steps += due - max_steps
            due = max_steps
        pos, vel = self.backend.positions(), self.backend.velocities()
        goals = self.ap.update(pos, vel, now)
        self.backend.set_enabled(self.ap.armed)
        self.backend.set_targets(goals)
        self.backend.step(due)
        self.steps += due

    # --- inbound ----------------------------------------------------------------------
    def _for_me(self, i: int, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        if ts is None or ts in (0, i + 1):
            tc = getattr(msg, "target_component", 0)
            if tc in (0, 1):
                return True
        self.ignored[i] += 1
        return False

    def _handle(self, i: int, msg, now: float) -> None:
        t = msg.get_type()
        if not self._for_me(i, msg):
            return
        if t == "COMMAND_LONG":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            self._command(i, msg, msg.command, p, now)
        elif t == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
            self._command(i, msg, msg.command, p, now)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            if self.ap.setpoint_local(i, msg, now):
                self.sp_times[i].append(now)
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            if self.ap.setpoint_global(i, msg, now):
                self.sp_times[i].append(now)
        elif t == "TIMESYNC" and msg.tc1 == 0:
            self.links[i].send(self.links[i].mav.timesync_encode(time.time_ns(), msg.ts1))
        elif t in ("PARAM_REQUEST_READ", "PARAM_SET", "PARAM_REQUEST_LIST"):
            self._param(i, msg, t)

    def _command(self, i: int, msg, cmd: int, p: tuple, now: float) -> None:
        link = self.links[i]
        follow_up = None
        params = CommandParams(p)
        try:
            if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
                result = self._set_interval(i, params.integer(1, 0, MAX_MSG_ID), params.number(2), now)
            elif cmd in (
                M.MAV_CMD_REQUEST_MESSAGE,
                M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                M.MAV_CMD_GET_HOME_POSITION,
            ):
                want = {
                    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                    M.MAV_CMD_GET_HOME_POSITION: M.MAVLINK_MSG_ID_HOME_POSITION,
                }.get(cmd)
                want = params.integer(1, 0, MAX_MSG_ID) if want is None else want
                ok = want in STREAMS or want in _ONE_SHOT
                result = M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_UNSUPPORTED
                follow_up = want if ok else None
            else:
                result = self.ap.command(i, cmd, params, now)
        except BadParam as exc:
            self.ap.events.append((i, f"command {cmd} denied: {exc}"))
            result = M.MAV_RESULT_DENIED
        if self.link_down[i]:
            return
        link.send(link.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
        if follow_up is not None:
            self._send(i, follow_up, self._snapshot(now))

    def _set_interval(self, i: int, msg_id: int, interval_us: float, now: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: 0 = the default rate, -1 = off, else microseconds (at most 100 Hz)."""
        if msg_id not in STREAMS:
            return M.MAV_RESULT_UNSUPPORTED
        col = STREAMS.index(msg_id)
        if interval_us == 0:
            rate = float(self.default_rates[col])
        elif interval_us == -1:
            rate = 0.0
        elif interval_us > 0:
            rate = min(1e6 / interval_us, MAX_RATE_HZ)
        else:
            return M.MAV_RESULT_DENIED
        self.rates[i, col] = rate
        self.next_due[i, col] = now if rate > 0 else math.inf
        return M.MAV_RESULT_ACCEPTED

    def _param(self, i: int, msg, t: str) -> None:
        link, params = self.links[i], self.ap.params
        names = list(params)
        if t == "PARAM_REQUEST_LIST":
            chosen = names
        else:
            pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="ignore")
            if t == "PARAM_REQUEST_READ" and pid not in params and 0 <= msg.param_index < len(names):
                pid = names[msg.param_index]
            if pid not in params:
                return
            if t == "PARAM_SET" and param_problem(self.cfg.autopilot, pid, msg.param_value) is None:
                params[pid] = float(msg.param_value)  # out of range or NaN: refused, the old value is echoed
            chosen = [pid]
        for name in chosen:
            link.send(
                link.mav.param_value_encode(
                    name.encode(), params[name], M.MAV_PARAM_TYPE_REAL32, len(names), names.index(name)
                )
            )

    # --- outbound ---------------------------------------------------------------------
    def _snapshot(self, now: float) -> dict:
        """Everything telemetry needs, computed once for the whole swarm (vectorised)."""
        ap = self.ap
        pos_w, vel_w, yaw_w = self.backend.positions(), self.backend.velocities(), self.backend.yaws()
        ned = frames.enu_to_ned(pos_w - ap.home_w)  # (N, 3) each vehicle's local frame
        vel_ned = frames.enu_to_ned(vel_w)
        lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(pos_w), self.cfg.origin)
        snap = {
            "ms": int(self._elapsed(now) * 1000) & 0xFFFFFFFF,
            "ned": ned,
            "vel": vel_ned,
            "yaw": frames.yaw_enu_to_ned(yaw_w),
            "lat": lat,
            "lon": lon,
            "alt": alt,
            "landed": ap.landed_state(),
            "fit": None,
            "pos_w": pos_w,
            "battery": self.backend.battery(),
        }
        return snap

    def _fitness(self, field, snap: dict) -> np.ndarray:
        if snap["fit"] is None:
            d = getattr(field, "dim", 2)
            snap["fit"] = np.asarray(field.value(snap["pos_w"][:, :d], self.backend.time), dtype=float)
        return snap["fit"]

    def _telemetry(self, now: float) -> None:
        due = np.argwhere(self.next_due <= now)
        if len(due) == 0:
            return
        snap = self._snapshot(now)
        for i, col in due:
            period = 1.0 / self.rates[i, col]
            nxt = self.next_due[i, col] + period
            self.next_due[i, col] = nxt if nxt > now else now + period
            self._send(int(i), STREAMS[col], snap)

    def _send(self, i: int, msg_id: int, s: dict) -> None:
        if self.link_down[i]:
            return
        link, mav, ap, prof = self.links[i], self.links[i].mav, self.ap, self.profile
        o = ap.origin_geo[i]
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            mode = Mode(int(ap.mode[i]))
            armed = bool(ap.armed[i])
            state = M.MAV_STATE_ACTIVE if armed else M.MAV_STATE_STANDBY
            m = mav.heartbeat_encode(
                prof.mav_type, prof.mav_autopilot, prof.base_mode(armed, mode), prof.custom_mode(mode), state
            )
        elif msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            p, v = s["ned"][i], s["vel"][i]
            m = mav.local_position_ned_encode(s["ms"], p[0], p[1], p[2], v[0], v[1], v[2])
        elif msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
            m = mav.attitude_encode(s["ms"], 0.0, 0.0, float(s["yaw"][i]), 0.0, 0.0, 0.0)
        elif msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            v = s["vel"][i]
            hdg = int(round(math.degrees(s["yaw"][i]) * 100)) % 36000
            m = mav.global_position_int_encode(
                s["ms"],
                int(round(s["lat"][i] * 1e7)),
                int(round(s["lon"][i] * 1e7)),
                int(round(s["alt"][i] * 1000)),
                int(round(-s["ned"][i][2] * 1000)),
                int(v[0] * 100),
                int(v[1] * 100),
                int(v[2] * 100),
                hdg,
            )
        elif msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = (
                M.MAV_SYS_STATUS_SENSOR_3D_GYRO
                | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | M.MAV_SYS_STATUS_SENSOR_GPS
                | M.MAV_SYS_STATUS_SENSOR_3D_MAG
                | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            )
            m = mav.sys_status_encode(sensors, sensors, sensors, 200, 16200, 500, 100, 0, 0, 0, 0, 0, 0)
        elif msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            m = mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, int(s["landed"][i]))
        elif msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
            m = mav.home_position_encode(
                int(round(o[0] * 1e7)),
                int(round(o[1] * 1e7)),
                int(round(o[2] * 1000)),
                0.0,
                0.0,
                0.0,
                [1.0, 0.0, 0.0, 0.0],
                0.0,
                0.0,
                0.0,
            )
        elif msg_id == M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            m = mav.gps_global_origin_encode(
                int(round(o[0] * 1e7)), int(round(o[1] * 1e7)), int(round(o[2] * 1000)), int(time.time() * 1e6)
            )
        elif msg_id == M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            if self.field is None:
                return
            m = mav.named_value_float_encode(s["ms"], FIT_NAME, float(self._fitness(self.field, s)[i]))
        elif msg_id == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            if s["battery"] is None:
                return
            charge, volts, amps, cells = s["battery"]
            cell_mv = min(int(round(float(volts[i]) / cells * 1000)), 65534)
            voltages = [cell_mv] * min(cells, 10) + [65535] * (10 - min(cells, 10))  # 65535: no such cell
            m = mav.battery_status_encode(
                0,
                M.MAV_BATTERY_FUNCTION_ALL,
                M.MAV_BATTERY_TYPE_LIPO,
                32767,  # temperature unknown
                voltages,
                int(round(float(amps[i]) * 100)),  # cA
                -1,
                -1,
                int(round(float(charge[i]) * 100)),  # %
            )
        elif msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            caps = (
                M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            )
            if self.cfg.signing_key is not None:
                caps |= M.MAV_PROTOCOL_CAPABILITY_MAVLINK2  # signing rides on MAVLink 2
            m = mav.autopilot_version_encode(
                caps, prof.firmware_version | 0xFF, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x0B3D0000 + i + 1
            )
        else:
            return
        link.send(m)

    # --- inspection ---------------------------------------------------------------------
    def setpoint_stats(self) -> dict:
        """Per-vehicle setpoint arrivals: counts, rate (Hz) and inter-arrival jitter (s)."""
        counts, rates, jitter, worst = [], [], [], []
        for times in self.sp_times:
            t = np.asarray(times)
            counts.append(len(t))
            gaps = np.diff(t) if len(t) > 2 else np.array([math.nan])
            rates.append(float((len(t) - 1) / (t[-1] - t[0])) if len(t) > 2 else 0.0)
            jitter.append(float(np.std(gaps)))
            worst.append(float(np.max(gaps)))
        return {"count": counts, "rate_hz": rates, "jitter_s": jitter, "max_gap_s": worst}

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self.selector.close()
        for link in self.links:
            link.close()


def check_ports(base_port: int, n: int) -> None:
    if not (1024 <= base_port and base_port + n <= 65535):
        raise BmoInputError(
            f"--base-port {base_port}: vehicles need ports {base_port}..{base_port + n - 1} in 1024-65535"
        )
