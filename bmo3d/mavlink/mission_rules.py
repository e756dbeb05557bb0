"""What each firmware accepts in the MAVLink mission protocol, and the MAV_MISSION_RESULT it answers otherwise.

One class per autopilot, each method one decision of the firmware's own code, read from:

- PX4: ``src/modules/mavlink/mavlink_mission.cpp`` (``handle_mission_count``, ``handle_mission_item_both``,
  ``parse_mavlink_mission_item``) and ``navigator/MissionFeasibility/FeasibilityChecker.cpp``. PX4 checks
  frame and command at upload, never the numbers: a NaN or out-of-range position is stored, and the
  feasibility check then rejects the mission ("Mission rejected"), so AUTO is refused.
- ArduPilot: ``GCS_MAVLink/GCS_Common.cpp`` (``handle_mission_item``), ``MissionItemProtocol.cpp``,
  ``MissionItemProtocol_Waypoints/_Fence/_Rally.cpp``, ``AP_Mission::mavlink_int_to_mission_cmd`` and
  ``sanity_check_params``, ``AC_PolyFence_loader::validate_fence``. Every item is checked as it arrives.

:class:`~bmo3d.mavlink.missions.Missions` asks these; the :class:`~bmo3d.mavlink.profiles.Profile` of each
autopilot names its rules (``mission_rules``).
"""

from __future__ import annotations

import math

from bmo3d.mavlink._pymavlink import mavlink as M

MISSION, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
TYPES = (MISSION, FENCE, RALLY)
ACCEPTED = M.MAV_MISSION_ACCEPTED
_PARAM_ERRORS = (
    M.MAV_MISSION_INVALID_PARAM1,
    M.MAV_MISSION_INVALID_PARAM2,
    M.MAV_MISSION_INVALID_PARAM3,
    M.MAV_MISSION_INVALID_PARAM4,
)


def _cmds(*names: str) -> frozenset[int]:
    """The MAV_CMD numbers of ``names`` this pymavlink dialect knows."""
    return frozenset(getattr(M, "MAV_CMD_" + n) for n in names if hasattr(M, "MAV_CMD_" + n))


