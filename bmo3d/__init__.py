"""bmo3d: a 3-D swarm simulator for Butterfly Mating Optimization.

The public API (imported on first use, so ``import bmo3d`` stays light)::

    from bmo3d import BMOConfig, Swarm, load_mission, run_mission, Simulation

- :class:`BMOConfig`, :class:`Swarm`: the algorithm alone on a field (``bmo3d optimize``).
- :func:`load_mission`, :func:`run_mission`, :class:`Simulation`: missions in MuJoCo (``bmo3d run``).
- :class:`MissionPlanner`, :func:`barrier_filter`: the one planner and the one safety layer, shared
  by the simulator and the MAVLink bridge.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "BMOConfig": "bmo3d.planner",
    "MissionPlanner": "bmo3d.planner",
    "iterate": "bmo3d.planner",
    "Swarm": "bmo3d.swarm",
    "load_mission": "bmo3d.mission",
    "Mission": "bmo3d.mission",
    "run_mission": "bmo3d.mission_run",
    "Simulation": "bmo3d.mission_run",
    "barrier_filter": "bmo3d.safety",
    "BarrierCfg": "bmo3d.safety",
    "Fence": "bmo3d.safety",
}

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("bmo3d")
        except PackageNotFoundError:
            return "0+unknown"
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'bmo3d' has no attribute {name!r}")
