"""The MAVLink mission protocol of the simulated vehicles: missions, geofences and rally points.

Upload (MISSION_COUNT, then MISSION_REQUEST_INT per item, MISSION_ITEM_INT or MISSION_ITEM back,
MISSION_ACK), download (MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT/MISSION_REQUEST,
items, MISSION_ACK), MISSION_CLEAR_ALL and MISSION_SET_CURRENT, for mission types 0 (mission),
1 (fence) and 2 (rally). Every item is checked as it arrives, and every answer given, as the firmware
does (:mod:`bmo3d.mavlink.mission_rules`, one class per autopilot); a bad item ends the upload with the
firmware's MAV_MISSION_RESULT. :class:`Item` keeps the wire form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bmo3d.mavlink import mission_rules
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.mission_rules import FENCE, GLOBAL_FRAMES, MISSION, RALLY, RELATIVE_FRAMES, TYPES, MissionRules

ALL = M.MAV_MISSION_TYPE_ALL
__all__ = ["ALL", "FENCE", "GLOBAL_FRAMES", "MISSION", "RALLY", "RELATIVE_FRAMES", "TYPES", "Item", "Missions"]
RETRY_S = 0.5  # an item not answered within this is asked for again...
TIMEOUT_S = 5.0  # ...until the upload is given up


@dataclass(frozen=True)
class Item:
    """One mission item as on the wire (x, y: degrees * 1e7, NaN where a float item carried none; z: m)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: float
    y: float
    z: float
    mission_type: int

    @property
    def lat(self) -> float:
        return self.x / 1e7

    @property
    def lon(self) -> float:
        return self.y / 1e7


def item_from(msg) -> Item:
    """An :class:`Item` from MISSION_ITEM_INT or MISSION_ITEM (float degrees scaled to degrees * 1e7)."""
    p = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4))
    scale = 1e7 if msg.get_type() == "MISSION_ITEM" else 1.0
    return Item(
        int(msg.seq),
        int(msg.frame),
        int(msg.command),
        int(msg.current),
        int(msg.autocontinue),
        p,
        float(msg.x) * scale,
        float(msg.y) * scale,
        float(msg.z),
        int(getattr(msg, "mission_type", 0)),
    )


