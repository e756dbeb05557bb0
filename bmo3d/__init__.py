"""bmo3d: a 3-D swarm simulator for Butterfly Mating Optimization.

The public API (each name is imported on first use, so ``import bmo3d`` stays light)::

    from bmo3d import BMOCfg, Swarm, load_mission, run_mission, MissionRun

- :class:`BMOCfg`, :class:`Swarm`: the algorithm alone on a field (``bmo3d optimize``).
- :func:`load_mission`, :class:`Mission`, :func:`run_mission`, :class:`MissionRun` (formerly
  ``Simulation``, still importable): missions in MuJoCo
  (``bmo3d run``); :class:`BmoInputError` is what bad input raises (its message names the key).
- :class:`MissionPlanner`, :func:`iterate`, :func:`barrier_filter`, :class:`BarrierCfg`, :class:`Fence`:
  the one planner and the one safety layer, shared by the simulator and the MAVLink bridge.
- ``__version__``: the installed package's version.

Subpackages: :mod:`bmo3d.fields` (signal fields), :mod:`bmo3d.sim` (the robots in MuJoCo),
:mod:`bmo3d.mavlink` (simulated vehicles and the bridge), :mod:`bmo3d.algorithm.bmo` (the algorithm's phases).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from bmo3d._lazy import lazy_exports

if TYPE_CHECKING:  # what type checkers see; at run time ``__getattr__`` imports each name when asked
    from bmo3d.algorithm.planner import BMOCfg, MissionPlanner, iterate
    from bmo3d.algorithm.swarm import Swarm
    from bmo3d.core.errors import BmoInputError
    from bmo3d.mission.run import MissionRun, run_mission

    Simulation = MissionRun
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.schema import Mission
    from bmo3d.safety.layer import BarrierCfg, Fence, barrier_filter

    __version__: str

#: public name -> the module that defines it
_EXPORTS = {
    "BMOCfg": "bmo3d.algorithm.planner",
    "MissionPlanner": "bmo3d.algorithm.planner",
    "iterate": "bmo3d.algorithm.planner",
    "Swarm": "bmo3d.algorithm.swarm",
    "load_mission": "bmo3d.mission.load",
    "Mission": "bmo3d.mission.schema",
    "run_mission": "bmo3d.mission.run",
    "MissionRun": "bmo3d.mission.run",
    "barrier_filter": "bmo3d.safety.layer",
    "BarrierCfg": "bmo3d.safety.layer",
    "Fence": "bmo3d.safety.layer",
    "BmoInputError": "bmo3d.core.errors",
}

__all__ = [
    "BMOCfg",
    "MissionPlanner",
    "iterate",
    "Swarm",
    "load_mission",
    "Mission",
    "run_mission",
    "MissionRun",
    "barrier_filter",
    "BarrierCfg",
    "Fence",
    "BmoInputError",
    "__version__",
]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bmo3d")
    except PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


_exported = lazy_exports(__name__, _EXPORTS)


def __getattr__(name: str):
    if name == "__version__":
        return _version()
    if name == "Simulation":  # MissionRun's earlier name, kept for scripts written against it
        return _exported("MissionRun")
    return _exported(name)