_POLYGONS = _cmds("NAV_FENCE_POLYGON_VERTEX_INCLUSION", "NAV_FENCE_POLYGON_VERTEX_EXCLUSION")
_CIRCLES = _cmds("NAV_FENCE_CIRCLE_INCLUSION", "NAV_FENCE_CIRCLE_EXCLUSION")
FENCE_COMMANDS = _POLYGONS | _CIRCLES | _cmds("NAV_FENCE_RETURN_POINT")
RALLY_COMMANDS = _cmds("NAV_RALLY_POINT")
GLOBAL_FRAMES = frozenset(
    {
        M.MAV_FRAME_GLOBAL,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_FRAME_GLOBAL_INT,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
RELATIVE_FRAMES = GLOBAL_FRAMES - {M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT}
#: Commands "here" when their latitude and longitude are 0 (both autopilots take the current position).
HERE_AT_ZERO = _cmds("NAV_TAKEOFF", "NAV_LAND", "NAV_RETURN_TO_LAUNCH")
#: Commands AUTO flies to their position.
FLOWN = _cmds("NAV_WAYPOINT", "NAV_LOITER_TIME", "NAV_LOITER_UNLIM", "NAV_LAND", "NAV_TAKEOFF")


def _lat_ok(x: float) -> bool:
    return math.isfinite(x) and abs(x) <= 900_000_000


def _lon_ok(y: float) -> bool:
    return math.isfinite(y) and abs(y) <= 1_800_000_000


class Px4MissionRules:
    """PX4 1.15's mission manager (``mavlink_mission.cpp``)."""

    #: parse_mavlink_mission_item: the commands of a global frame, and of MAV_FRAME_MISSION (no position).
    GLOBAL_COMMANDS = _cmds(
        "NAV_WAYPOINT",
        "NAV_LOITER_UNLIM",
        "NAV_LOITER_TIME",
        "NAV_LAND",
        "NAV_TAKEOFF",
        "NAV_LOITER_TO_ALT",
        "NAV_ROI",
        "DO_SET_ROI",
        "DO_SET_ROI_LOCATION",
        "NAV_VTOL_TAKEOFF",
        "NAV_VTOL_LAND",
        "CONDITION_GATE",
        "NAV_FENCE_RETURN_POINT",
        "NAV_FENCE_POLYGON_VERTEX_INCLUSION",
        "NAV_FENCE_POLYGON_VERTEX_EXCLUSION",
        "NAV_FENCE_CIRCLE_INCLUSION",
        "NAV_FENCE_CIRCLE_EXCLUSION",
        "NAV_RALLY_POINT",
    )
    MISSION_FRAME_COMMANDS = _cmds(
        "DO_JUMP",
        "NAV_ROI",
        "DO_SET_ROI",
        "DO_WINCH",
        "DO_GRIPPER",
        "DO_CHANGE_SPEED",
        "DO_SET_HOME",
        "DO_LAND_START",
        "DO_TRIGGER_CONTROL",
        "DO_DIGICAM_CONTROL",
        "DO_MOUNT_CONFIGURE",
        "DO_MOUNT_CONTROL",
        "DO_GIMBAL_MANAGER_PITCHYAW",
        "SET_CAMERA_FOCUS",
        "DO_GIMBAL_MANAGER_CONFIGURE",
        "IMAGE_START_CAPTURE",
        "IMAGE_STOP_CAPTURE",
        "VIDEO_START_CAPTURE",
        "VIDEO_STOP_CAPTURE",
        "DO_CONTROL_VIDEO",
        "DO_SET_CAM_TRIGG_DIST",
        "OBLIQUE_SURVEY",
        "DO_SET_CAM_TRIGG_INTERVAL",
        "SET_CAMERA_MODE",
        "SET_CAMERA_SOURCE",
        "DO_VTOL_TRANSITION",
        "NAV_DELAY",
        "NAV_RETURN_TO_LAUNCH",
        "DO_SET_ROI_WPNEXT_OFFSET",
        "DO_SET_ROI_NONE",
        "CONDITION_DELAY",
        "CONDITION_DISTANCE",
        "DO_SET_ACTUATOR",
    )
    #: FeasibilityChecker::checkMissionItemValidity: the commands a mission may hold (others: "Mission rejected").
    FEASIBLE = _cmds(
        "NAV_WAYPOINT",
        "NAV_LOITER_UNLIM",
        "NAV_LOITER_TIME",
        "NAV_RETURN_TO_LAUNCH",
        "NAV_LAND",
        "NAV_TAKEOFF",
        "NAV_LOITER_TO_ALT",
        "NAV_VTOL_TAKEOFF",
        "NAV_VTOL_LAND",
        "NAV_DELAY",
        "CONDITION_GATE",
        "DO_WINCH",
        "DO_GRIPPER",
        "DO_JUMP",
        "DO_CHANGE_SPEED",
        "DO_SET_HOME",
        "DO_SET_SERVO",
        "DO_LAND_START",
        "DO_TRIGGER_CONTROL",
        "DO_DIGICAM_CONTROL",
        "IMAGE_START_CAPTURE",
        "IMAGE_STOP_CAPTURE",
        "VIDEO_START_CAPTURE",
        "VIDEO_STOP_CAPTURE",
        "DO_CONTROL_VIDEO",
        "DO_MOUNT_CONFIGURE",
        "DO_MOUNT_CONTROL",
        "DO_GIMBAL_MANAGER_PITCHYAW",
        "DO_GIMBAL_MANAGER_CONFIGURE",
        "DO_SET_ROI",
        "DO_SET_ROI_LOCATION",
        "DO_SET_ROI_WPNEXT_OFFSET",
        "DO_SET_ROI_NONE",
        "DO_SET_CAM_TRIGG_DIST",
        "OBLIQUE_SURVEY",
        "DO_SET_CAM_TRIGG_INTERVAL",
        "SET_CAMERA_MODE",
        "SET_CAMERA_ZOOM",
        "SET_CAMERA_FOCUS",
        "DO_VTOL_TRANSITION",
    )
    _INT_FRAMES = frozenset({M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
    _FLOAT_FRAMES = frozenset({M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT})
    _ROI = _cmds("NAV_ROI", "DO_SET_ROI")

    unknown_type_answer = None  # MISSION_REQUEST_LIST of an unknown type: MISSION_COUNT 0, no ACK
    clear_all_types = frozenset({*TYPES, M.MAV_MISSION_TYPE_ALL})
    in_place = frozenset()  # every upload goes to the inactive storage, switched in at the end

    @staticmethod
    def count_answer(mtype: int, count: int, limit: int) -> int | None:
        """MISSION_COUNT: the ACK to send, or None to start asking for items."""
        if mtype not in TYPES:  # MAX_COUNT has no entry: 0 items fit; an empty upload is acknowledged
            return ACCEPTED if count == 0 else M.MAV_MISSION_NO_SPACE
        if count > limit:
            return M.MAV_MISSION_NO_SPACE
        return ACCEPTED if count == 0 else None

    @staticmethod
    def busy_count(same_sender: bool, received: int) -> str:
        """MISSION_COUNT during an upload: "again" (ask for item 0 again), "restart" or an ACK result."""
        return "again" if same_sender and received == 0 else "error"

    no_upload_item = M.MAV_MISSION_ERROR  # "IGN MISSION_ITEM: No transfer"
    wrong_type_item = M.MAV_MISSION_ERROR  # "Unexpected mission type"
    unknown_type_item = M.MAV_MISSION_ERROR  # no transfer of that type
    other_sender_item = None  # "REJ. MIS ITEM: partner id mismatch": no ACK
    wrong_seq_item = None  # "Item sequence not expected, ignore item"

    @staticmethod
    def download_out_of_range(mtype: int) -> tuple[bool, int]:
        """A request for an item not stored: (a MISSION_COUNT first?, the ACK's result)."""
        return False, M.MAV_MISSION_ERROR  # "Req. WP was unexpected"

    download_unknown_type = None  # "Unexpected mission type": ignored
    busy_download = None  # during an upload: "Mission download request ignored, already active"
    busy_clear = None  # during an upload: "IGN CLEAR CMD: Busy"
    ack_repeated_last = True  # the last item again after the upload: its ACCEPTED again (the ACK was lost)

    @classmethod
    def convert(cls, msg) -> int:
        """MISSION_ITEM (float degrees) before its checks: PX4 takes any number."""
        return ACCEPTED

    @classmethod
    def check_item(cls, item, mtype: int, as_int: bool, count: int) -> int:
        """One item of an upload of ``count`` items of ``mtype``: its MAV_MISSION_RESULT."""
        frame, cmd = item.frame, item.command
        if frame in cls._FLOAT_FRAMES or (as_int and frame in cls._INT_FRAMES):
            if cmd not in cls.GLOBAL_COMMANDS:
                return M.MAV_MISSION_UNSUPPORTED
            if cmd in cls._ROI and int(_finite_or(item.params[0], -1)) not in (M.MAV_ROI_NONE, M.MAV_ROI_LOCATION):
                return M.MAV_MISSION_INVALID_PARAM1
        elif frame == M.MAV_FRAME_MISSION:
            if cmd not in cls.MISSION_FRAME_COMMANDS:
                return M.MAV_MISSION_UNSUPPORTED
            roi_modes = (M.MAV_ROI_NONE, M.MAV_ROI_WPNEXT, M.MAV_ROI_WPINDEX)
            if cmd in cls._ROI and int(_finite_or(item.params[0], -1)) not in roi_modes:
                return M.MAV_MISSION_INVALID_PARAM1
        else:
            return M.MAV_MISSION_UNSUPPORTED_FRAME
        if mtype == MISSION and cmd in FENCE_COMMANDS | RALLY_COMMANDS:
            return M.MAV_MISSION_ERROR  # "hardening against wrong client implementations"
        if mtype == FENCE and cmd in _POLYGONS and int(_finite_or(item.params[0] + 0.5, 0)) < 3:
            return M.MAV_MISSION_ERROR  # "Fence: too few vertices"
        return ACCEPTED

    @staticmethod
    def check_list(items: list, mtype: int) -> int:
        """The whole upload, once every item came: PX4 stores what it got."""
        return ACCEPTED

    @classmethod
    def infeasible(cls, items: list, landed: bool = False) -> str | None:
        """Why PX4's feasibility check rejects the stored mission (None: it flies)."""
        for k, it in enumerate(items):
            if it.command not in cls.FEASIBLE:
                return f"Mission rejected: item {k + 1}: unsupported cmd: {it.command}"
            if it.command == M.MAV_CMD_DO_SET_SERVO and not (0 <= it.params[0] <= 5 and abs(it.params[1]) <= 2000):
                return f"Mission rejected: item {k + 1}: actuator out of bounds"
            if k == 0 and it.command == M.MAV_CMD_NAV_LAND and landed:
                return "Mission rejected: starts with landing"
            if it.frame == M.MAV_FRAME_MISSION or it.command not in FLOWN:
                continue
            here = it.x == 0 and it.y == 0 and it.command in HERE_AT_ZERO
            if not here and not (_lat_ok(it.x) and _lon_ok(it.y) and (it.x, it.y) != (0, 0)):
                return f"Mission rejected: item {k + 1}: first waypoint too far away"
        return None


class ArduPilotMissionRules:
    """ArduPilot 4.5's mission item protocols (``MissionItemProtocol*.cpp``, ``AP_Mission``)."""

    #: AP_Mission::mavlink_int_to_mission_cmd: every command it converts (the rest: UNSUPPORTED).
    COMMANDS = _cmds(
        "NAV_WAYPOINT",
        "NAV_LOITER_UNLIM",
        "NAV_LOITER_TURNS",
        "NAV_LOITER_TIME",
        "NAV_RETURN_TO_LAUNCH",
        "NAV_LAND",
        "NAV_TAKEOFF",
        "NAV_CONTINUE_AND_CHANGE_ALT",
        "NAV_LOITER_TO_ALT",
        "NAV_SPLINE_WAYPOINT",
        "NAV_GUIDED_ENABLE",
        "NAV_DELAY",
        "CONDITION_DELAY",
        "CONDITION_DISTANCE",
        "CONDITION_YAW",
        "DO_JUMP",
        "DO_CHANGE_SPEED",
        "DO_SET_HOME",
        "DO_SET_RELAY",
        "DO_REPEAT_RELAY",
        "DO_SET_SERVO",
        "DO_REPEAT_SERVO",
        "DO_LAND_START",
        "DO_GO_AROUND",
        "DO_SET_ROI",
        "DO_DIGICAM_CONFIGURE",
        "DO_DIGICAM_CONTROL",
        "DO_MOUNT_CONTROL",
        "DO_SET_CAM_TRIGG_DIST",
        "DO_FENCE_ENABLE",
        "DO_AUX_FUNCTION",
        "DO_PARACHUTE",
        "DO_INVERTED_FLIGHT",
        "DO_GRIPPER",
        "DO_GUIDED_LIMITS",
        "DO_AUTOTUNE_ENABLE",
        "NAV_ALTITUDE_WAIT",
        "NAV_VTOL_TAKEOFF",
        "NAV_VTOL_LAND",
        "DO_VTOL_TRANSITION",
        "DO_SET_REVERSE",
        "DO_ENGINE_CONTROL",
        "NAV_PAYLOAD_PLACE",
        "NAV_SET_YAW_SPEED",
        "DO_WINCH",
        "DO_SET_RESUME_REPEAT_DIST",
        "DO_SPRAYER",
        "DO_SEND_SCRIPT_MESSAGE",
        "NAV_SCRIPT_TIME",
        "NAV_ATTITUDE_TIME",
        "DO_PAUSE_CONTINUE",
        "DO_GIMBAL_MANAGER_PITCHYAW",
        "IMAGE_START_CAPTURE",
        "IMAGE_STOP_CAPTURE",
    )
    #: AP_Mission::stored_in_location: the commands whose x, y, z are a location (checked, framed).
    LOCATED = _cmds(
        "NAV_WAYPOINT",
        "NAV_LOITER_UNLIM",
        "NAV_LOITER_TURNS",
        "NAV_LOITER_TIME",
        "NAV_LAND",
        "NAV_TAKEOFF",
        "NAV_CONTINUE_AND_CHANGE_ALT",
        "NAV_LOITER_TO_ALT",
        "NAV_SPLINE_WAYPOINT",
        "NAV_GUIDED_ENABLE",
        "DO_SET_HOME",
        "DO_LAND_START",
        "DO_GO_AROUND",
        "DO_SET_ROI",
        "NAV_VTOL_TAKEOFF",
        "NAV_VTOL_LAND",
        "NAV_PAYLOAD_PLACE",
    )
    #: sanity_check_params: param 4 (yaw) may be NaN for these.
    _NAN_P4 = _cmds("NAV_WAYPOINT", "NAV_LAND", "NAV_TAKEOFF", "NAV_VTOL_TAKEOFF")
    #: convert_MISSION_ITEM_to_MISSION_ITEM_INT: x and y are not degrees for these.
    _XY_NOT_DEGREES = _cmds(
        "DO_DIGICAM_CONTROL", "DO_DIGICAM_CONFIGURE", "NAV_ATTITUDE_TIME", "DO_GIMBAL_MANAGER_PITCHYAW"
    )
    _LOCATION_FRAMES = GLOBAL_FRAMES | {M.MAV_FRAME_MISSION}
    LOCATION_ALT_MAX_M = 83000.0

    unknown_type_answer = M.MAV_MISSION_UNSUPPORTED  # get_prot_for_mission_type gives none
    clear_all_types = frozenset(TYPES)  # MAV_MISSION_TYPE_ALL has no protocol either
    in_place = frozenset({MISSION, RALLY})  # truncated at MISSION_COUNT, written item by item

    @staticmethod
    def count_answer(mtype: int, count: int, limit: int) -> int | None:
        if mtype not in TYPES:
            return M.MAV_MISSION_UNSUPPORTED
        if count > limit:
            return M.MAV_MISSION_NO_SPACE
        return ACCEPTED if count == 0 else None

    @staticmethod
    def busy_count(same_sender: bool, received: int) -> str:
        return "restart" if same_sender else "denied"

    no_upload_item = M.MAV_MISSION_ERROR  # GCS_Common: "!prot->receiving"
    wrong_type_item = M.MAV_MISSION_ERROR  # that type's protocol is not receiving
    unknown_type_item = M.MAV_MISSION_UNSUPPORTED
    other_sender_item = M.MAV_MISSION_DENIED  # the upload goes on
    wrong_seq_item = M.MAV_MISSION_INVALID_SEQUENCE  # the upload goes on

    @staticmethod
    def download_out_of_range(mtype: int) -> tuple[bool, int]:
        if mtype == MISSION:  # MissionItemProtocol_Waypoints: a MISSION_COUNT "to educate the GCS", then ERROR
            return True, M.MAV_MISSION_ERROR
        return False, M.MAV_MISSION_INVALID_SEQUENCE  # the fence and rally protocols

    download_unknown_type = M.MAV_MISSION_UNSUPPORTED
    busy_download = M.MAV_MISSION_DENIED  # "someone is uploading a mission; reject fetching of points"
    busy_clear = M.MAV_MISSION_ERROR
    ack_repeated_last = False

    @classmethod
    def convert(cls, msg) -> int:
        """convert_MISSION_ITEM_to_MISSION_ITEM_INT: a float item's latitude and longitude, first of all."""
        if int(msg.command) in cls._XY_NOT_DEGREES:
            return ACCEPTED
        if not (math.isfinite(msg.x) and abs(msg.x) <= 90):
            return M.MAV_MISSION_INVALID_PARAM5_X
        if not (math.isfinite(msg.y) and abs(msg.y) <= 180):
            return M.MAV_MISSION_INVALID_PARAM6_Y
        return ACCEPTED

    @classmethod
    def check_item(cls, item, mtype: int, as_int: bool, count: int) -> int:
        if mtype == FENCE:
            return cls._fence_item(item)
        if mtype == RALLY:
            return cls._rally_item(item)
        cmd = item.command
        for k, v in enumerate(item.params):  # sanity_check_params
            if math.isinf(v) or (math.isnan(v) and not (k == 3 and cmd in cls._NAN_P4)):
                return _PARAM_ERRORS[k]
        if cmd == 0:
            return M.MAV_MISSION_INVALID  # reserved for 16-bit command ids
        if cmd not in cls.COMMANDS:
            return M.MAV_MISSION_UNSUPPORTED
        if cmd in cls.LOCATED:
            if not _lat_ok(item.x):
                return M.MAV_MISSION_INVALID_PARAM5_X
            if not _lon_ok(item.y):
                return M.MAV_MISSION_INVALID_PARAM6_Y
            if math.isnan(item.z) or abs(item.z) >= cls.LOCATION_ALT_MAX_M:
                return M.MAV_MISSION_INVALID_PARAM7
            if item.frame not in cls._LOCATION_FRAMES:
                return M.MAV_MISSION_UNSUPPORTED_FRAME
        if cmd == M.MAV_CMD_DO_JUMP:  # MissionItemProtocol_Waypoints: a jump to 0 or past the upload
            target = int(item.params[0])
            if target == 0 or target >= count:
                return M.MAV_MISSION_ERROR
        return ACCEPTED

    @staticmethod
    def _fence_item(item) -> int:  # convert_MISSION_ITEM_INT_to_AC_PolyFenceItem
        if item.frame not in GLOBAL_FRAMES:
            return M.MAV_MISSION_UNSUPPORTED_FRAME
        p1 = item.params[0]
        if not math.isfinite(p1):
            return M.MAV_MISSION_INVALID_PARAM1
        if item.command in _POLYGONS and not 0 <= p1 <= 255:
            return M.MAV_MISSION_INVALID_PARAM1
        if item.command not in FENCE_COMMANDS:
            return M.MAV_MISSION_UNSUPPORTED
        return ACCEPTED

    @staticmethod
    def _rally_item(item) -> int:  # convert_MISSION_ITEM_INT_to_RallyLocation
        if item.command not in RALLY_COMMANDS:
            return M.MAV_MISSION_UNSUPPORTED
        if item.frame not in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            return M.MAV_MISSION_UNSUPPORTED_FRAME
        if not _lat_ok(item.x):
            return M.MAV_MISSION_INVALID_PARAM5_X
        if not _lon_ok(item.y):
            return M.MAV_MISSION_INVALID_PARAM6_Y
        if item.z < -32768 or item.z > 32767:  # NaN passes, as in the firmware
            return M.MAV_MISSION_INVALID_PARAM7
        return ACCEPTED

    @staticmethod
    def check_list(items: list, mtype: int) -> int:
        """AC_PolyFence_loader::validate_fence on a fence upload (MAV_MISSION_ERROR when it fails)."""
        if mtype != FENCE:
            return ACCEPTED
        left, want, kind, returns = 0, 0, None, 0
        for it in items:
            if it.command in _POLYGONS:
                n = int(it.params[0])
                if n < 3:
                    return M.MAV_MISSION_ERROR  # "Invalid vertex count"
                if left == 0:
                    left, want, kind = n, n, it.command
                elif it.command != kind or n != want:
                    return M.MAV_MISSION_ERROR  # "Received incorrect vertex type" / "Unexpected vertex count"
                left -= 1
            elif left:
                return M.MAV_MISSION_ERROR  # "Received incorrect type"
            elif it.command in _CIRCLES and not it.params[0] > 0:
                return M.MAV_MISSION_ERROR  # "Non-positive circle radius"
            elif it.command == M.MAV_CMD_NAV_FENCE_RETURN_POINT:
                returns += 1
                if returns > 1:
                    return M.MAV_MISSION_ERROR  # "Multiple return points"
            if not (_lat_ok(it.x) and _lon_ok(it.y)):
                return M.MAV_MISSION_ERROR  # "Bad lat or lon"
        return M.MAV_MISSION_ERROR if left else ACCEPTED  # "Incorrect item count"

    @staticmethod
    def infeasible(items: list, landed: bool = False) -> str | None:
        return None  # every stored item passed its checks on upload


def _finite_or(v: float, default: float) -> float:
    return v if math.isfinite(v) else default


MissionRules = type[Px4MissionRules] | type[ArduPilotMissionRules]