def _wire_int(v: float) -> int:
    """An int32 x or y for MISSION_ITEM_INT (0 where the stored number is none)."""
    return int(min(max(round(v), -(2**31)), 2**31 - 1)) if math.isfinite(v) else 0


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
    """The mission, fence and rally lists of ``n`` vehicles, and their transfers, under one firmware's ``rules``."""

    def __init__(self, n: int, limits: dict[int, int], home_at_0: bool, rules: MissionRules | None = None):
        self.stores: list[dict[int, list[Item]]] = [{t: [] for t in TYPES} for _ in range(n)]
        self.uploads: list[Upload | None] = [None] * n
        self.done: list[tuple[int, tuple[int, int], int] | None] = [None] * n  # (type, sender, count) last upload
        self.current = [0] * n  # the mission item being flown
        self.limits = limits
        self.home_at_0 = home_at_0  # ArduPilot: item 0 is home, the mission starts at 1
        self.rules = rules or mission_rules.Px4MissionRules
        self.changed: list[tuple[int, int]] = []  # (vehicle, mission type) stored since last read

    # --- replies are built here and sent by the caller -------------------------------------
    def handle(self, i: int, msg, mav, now: float) -> list:
        """The answers to one mission-protocol message from vehicle ``i``'s ground station."""
        t = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(getattr(msg, "mission_type", 0))
        rules = self.rules
        ack = mav.mission_ack_encode
        if t == "MISSION_COUNT":
            return self._count(i, msg, mav, mtype, src, now)
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._item(i, msg, mav, mtype, src, now)
        if t == "MISSION_REQUEST_LIST":
            if self.uploads[i] is not None:  # PX4: "Mission download request ignored, already active"
                return [] if rules.busy_download is None else [ack(*src, rules.busy_download, mtype)]
            if mtype not in TYPES:
                if rules.unknown_type_answer is not None:
                    return [ack(*src, rules.unknown_type_answer, mtype)]
                return [mav.mission_count_encode(*src, 0, mtype)]
            return [mav.mission_count_encode(*src, len(self.stores[i][mtype]), mtype)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if self.uploads[i] is not None and rules.busy_download is not None:
                return [ack(*src, rules.busy_download, mtype)]
            if mtype not in TYPES:
                answer = rules.download_unknown_type
                return [] if answer is None else [ack(*src, answer, mtype)]
            items = self.stores[i][mtype]
            if not 0 <= msg.seq < len(items):
                count_first, result = rules.download_out_of_range(mtype)
                count = [mav.mission_count_encode(*src, len(items), mtype)] if count_first else []
                return [*count, ack(*src, result, mtype)]
            return [self._encode(mav, src, items[msg.seq], as_int=t == "MISSION_REQUEST_INT")]
        if t == "MISSION_CLEAR_ALL":
            if mtype not in rules.clear_all_types:
                if mtype in TYPES or rules.unknown_type_answer is not None:
                    return [ack(*src, M.MAV_MISSION_UNSUPPORTED, mtype)]
                return [ack(*src, M.MAV_MISSION_ACCEPTED, mtype)]  # PX4: "not handled", acknowledged
            if self.uploads[i] is not None:
                return [] if rules.busy_clear is None else [ack(*src, rules.busy_clear, mtype)]
            for k in TYPES if mtype == ALL else (mtype,):
                self.stores[i][k] = []
                self.changed.append((i, k))
            self.current[i] = 0
            return [ack(*src, M.MAV_MISSION_ACCEPTED, mtype)]
        if t == "MISSION_SET_CURRENT":
            if 0 <= msg.seq < len(self.stores[i][MISSION]):
                self.current[i] = int(msg.seq)
            return [self.current_message(i, mav)]
        if t == "MISSION_ACK":
            up = self.uploads[i]
            if up is not None and up.mission_type == mtype and msg.type == M.MAV_MISSION_OPERATION_CANCELLED:
                self.uploads[i] = None  # the ground station gave up
        return []

    def _count(self, i, msg, mav, mtype, src, now) -> list:
        rules, ack = self.rules, mav.mission_ack_encode
        count = int(msg.count)
        up = self.uploads[i]
        if up is not None:
            what = rules.busy_count(up.src == src, len(up.items))
            if what == "again":
                return [mav.mission_request_int_encode(*src, 0, up.mission_type)]
            if what != "restart":
                result = M.MAV_MISSION_ERROR if what == "error" else M.MAV_MISSION_DENIED
                return [ack(*src, result, mtype)]
            self.uploads[i] = None
        answer = rules.count_answer(mtype, count, self.limits.get(mtype, 0))
        if answer is not None and answer != M.MAV_MISSION_ACCEPTED:
            return [ack(*src, answer, mtype)]
        if mtype in rules.in_place:  # ArduPilot: the list is cut to the new length at once
            self._store(i, mtype, self.stores[i][mtype][:count])
        if answer == M.MAV_MISSION_ACCEPTED:  # an empty upload
            if mtype in TYPES:
                self._store(i, mtype, [])
            return [ack(*src, M.MAV_MISSION_ACCEPTED, mtype)]
        self.uploads[i] = Upload(mtype, count, [], src, now, now)
        return [mav.mission_request_int_encode(*src, 0, mtype)]

    def _item(self, i, msg, mav, mtype, src, now) -> list:
        rules, ack = self.rules, mav.mission_ack_encode
        result = rules.convert(msg) if msg.get_type() == "MISSION_ITEM" else M.MAV_MISSION_ACCEPTED
        if result != M.MAV_MISSION_ACCEPTED:
            return [ack(*src, result, mtype)]  # ArduPilot: before anything else; the upload goes on
        up = self.uploads[i]
        if mtype not in TYPES:
            return [ack(*src, rules.unknown_type_item, mtype)]
        if up is None:
            done = self.done[i]
            if done is not None and done[:2] == (mtype, src) and msg.seq == done[2] - 1 and rules.ack_repeated_last:
                return [ack(*src, M.MAV_MISSION_ACCEPTED, mtype)]  # PX4: the last item again, its ACK lost
            return [ack(*src, rules.no_upload_item, mtype)]
        if up.mission_type != mtype:
            return [ack(*src, rules.wrong_type_item, mtype)]
        expected = len(up.items)
        if rules.other_sender_item is None and up.src != src:
            return []  # PX4: "partner id mismatch", no answer
        if msg.seq != expected:  # the sequence first, then the sender, then the contents
            return [] if rules.wrong_seq_item is None else [ack(*src, rules.wrong_seq_item, mtype)]
        if up.src != src:
            return [ack(*src, rules.other_sender_item, mtype)]
        item = item_from(msg)
        result = rules.check_item(item, mtype, msg.get_type() == "MISSION_ITEM_INT", up.count)
        if result != M.MAV_MISSION_ACCEPTED:
            self.uploads[i] = None
            return [ack(*src, result, mtype)]
        up.items.append(item)
        up.last = up.asked = now
        if mtype in rules.in_place:
            stored = self.stores[i][mtype]
            self._store(i, mtype, stored[:expected] + [item] + stored[expected + 1 :])
        if len(up.items) < up.count:
            return [mav.mission_request_int_encode(*src, len(up.items), mtype)]
        self.uploads[i] = None
        self.done[i] = (mtype, src, up.count)
        result = rules.check_list(up.items, mtype)
        if result != M.MAV_MISSION_ACCEPTED:
            return [ack(*src, result, mtype)]
        self._store(i, mtype, up.items)
        return [ack(*src, M.MAV_MISSION_ACCEPTED, mtype)]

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
        head = (*src, it.seq, it.frame, it.command, it.current, it.autocontinue, *p)
        if as_int:
            return mav.mission_item_int_encode(*head, _wire_int(it.x), _wire_int(it.y), it.z, it.mission_type)
        return mav.mission_item_encode(*head, it.lat, it.lon, it.z, it.mission_type)

    # --- what the autopilot reads -----------------------------------------------------------
    def first(self, i: int) -> int:
        """The first item to fly (ArduPilot skips home at 0)."""
        return 1 if self.home_at_0 and len(self.stores[i][MISSION]) > 1 else 0

    def mission(self, i: int) -> list[Item]:
        return self.stores[i][MISSION]

    def has_mission(self, i: int) -> bool:
        return len(self.mission(i)) > self.first(i) if self.home_at_0 else len(self.mission(i)) > 0

    def infeasible(self, i: int, landed: bool = False) -> str | None:
        """Why the firmware's feasibility check rejects vehicle ``i``'s mission (None: it may fly)."""
        return self.rules.infeasible(self.mission(i), landed)

    def current_message(self, i: int, mav):
        total = len(self.mission(i))
        state = M.MISSION_STATE_NO_MISSION if total == 0 else M.MISSION_STATE_ACTIVE
        if total and self.current[i] >= total:
            state = M.MISSION_STATE_COMPLETE
        return mav.mission_current_encode(min(self.current[i], max(total - 1, 0)), total, state)
