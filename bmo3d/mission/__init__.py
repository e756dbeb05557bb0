"""The mission layer: mission files (:mod:`~bmo3d.mission.schema`, loaded by :mod:`~bmo3d.mission.load`),
their field types (:mod:`~bmo3d.mission.fields`, :mod:`~bmo3d.mission.field_types`), a mission's world
and planner (:mod:`~bmo3d.mission.world`), the mission loop (:mod:`~bmo3d.mission.run`), its output and
plots, and the ship-detection application (:mod:`~bmo3d.mission.ships_detect`).

Importing the package, :mod:`~bmo3d.mission.load` or :mod:`~bmo3d.mission.world` loads neither MuJoCo
nor pymavlink: a mission can be loaded and its planner built without the physics.
"""

from typing import TYPE_CHECKING

from bmo3d._lazy import lazy_exports

if TYPE_CHECKING:
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun, run_mission
    from bmo3d.mission.schema import Mission
    from bmo3d.mission.world import mission_planner

_EXPORTS = {
    "load_mission": "bmo3d.mission.load",
    "Mission": "bmo3d.mission.schema",
    "MissionRun": "bmo3d.mission.run",
    "run_mission": "bmo3d.mission.run",
    "mission_planner": "bmo3d.mission.world",
}
__all__ = ["Mission", "MissionRun", "load_mission", "mission_planner", "run_mission"]
__getattr__ = lazy_exports(__name__, _EXPORTS)
