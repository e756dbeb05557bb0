"""The parameters the simulated autopilots own (PX4's and ArduPilot's names, defaults and ranges), and
the check of a mission's ``[mavlink] vehicle_fence`` table against them. Plain data: the mission layer
validates with it and :mod:`bmo3d.mavlink.vehicles` serves it over PARAM_*."""

from __future__ import annotations

#: The parameters the emulator honours: name -> (default, min, max), from each autopilot's parameter
#: reference. The geofence is off by default, as on a fresh autopilot (PX4: distances 0; ArduPilot:
#: FENCE_ENABLE 0). FENCE_TYPE bits: 1 max altitude, 2 circle, 8 min altitude.
PARAMS = {
    "px4": {
        "COM_OF_LOSS_T": (1.0, 0.0, 60.0),
        "COM_OBL_RC_ACT": (0.0, 0.0, 7.0),
        "MIS_TAKEOFF_ALT": (2.5, 0.0, 1e4),
        "RTL_RETURN_ALT": (5.0, 0.0, 1e4),
        "NAV_DLL_ACT": (0.0, 0.0, 6.0),
        "COM_DISARM_LAND": (2.0, -1.0, 20.0),
        "GF_ACTION": (2.0, 0.0, 5.0),
        "GF_MAX_HOR_DIST": (0.0, 0.0, 1e4),
        "GF_MAX_VER_DIST": (0.0, 0.0, 1e4),
    },
    "ardupilot": {
        "RTL_ALT": (500.0, 30.0, 3e5),
        "FS_GCS_ENABLE": (0.0, 0.0, 7.0),
        "PILOT_TKOFF_ALT": (0.0, 0.0, 1e5),
        "WPNAV_SPEED": (500.0, 20.0, 2000.0),
        "FENCE_ENABLE": (0.0, 0.0, 1.0),
        "FENCE_TYPE": (7.0, 0.0, 15.0),
        "FENCE_ACTION": (1.0, 0.0, 5.0),
        "FENCE_RADIUS": (300.0, 30.0, 1e4),
        "FENCE_ALT_MAX": (100.0, 10.0, 1e3),
        "FENCE_ALT_MIN": (-10.0, -100.0, 100.0),
    },
}
FENCE_PARAMS = (
    "GF_ACTION",
    "GF_MAX_HOR_DIST",
    "GF_MAX_VER_DIST",
    "FENCE_ENABLE",
    "FENCE_TYPE",
    "FENCE_ACTION",
    "FENCE_RADIUS",
    "FENCE_ALT_MAX",
    "FENCE_ALT_MIN",
)


def default_params(autopilot: str) -> dict[str, float]:
    """The parameters the emulator honours (readable and writable over PARAM_*)."""
    return {name: d for name, (d, _, _) in PARAMS[autopilot].items()}


def param_problem(autopilot: str, name: str, value) -> str | None:
    """Why ``value`` cannot be parameter ``name`` of ``autopilot`` (None when it can)."""
    table = PARAMS[autopilot]
    if name not in table:
        return f"not a {autopilot} parameter of the simulated vehicles (known: {', '.join(table)})"
    _, lo, hi = table[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        return f"expected a number in [{lo:g}, {hi:g}], got {value!r}"
    return None


def param_owner(name: str) -> str:
    """The autopilot that has parameter ``name`` (the first in :data:`PARAMS` when none has it)."""
    return next((autopilot for autopilot, table in PARAMS.items() if name in table), next(iter(PARAMS)))


def check_fence_params(params: dict) -> None:
    """Raise ``ValueError("vehicle_fence.NAME: ...")`` unless every entry is a fence parameter in range."""
    for name, value in params.items():
        if name not in FENCE_PARAMS:
            raise ValueError(f"vehicle_fence.{name}: unknown key; expected one of {', '.join(FENCE_PARAMS)}")
        problem = param_problem(param_owner(name), name, value)
        if problem:
            raise ValueError(f"vehicle_fence.{name}: {problem}")
