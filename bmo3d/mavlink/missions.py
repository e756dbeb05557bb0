"""The MAVLink mission protocol of the simulated vehicles: missions, geofences and rally points.

Upload (MISSION_COUNT, then MISSION_REQUEST_INT per item, MISSION_ITEM_INT or MISSION_ITEM back,
MISSION_ACK), download (MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT/MISSION_REQUEST,
items, MISSION_ACK), MISSION_CLEAR_ALL and MISSION_SET_CURRENT, for mission types 0 (mission),
1 (fence) and 2 (rally). Every item is checked as it arrives; a bad one ends the upload with the
MAV_MISSION_RESULT the autopilots send (unsupported frame or command, invalid param 1-7, invalid
sequence, no space) and the stored list stays as it was. :class:`Item` keeps the wire form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bmo3d.mavlink._pymavlink import mavlink as M

MISSION, FENCE, RALLY, ALL = (
    M.MAV_MISSION_TYPE_MISSION,
    M.MAV_MISSION_TYPE_FENCE,
    M.MAV_MISSION_TYPE_RALLY,
    M.MAV_MISSION_TYPE_ALL,
)
TYPES = (MISSION, FENCE, RALLY)
GLOBAL_FRAMES = {
    M.MAV_FRAME_GLOBAL,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    M.MAV_FRAME_GLOBAL_INT,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}
RELATIVE_FRAMES = GLOBAL_FRAMES - {M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT}
#: Commands with a position (x lat, y lon, z alt).
NAV_COMMANDS = {
    M.MAV_CMD_NAV_WAYPOINT,
    M.MAV_CMD_NAV_LOITER_UNLIM,
    M.MAV_CMD_NAV_LOITER_TIME,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    M.MAV_CMD_NAV_LAND,
    M.MAV_CMD_NAV_TAKEOFF,
}
#: Commands the simulated vehicles accept in a mission without a position (they pass over them).
DO_COMMANDS = {
    M.MAV_CMD_DO_CHANGE_SPEED,
    M.MAV_CMD_DO_JUMP,
    M.MAV_CMD_CONDITION_DELAY,
    M.MAV_CMD_CONDITION_YAW,
    M.MAV_CMD_DO_SET_SERVO,
    M.MAV_CMD_DO_DIGICAM_CONTROL,
    M.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    M.MAV_CMD_DO_MOUNT_CONTROL,
    M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    M.MAV_CMD_IMAGE_START_CAPTURE,
    M.MAV_CMD_IMAGE_STOP_CAPTURE,
    M.MAV_CMD_NAV_DELAY,
}
FENCE_COMMANDS = {
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    M.MAV_CMD_NAV_FENCE_RETURN_POINT,
}
RALLY_COMMANDS = {M.MAV_CMD_NAV_RALLY_POINT}
COMMANDS = {MISSION: NAV_COMMANDS | DO_COMMANDS, FENCE: FENCE_COMMANDS, RALLY: RALLY_COMMANDS}
_PARAM_ERRORS = (
    M.MAV_MISSION_INVALID_PARAM1,
    M.MAV_MISSION_INVALID_PARAM2,
    M.MAV_MISSION_INVALID_PARAM3,
    M.MAV_MISSION_INVALID_PARAM4,
)
RETRY_S = 0.5  # an item not answered within this is asked for again...
TIMEOUT_S = 5.0  # ...until the upload is given up


@dataclass(frozen=True)
class Item:
    """One mission item as on the wire (x, y: degrees * 1e7; z: m)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float
    mission_type: int

    @property
    def lat(self) -> float:
        return self.x / 1e7

    @property
    def lon(self) -> float:
        return self.y / 1e7


def item_from(msg) -> Item | int:
    """An :class:`Item` from MISSION_ITEM_INT or MISSION_ITEM, or the MAV_MISSION_RESULT that refuses it."""
    p = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4))
    if msg.get_type() == "MISSION_ITEM":  # float degrees
        if not math.isfinite(msg.x) or abs(msg.x) > 90:
            return M.MAV_MISSION_INVALID_PARAM5_X
        if not math.isfinite(msg.y) or abs(msg.y) > 180:
            return M.MAV_MISSION_INVALID_PARAM6_Y
        x, y = int(round(msg.x * 1e7)), int(round(msg.y * 1e7))
    else:
        x, y = int(msg.x), int(msg.y)
    return Item(
        int(msg.seq),
        int(msg.frame),
        int(msg.command),
        int(msg.current),
        int(msg.autocontinue),
        p,
        x,
        y,
        float(msg.z),
        int(getattr(msg, "mission_type", 0)),
    )


