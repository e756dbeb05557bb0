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
from bmo3d.mavlink import params as typed
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.backend import VehicleBackend
from bmo3d.mavlink.link import Link, setup_signing
from bmo3d.mavlink.missions import item_from
from bmo3d.mavlink.profiles import Profile
from bmo3d.mavlink.streams import COLUMN, MAX_RATE_HZ, ONE_SHOT, SR_PREFIX, TELEMETRY, StreamRates, group_of_param
from bmo3d.mavlink.telemetry import encode, snapshot
from bmo3d.mavlink.vehicles import BadParam, CommandParams, SwarmAutopilot, param_problem

#: The PX4 SITL default location (Zurich), the geodetic position of world (0, 0, 0).
DEFAULT_ORIGIN = (47.397742, 8.545594, 488.0)
M = mavlink
MAX_MSG_ID = 2**24 - 1  # MAVLink 2 message ids are 24-bit
#: Kept for callers of the first version: the streamed messages in column order.
STREAMS = TELEMETRY
_MISSION_MSGS = {
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
    "MISSION_ITEM",
    "MISSION_REQUEST_LIST",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT",
    "MISSION_ACK",
}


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
        self.streams = StreamRates(n, dict(self.profile.stream_rates), cfg.seed)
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
        self.sent = np.zeros((n, len(TELEMETRY)), dtype=np.int64)  # (N, M) telemetry messages sent
        self.closed = False

    @property
    def rates(self) -> np.ndarray:
        """(N, M) telemetry rates (Hz, 0 = off), columns in :data:`~bmo3d.mavlink.streams.TELEMETRY` order."""
        return self.streams.rates

    @property
    def next_due(self) -> np.ndarray:
        return self.streams.next_due

    @property
    def missions(self):
        return self.ap.missions

    # --- the loop ---------------------------------------------------------------------
    def start(self) -> None:
        now = time.monotonic()
        self.t0 = now
        self.streams.start(now)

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
        self._replies(now)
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
            self._command(i, msg, msg.command, p, now, frame=msg.frame)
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
        elif t in _MISSION_MSGS:
            self._mission(i, msg, now)
        elif t == "REQUEST_DATA_STREAM":
            self._data_stream(i, msg, now)
        elif t == "SET_MODE":  # the old message: as DO_SET_MODE, answered with a COMMAND_ACK of id 11
            p = (float(msg.base_mode), float(msg.custom_mode), 0.0, 0.0, 0.0, 0.0, 0.0)
            result = self.ap.command(i, M.MAV_CMD_DO_SET_MODE, CommandParams(p), now)
            link = self.links[i]
            link.send(link.mav.command_ack_encode(M.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, *self._src(msg)))

    @staticmethod
    def _src(msg) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def _command(self, i: int, msg, cmd: int, p: tuple, now: float, frame: int | None = None) -> None:
        link = self.links[i]
        follow_up = None
        params = CommandParams(p, frame)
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
                ok = want in COLUMN or want in ONE_SHOT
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
            self._send(i, follow_up, snapshot(self, now))

    def _set_interval(self, i: int, msg_id: int, interval_us: float, now: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: 0 = the default rate, -1 = off, else microseconds (at most 100 Hz)."""
        if msg_id not in COLUMN:
            return M.MAV_RESULT_UNSUPPORTED
        if interval_us == 0:
            rate = self._default_rate(i, msg_id)
        elif interval_us == -1:
            rate = 0.0
        elif interval_us > 0:
            rate = min(1e6 / interval_us, MAX_RATE_HZ)
        else:
            return M.MAV_RESULT_DENIED
        self.streams.set(i, (msg_id,), rate, now)
        return M.MAV_RESULT_ACCEPTED

    def _default_rate(self, i: int, msg_id: int) -> float:
        """The rate a message goes back to on interval 0: the autopilot's, or (ArduPilot) its group's SR0_*."""
        for suffix, ids in (self.profile.data_stream_groups or {}).values():
            if msg_id in ids:
                return float(self.ap.params[i][SR_PREFIX + suffix])
        return float(self.streams.defaults[COLUMN[msg_id]])

    def _data_stream(self, i: int, msg, now: float) -> None:
        """ArduPilot's REQUEST_DATA_STREAM: a group (or all, id 0) at a rate, stored in its SR0_* parameter.
        No answer, as the firmware; PX4 ignores the message."""
        groups = self.profile.data_stream_groups
        if groups is None or msg.start_stop not in (0, 1):
            return
        sid = int(msg.req_stream_id)
        chosen = list(groups) if sid == M.MAV_DATA_STREAM_ALL else [sid] if sid in groups else []
        rate = min(float(msg.req_message_rate), 50.0) if msg.start_stop == 1 else 0.0
        for g in chosen:
            suffix, ids = groups[g]
            self.ap.params[i][SR_PREFIX + suffix] = rate
            self.streams.set(i, ids, rate, now)

    def _mission(self, i: int, msg, now: float) -> None:
        link, ap = self.links[i], self.ap
        if msg.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and msg.current == 2 and ap.profile.guided_items:
            result = ap.profile.mission_rules.convert(msg) if msg.get_type() == "MISSION_ITEM" else 0
            result = result or ap.profile.mission_rules.check_item(item_from(msg), 0, True, 0x10000)
            result = result or ap.guided_item(i, item_from(msg))
            link.send(link.mav.mission_ack_encode(*self._src(msg), result, 0))
            return
        replies = ap.missions.handle(i, msg, link.mav, now)
        if ap.missions.changed:  # in force before the ACK goes out
            ap.lists_changed()
        for reply in replies:
            link.send(reply)

    def _replies(self, now: float) -> None:
        """What the autopilots have to say unasked: STATUSTEXT, MISSION_ITEM_REACHED, upload retries."""
        ap = self.ap
        for i, severity, text in ap.texts:
            if not self.link_down[i]:
                self.links[i].send(self.links[i].mav.statustext_encode(severity, text.encode()[:50]))
        ap.texts.clear()
        for i, seq in ap.reached:
            if not self.link_down[i]:
                self.links[i].send(self.links[i].mav.mission_item_reached_encode(seq))
                self._send(i, M.MAVLINK_MSG_ID_MISSION_CURRENT, None)
        ap.reached.clear()
        if any(u is not None for u in ap.missions.uploads):
            for i, m in ap.missions.retries(now, [link.mav for link in self.links]):
                if not self.link_down[i]:
                    self.links[i].send(m)

    def _param(self, i: int, msg, t: str) -> None:
        link, params, ap = self.links[i], self.ap.params[i], self.cfg.autopilot
        names = list(params)
        bytewise = self.profile.param_encoding == M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        if t == "PARAM_REQUEST_LIST":
            chosen = names
        else:
            pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="ignore")
            pid = pid.rstrip("\x00")
            if t == "PARAM_REQUEST_READ" and msg.param_index >= 0:
                if msg.param_index >= len(names):
                    return
                pid = names[msg.param_index]
            if pid not in params:
                if bytewise:  # PX4 says so; ArduPilot stays silent
                    self.ap.texts.append((i, M.MAV_SEVERITY_INFO, f"[pm] unknown param: {pid}"))
                return
            if t == "PARAM_SET":
                value, why = typed.decode_set(ap, pid, float(msg.param_value), int(msg.param_type), bytewise)
                if value is None:
                    if why:
                        self.ap.texts.append((i, M.MAV_SEVERITY_INFO, why))
                    return
                if param_problem(ap, pid, value) is None:  # out of range: refused, the old value is echoed
                    params[pid] = value
                    ids = group_of_param(pid)
                    if ids is not None:
                        self.streams.set(i, ids, value, time.monotonic())
            chosen = [pid]
        for name in chosen:
            ptype = typed.TYPES[ap][name]
            wire = typed.to_wire(params[name], ptype, bytewise)
            link.send(link.mav.param_value_encode(name.encode(), wire, ptype, len(names), names.index(name)))

    # --- outbound ---------------------------------------------------------------------
    def _telemetry(self, now: float) -> None:
        due = self.streams.due(now)
        if len(due) == 0:
            return
        snap = snapshot(self, now)
        for i, col in due:
            self._send(int(i), TELEMETRY[col], snap)

    def _send(self, i: int, msg_id: int, snap: dict | None) -> None:
        if self.link_down[i]:
            return
        if snap is None:
            snap = snapshot(self, time.monotonic())
        m = encode(self, i, msg_id, snap)
        if m is not None:
            self.links[i].send(m)
            col = COLUMN.get(msg_id)
            if col is not None:
                self.sent[i, col] += 1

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
