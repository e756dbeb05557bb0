"""MuJoCo simulation of the swarm's robots: scenes, dynamics, controllers and the World interface.

    world = build_world("quadrotor", n, initial_positions, arena=ArenaSpec.paper(...),
                        sources=[SourceMarker(pos=(x, y, z))], seed=0)
    world.set_targets(targets)          # (N, 3) world waypoints
    world.step(k)                       # k physics steps of world.dt (4 ms), controllers before each

Conventions: world ENU, +z up, SI units, quaternions w first, arrays batch-first ``(N, ...)``.
Robot ``i`` of ``n``'s elements are named ``robot_prefix(i, n) + name_in_its_MJCF`` (``"g0/r3/quadrotor"``;
robots are attached in groups of 32, and above 1 024 robots the groups through merged specs named
``m<level>_<k>/``, which keeps the attaching O(N log N)).

- Quadrotors start on the ground unless given a z above their resting height (0.12 m); a target above
  the ground powers the motors (``takeoff(alt)`` targets straight up). Disabled: motors off, it falls.
- Waterbots and Bflybots ignore z: they float at ``waterbot.waterline_z`` / stand on the floor.
- Targets closer than ``MIN_SEPARATION[kind]`` are spread apart (``world.targets_adjusted``), and the
  safety layer (:mod:`bmo3d.safety.layer`, barrier certificates) sits between the targets and every
  controller: robots never come closer than that separation and stay inside the ``fence``
  (``build_world(..., safety=False)`` flies without it, as an autopilot in offboard mode does).
- ``count_collisions()`` is the number of robot pairs whose geoms touch after the latest step (MuJoCo
  contacts); ``collision_events`` counts pairs coming into contact, cumulatively.
- Deterministic: no wall clock, no unseeded randomness; the same inputs give the same run bit for bit.
- Each vehicle kind is one record (:class:`Kind`, ``kind_spec(name)``). Speed figures:
  :mod:`bmo3d.bench.physics` (``bmo3d bench physics``).
"""

from typing import TYPE_CHECKING

from bmo3d._lazy import lazy_exports

if TYPE_CHECKING:  # what type checkers see; at run time ``__getattr__`` imports each name when asked
    from bmo3d.sim.arena import ArenaSpec, Circle, SourceMarker
    from bmo3d.sim.build import build_world
    from bmo3d.sim.kinds import KINDS, PHYSICAL, Kind, kind_spec
    from bmo3d.sim.scene import DEFAULT_DT, build_scene, model_path, robot_prefix
    from bmo3d.sim.world import MIN_SEPARATION, World

#: public name -> the module that defines it (imported on first use: ``bmo3d.sim.comms`` and
#: ``bmo3d.sim.kinds`` load without MuJoCo)
_EXPORTS = {
    "ArenaSpec": "bmo3d.sim.arena",
    "Circle": "bmo3d.sim.arena",
    "SourceMarker": "bmo3d.sim.arena",
    "KINDS": "bmo3d.sim.kinds",
    "PHYSICAL": "bmo3d.sim.kinds",
    "Kind": "bmo3d.sim.kinds",
    "kind_spec": "bmo3d.sim.kinds",
    "DEFAULT_DT": "bmo3d.sim.scene",
    "build_scene": "bmo3d.sim.scene",
    "model_path": "bmo3d.sim.scene",
    "robot_prefix": "bmo3d.sim.scene",
    "MIN_SEPARATION": "bmo3d.sim.world",
    "World": "bmo3d.sim.world",
    "build_world": "bmo3d.sim.build",
}
__all__ = [
    "ArenaSpec",
    "Circle",
    "SourceMarker",
    "KINDS",
    "PHYSICAL",
    "Kind",
    "kind_spec",
    "DEFAULT_DT",
    "build_scene",
    "model_path",
    "robot_prefix",
    "MIN_SEPARATION",
    "World",
    "build_world",
]
__getattr__ = lazy_exports(__name__, _EXPORTS)
