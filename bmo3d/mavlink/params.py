"""The parameter protocol of the simulated vehicles: PARAM_REQUEST_LIST / _READ / PARAM_SET, typed.

Each parameter the simulator owns (:data:`bmo3d.mission.autopilot_params.PARAMS`) has the MAV_PARAM_TYPE of
the firmware. The autopilots put values on the wire differently (``Profile.param_encoding``): PX4
copies an integer's bytes into the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE) and
refuses a PARAM_SET whose type is not the parameter's ("[pm] param types mismatch", no PARAM_VALUE);
ArduPilot casts (PARAM_ENCODE_C_CAST), takes any type and ignores NaN and infinity without an answer.
"""

from __future__ import annotations

import math
import struct

from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.streams import SR_PARAMS

_I32, _F32, _I8, _I16 = M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32, M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_INT16
#: The firmware's type of each parameter (PX4 parameter metadata, ArduPilot AP_Param declarations).
TYPES = {
    "px4": {
        "COM_OF_LOSS_T": _F32,
        "COM_OBL_RC_ACT": _I32,
        "MIS_TAKEOFF_ALT": _F32,
        "RTL_RETURN_ALT": _F32,
        "NAV_DLL_ACT": _I32,
        "COM_DISARM_LAND": _F32,
        "GF_ACTION": _I32,
        "GF_MAX_HOR_DIST": _F32,
        "GF_MAX_VER_DIST": _F32,
    },
    "ardupilot": {
        "RTL_ALT": _I32,
        "FS_GCS_ENABLE": _I8,
        "PILOT_TKOFF_ALT": _F32,
        "WPNAV_SPEED": _F32,
        "FENCE_ENABLE": _I8,
        "FENCE_TYPE": _I8,
        "FENCE_ACTION": _I8,
        "FENCE_RADIUS": _F32,
        "FENCE_ALT_MAX": _F32,
        "FENCE_ALT_MIN": _F32,
        **{name: _I16 for name in SR_PARAMS},
    },
}
INTEGER_TYPES = {
    M.MAV_PARAM_TYPE_UINT8,
    M.MAV_PARAM_TYPE_INT8,
    M.MAV_PARAM_TYPE_UINT16,
    M.MAV_PARAM_TYPE_INT16,
    M.MAV_PARAM_TYPE_UINT32,
    M.MAV_PARAM_TYPE_INT32,
}


def to_wire(value: float, ptype: int, bytewise: bool) -> float:
    """The PARAM_VALUE float that carries ``value`` of type ``ptype``."""
    if bytewise and ptype in INTEGER_TYPES:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def from_wire(wire: float, ptype: int, bytewise: bool) -> float:
    """The value a PARAM_SET float carries (NaN where it carries none)."""
    if bytewise and ptype in INTEGER_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", wire))[0])
    return float(wire)


def decode_set(autopilot: str, name: str, wire: float, wire_type: int, bytewise: bool) -> tuple[float | None, str]:
    """What a PARAM_SET of ``name`` asks, as the firmware reads it: (value or None, why refused)."""
    ptype = TYPES[autopilot][name]
    if bytewise:  # PX4: the type must match, INT32 for integers and REAL32 for floats
        want = _I32 if ptype in INTEGER_TYPES else _F32
        if wire_type != want:
            return None, f"[pm] param types mismatch param: {name}"
        return from_wire(wire, ptype, True), ""
    if not math.isfinite(wire):  # ArduPilot: NaN and inf are dropped
        return None, ""
    return (float(int(wire)) if ptype in INTEGER_TYPES else float(wire)), ""