def check_item(item: Item, mission_type: int) -> int:
    """MAV_MISSION_ACCEPTED, or the result that refuses ``item`` in a list of ``mission_type``."""
    if item.command not in COMMANDS[mission_type]:
        return M.MAV_MISSION_UNSUPPORTED
    positioned = item.command in NAV_COMMANDS or mission_type != MISSION
    if positioned and item.frame not in GLOBAL_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    if not positioned and item.frame not in GLOBAL_FRAMES | {M.MAV_FRAME_MISSION}:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    for k, v in enumerate(item.params):
        if math.isinf(v):
            return _PARAM_ERRORS[k]
    if positioned:
        zero_ok = item.command in (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND)
        if abs(item.x) > 900_000_000 or (item.x == 0 and item.y == 0 and not zero_ok and mission_type == MISSION):
            return M.MAV_MISSION_INVALID_PARAM5_X
        if abs(item.y) > 1_800_000_000:
            return M.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(item.z) and mission_type != FENCE:
            return M.MAV_MISSION_INVALID_PARAM7
    if mission_type == FENCE:
        polygon = item.command in (
            M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        )
        circle = item.command in (M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
        v = item.params[0]
        if polygon and not (math.isfinite(v) and v >= 3 and v == round(v)):
            return M.MAV_MISSION_INVALID_PARAM1  # the polygon's vertex count
        if circle and not (math.isfinite(v) and v > 0):
            return M.MAV_MISSION_INVALID_PARAM1  # the radius
    return M.MAV_MISSION_ACCEPTED


def check_fence(items: list[Item]) -> int:
    """A fence list is whole: every polygon has as many vertices in a row as each of them says."""
    k = 0
    while k < len(items):
        it = items[k]
        if it.command in (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = int(it.params[0])
            run = items[k : k + n]
            if len(run) < n or any(r.command != it.command or int(r.params[0]) != n for r in run):
                return M.MAV_MISSION_INVALID
            k += n
        else:
            k += 1
    return M.MAV_MISSION_ACCEPTED


@dataclass
class Upload:
    """An upload in progress to one vehicle."""

    mission_type: int
    count: int
    items: list
    src: tuple[int, int]  # the sender's system and component
    last: float  # when the last item came (or the count)
    asked: float  # when the next item was last asked for


class Missions:
    """The mission, fence and rally lists of ``n`` vehicles, and their transfers."""

    def __init__(self, n: int, limits: dict[int, int], home_at_0: bool):
        self.stores: list[dict[int, list[Item]]] = [{t: [] for t in TYPES} for _ in range(n)]
        self.uploads: list[Upload | None] = [None] * n
        self.current = [0] * n  # the mission item being flown
        self.limits = limits
        self.home_at_0 = home_at_0  # ArduPilot: item 0 is home, the mission starts at 1
        self.changed: list[tuple[int, int]] = []  # (vehicle, mission type) stored since last read

    # --- replies are built here and sent by the caller -------------------------------------
    def handle(self, i: int, msg, mav, now: float) -> list:
        """The answers to one mission-protocol message from vehicle ``i``'s ground station."""
        t = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(getattr(msg, "mission_type", 0))
        if t == "MISSION_COUNT":
            return self._count(i, msg, mav, mtype, src, now)
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._item(i, msg, mav, mtype, src, now)
        if t in ("MISSION_REQUEST_LIST",):
            if mtype not in TYPES:
                return [mav.mission_ack_encode(*src, M.MAV_MISSION_UNSUPPORTED, mtype)]
            return [mav.mission_count_encode(*src, len(self.stores[i][mtype]), mtype)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if mtype not in TYPES:
                return [mav.mission_ack_encode(*src, M.MAV_MISSION_UNSUPPORTED, mtype)]
            items = self.stores[i][mtype]
            if not 0 <= msg.seq < len(items):
                return [mav.mission_ack_encode(*src, M.MAV_MISSION_INVALID_SEQUENCE, mtype)]
            return [self._encode(mav, src, items[msg.seq], as_int=t == "MISSION_REQUEST_INT")]
        if t == "MISSION_CLEAR_ALL":
            if mtype not in (*TYPES, ALL):
                return [mav.mission_ack_encode(*src, M.MAV_MISSION_UNSUPPORTED, mtype)]
            for k in TYPES if mtype == ALL else (mtype,):
                self.stores[i][k] = []
                self.changed.append((i, k))
            self.current[i] = 0
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_ACCEPTED, mtype)]
        if t == "MISSION_SET_CURRENT":
            if 0 <= msg.seq < len(self.stores[i][MISSION]):
                self.current[i] = int(msg.seq)
            return [self.current_message(i, mav)]
        if t == "MISSION_ACK":
            up = self.uploads[i]
            if up is not None and up.mission_type == mtype:
                self.uploads[i] = None  # the ground station gave up
        return []

    def _count(self, i, msg, mav, mtype, src, now) -> list:
        if mtype not in TYPES:
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_UNSUPPORTED, mtype)]
        count = int(msg.count)
        if count > self.limits[mtype]:
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_NO_SPACE, mtype)]
        if count == 0:
            self._store(i, mtype, [])
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_ACCEPTED, mtype)]
        self.uploads[i] = Upload(mtype, count, [], src, now, now)
        return [mav.mission_request_int_encode(*src, 0, mtype)]

    def _item(self, i, msg, mav, mtype, src, now) -> list:
        up = self.uploads[i]
        if up is None or up.mission_type != mtype or up.src != src:
            return []  # no upload of this type from this sender: nothing to answer (as both autopilots)
        expected = len(up.items)
        if msg.seq != expected:  # the sequence first, then the contents
            if msg.seq == expected - 1:
                return []  # a repeat of the last one: the request goes out again on the retry
            self.uploads[i] = None
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        item = item_from(msg)
        if isinstance(item, int):
            self.uploads[i] = None
            return [mav.mission_ack_encode(*src, item, mtype)]
        home = self.home_at_0 and mtype == MISSION and item.seq == 0  # ArduPilot overwrites it with home
        result = M.MAV_MISSION_ACCEPTED if home else check_item(item, mtype)
        if result != M.MAV_MISSION_ACCEPTED:
            self.uploads[i] = None
            return [mav.mission_ack_encode(*src, result, mtype)]
        up.items.append(item)
        up.last = up.asked = now
        if len(up.items) < up.count:
            return [mav.mission_request_int_encode(*src, len(up.items), mtype)]
        self.uploads[i] = None
        if mtype == FENCE and check_fence(up.items) != M.MAV_MISSION_ACCEPTED:
            return [mav.mission_ack_encode(*src, M.MAV_MISSION_INVALID, mtype)]
        self._store(i, mtype, up.items)
        return [mav.mission_ack_encode(*src, M.MAV_MISSION_ACCEPTED, mtype)]

    def _store(self, i: int, mtype: int, items: list) -> None:
        self.stores[i][mtype] = list(items)
        if mtype == MISSION:
            self.current[i] = self.first(i)
        self.changed.append((i, mtype))

    def retries(self, now: float, mavs) -> list[tuple[int, object]]:
        """(vehicle, MISSION_REQUEST_INT) to send again for stalled uploads; gives up after TIMEOUT_S."""
        out = []
        for i, up in enumerate(self.uploads):
            if up is None:
                continue
            if now - up.last > TIMEOUT_S:
                self.uploads[i] = None
                out.append((i, mavs[i].mission_ack_encode(*up.src, M.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)))
            elif now - up.asked > RETRY_S:
                up.asked = now
                out.append((i, mavs[i].mission_request_int_encode(*up.src, len(up.items), up.mission_type)))
        return out

    def _encode(self, mav, src, it: Item, as_int: bool):
        p = it.params
        if as_int:
            return mav.mission_item_int_encode(
                *src, it.seq, it.frame, it.command, it.current, it.autocontinue, *p, it.x, it.y, it.z, it.mission_type
            )
        return mav.mission_item_encode(
            *src, it.seq, it.frame, it.command, it.current, it.autocontinue, *p, it.lat, it.lon, it.z, it.mission_type
        )

    # --- what the autopilot reads -----------------------------------------------------------
    def first(self, i: int) -> int:
        """The first item to fly (ArduPilot skips home at 0)."""
        return 1 if self.home_at_0 and len(self.stores[i][MISSION]) > 1 else 0

    def mission(self, i: int) -> list[Item]:
        return self.stores[i][MISSION]

    def has_mission(self, i: int) -> bool:
        return len(self.mission(i)) > self.first(i) if self.home_at_0 else len(self.mission(i)) > 0

    def current_message(self, i: int, mav):
        total = len(self.mission(i))
        state = M.MISSION_STATE_NO_MISSION if total == 0 else M.MISSION_STATE_ACTIVE
        if total and self.current[i] >= total:
            state = M.MISSION_STATE_COMPLETE
        return mav.mission_current_encode(min(self.current[i], max(total - 1, 0)), total, state)
