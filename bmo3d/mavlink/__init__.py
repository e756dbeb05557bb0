"""MAVLink both ways: simulated vehicles that speak it, and a bridge that flies BMO on real ones.

- :class:`Emulator` runs a :class:`VehicleBackend` (the MuJoCo world) as N MAVLink 2 systems that
  behave like PX4 or ArduPilot where an off-board planner can tell.
- :class:`Bridge` flies the BMO planner (:mod:`bmo3d.algorithm.planner`) on vehicles over MAVLink, with the
  safety layer (:mod:`bmo3d.safety.layer`) between the planner and the wire.

Importing this package sets ``MAVLINK20=1`` (unless pymavlink's mavutil is already loaded).
"""

from typing import TYPE_CHECKING

from bmo3d._lazy import lazy_exports
from bmo3d.mavlink._pymavlink import mavlink  # first: sets MAVLINK20 before pymavlink loads

if TYPE_CHECKING:  # at run time each name is imported on first use (the MuJoCo backend only when asked)
    from bmo3d.mavlink.backend import KinematicBackend, VehicleBackend, WorldBackend
    from bmo3d.mavlink.bridge import Bridge
    from bmo3d.mavlink.emulator import DEFAULT_ORIGIN, Emulator, EmulatorCfg
    from bmo3d.mavlink.link import Endpoint, Link, load_signing_key
    from bmo3d.mavlink.profiles import Mode, Profile

_EXPORTS = {
    "Bridge": "bmo3d.mavlink.bridge",
    "KinematicBackend": "bmo3d.mavlink.backend",
    "VehicleBackend": "bmo3d.mavlink.backend",
    "WorldBackend": "bmo3d.mavlink.backend",
    "DEFAULT_ORIGIN": "bmo3d.mavlink.emulator",
    "Emulator": "bmo3d.mavlink.emulator",
    "EmulatorCfg": "bmo3d.mavlink.emulator",
    "Endpoint": "bmo3d.mavlink.link",
    "Link": "bmo3d.mavlink.link",
    "load_signing_key": "bmo3d.mavlink.link",
    "Mode": "bmo3d.mavlink.profiles",
    "Profile": "bmo3d.mavlink.profiles",
}
__all__ = [
    "Bridge",
    "DEFAULT_ORIGIN",
    "Emulator",
    "EmulatorCfg",
    "Endpoint",
    "KinematicBackend",
    "Link",
    "Mode",
    "Profile",
    "VehicleBackend",
    "WorldBackend",
    "load_signing_key",
    "mavlink",
]
__getattr__ = lazy_exports(__name__, _EXPORTS)
