"""MuJoCo simulation of the swarm's robots: scenes, dynamics, controllers and the World interface."""

from bmo3d.sim.arena import ArenaSpec, Circle, SourceMarker
from bmo3d.sim.scene import DEFAULT_DT, KINDS, build_scene, model_path
from bmo3d.sim.world import MIN_SEPARATION, World, build_world

__all__ = ["ArenaSpec", "Circle", "SourceMarker", "DEFAULT_DT", "KINDS", "build_scene", "model_path",
           "MIN_SEPARATION", "World", "build_world"]
