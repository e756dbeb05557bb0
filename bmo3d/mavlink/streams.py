"""Telemetry rates: which messages each simulated vehicle sends unasked, how often, and how a ground
station changes that (SET_MESSAGE_INTERVAL on both autopilots; ArduPilot's REQUEST_DATA_STREAM
stream groups and their ``SRn_*`` parameters).

:class:`StreamRates` holds one row per vehicle and one column per message of :data:`TELEMETRY`;
each autopilot's defaults and groups come from its :class:`~bmo3d.mavlink.profiles.Profile`.
"""

from __future__ import annotations

import math

import numpy as np

from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mission.autopilot_params import PARAMS

#: Streamed messages, in column order of the rate table (the first nine are the original columns).
TELEMETRY = (
    M.MAVLINK_MSG_ID_HEARTBEAT,
    M.MAVLINK_MSG_ID_SYS_STATUS,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    M.MAVLINK_MSG_ID_ATTITUDE,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    M.MAVLINK_MSG_ID_GPS_RAW_INT,
    M.MAVLINK_MSG_ID_VFR_HUD,
    M.MAVLINK_MSG_ID_BATTERY_STATUS,
    M.MAVLINK_MSG_ID_MISSION_CURRENT,
    M.MAVLINK_MSG_ID_SYSTEM_TIME,
    M.MAVLINK_MSG_ID_ALTITUDE,
)
COLUMN = {msg_id: k for k, msg_id in enumerate(TELEMETRY)}
#: Sent once when asked (REQUEST_MESSAGE), never streamed.
ONE_SHOT = frozenset({M.MAVLINK_MSG_ID_AUTOPILOT_VERSION})
MAX_RATE_HZ = 100.0

#: ArduPilot's stream groups (ArduCopter/ArduRover GCS_Mavlink.cpp, the messages of them the simulator
#: sends): MAV_DATA_STREAM id -> (the SRn_ parameter suffix, message ids).
ARDUPILOT_GROUPS: dict[int, tuple[str, tuple[int, ...]]] = {
    M.MAV_DATA_STREAM_RAW_SENSORS: ("RAW_SENS", ()),
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        "EXT_STAT",
        (M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_GPS_RAW_INT, M.MAVLINK_MSG_ID_MISSION_CURRENT),
    ),
    M.MAV_DATA_STREAM_RC_CHANNELS: ("RC_CHAN", ()),
    M.MAV_DATA_STREAM_RAW_CONTROLLER: ("RAW_CTRL", ()),
    M.MAV_DATA_STREAM_POSITION: (
        "POSITION",
        (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    ),
    M.MAV_DATA_STREAM_EXTRA1: ("EXTRA1", (M.MAVLINK_MSG_ID_ATTITUDE,)),
    M.MAV_DATA_STREAM_EXTRA2: ("EXTRA2", (M.MAVLINK_MSG_ID_VFR_HUD,)),
    M.MAV_DATA_STREAM_EXTRA3: ("EXTRA3", (M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_BATTERY_STATUS)),
}
#: The SRn_ prefix of the simulated vehicles' one link (SITL's first GCS link is SERIAL0).
SR_PREFIX = "SR0_"
SR_MAX_HZ = 50.0  # the SRn_* parameters' range
SR_PARAMS = tuple(SR_PREFIX + suffix for suffix, _ in ARDUPILOT_GROUPS.values())
assert set(SR_PARAMS) <= set(PARAMS["ardupilot"]), "every stream group has its SR0_ parameter"


def group_of_param(name: str) -> tuple[int, ...] | None:
    """The message ids an ``SR0_*`` parameter sets the rate of (None: not such a parameter)."""
    for suffix, ids in ARDUPILOT_GROUPS.values():
        if name == SR_PREFIX + suffix:
            return ids
    return None


class StreamRates:
    """(N, M) send rates (Hz, 0 = off) and due times of every vehicle's telemetry."""

    def __init__(self, n: int, defaults: dict[int, float], seed: int = 0):
        self.defaults = np.array([defaults.get(m, 0.0) for m in TELEMETRY])  # (M,) Hz
        self.rates = np.tile(self.defaults, (n, 1))  # (N, M) Hz
        self.phase = np.random.default_rng(seed).random((n, len(TELEMETRY)))  # spreads sends over a period
        self.next_due = np.full((n, len(TELEMETRY)), math.inf)  # (N, M) monotonic s

    def start(self, now: float) -> None:
        self.next_due = np.where(self.rates > 0, now + self.phase / np.maximum(self.rates, 1e-9), math.inf)
        self.next_due[:, 0] = now + 0.05 * self.phase[:, 0]  # first heartbeat right away

    def set(self, i: int, msg_ids, rate: float, now: float) -> None:
        """Vehicle ``i`` sends each of ``msg_ids`` at ``rate`` Hz (0: not at all) from now."""
        rate = min(max(float(rate), 0.0), MAX_RATE_HZ)
        for m in msg_ids:
            col = COLUMN[m]
            self.rates[i, col] = rate
            self.next_due[i, col] = now if rate > 0 else math.inf

    def due(self, now: float) -> np.ndarray:
        """(K, 2) [vehicle, column] pairs due now; their next due times advance by one period."""
        due = np.argwhere(self.next_due <= now)
        if len(due):
            i, c = due[:, 0], due[:, 1]
            period = 1.0 / self.rates[i, c]
            nxt = self.next_due[i, c] + period
            self.next_due[i, c] = np.where(nxt > now, nxt, now + period)
        return due
