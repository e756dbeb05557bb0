"""A scene's look: the geoms that only show, compiled apart from the physics.

MuJoCo's kinematics poses every geom at every step, and a geom that only shows (no contacts, no mass)
costs about as much there as one that collides: an X500's hub and arms, rotor disks and nose are three of
its four geoms, ~10% of a bare step at 1 000 drones. So the physics model is compiled without them
(:func:`strip_shows_only`), which moves nothing: they add no mass and touch nothing, so the motion is the
same bits. What draws the robots or casts rays at them as they look (the viewer, the Gymnasium frames,
the LDR's line of sight) poses a twin compiled with them (:class:`Look`): the same bodies, joints and
mocap bodies in the same order, so the physics' ``qpos`` poses it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import mujoco


def shows_only(geom: mujoco.MjsGeom) -> bool:
    """Whether a spec's geom only shows: it can touch nothing and adds no mass."""
    no_mass = geom.mass == 0.0 or (math.isnan(geom.mass) and geom.density == 0.0)
    return geom.contype == 0 and geom.conaffinity == 0 and no_mass


def strip_shows_only(spec: mujoco.MjSpec) -> int:
    """Delete every geom of ``spec`` that only shows, and the meshes no geom uses any more; the count of
    geoms deleted."""
    gone = [g for g in spec.geoms if shows_only(g)]
    for g in gone:
        spec.delete(g)
    used = {g.meshname for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH}
    for mesh in [m for m in spec.meshes if m.name not in used]:
        spec.delete(mesh)
    return len(gone)


class Look:
    """The scene as it looks: ``model`` (compiled on first use, with every geom) and MjData posed from
    the physics' own (:meth:`pose`). Where nothing was stripped the look is the physics model itself."""

    def __init__(self, physics: mujoco.MjModel, build: Callable[[], mujoco.MjModel] | None = None):
        self._physics, self._build = physics, build
        self._data: mujoco.MjData | None = None

    @functools.cached_property
    def model(self) -> mujoco.MjModel:
        """The scene's model with its geoms that only show."""
        if self._build is None:
            return self._physics
        model = self._build()
        if (model.nbody, model.nq, model.nmocap) != (self._physics.nbody, self._physics.nq, self._physics.nmocap):
            raise RuntimeError("the look's model has other bodies or joints than the physics' one")
        return model

    def new_data(self) -> mujoco.MjData:
        """Data of the look's own (one for each thread that poses it)."""
        return mujoco.MjData(self.model)

    def pose(self, physics_data: mujoco.MjData, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """``data`` (by default the look's own) posed as ``physics_data`` is now: its ``qpos`` and mocap
        poses copied, MuJoCo's kinematics and its cameras and lights. Where the look is the physics model,
        ``physics_data`` itself, as of its last step."""
        if self._build is None:
            return physics_data
        if data is None:
            if self._data is None:
                self._data = self.new_data()
            data = self._data
        m = self.model
        data.qpos[:] = physics_data.qpos
        data.mocap_pos[:] = physics_data.mocap_pos
        data.mocap_quat[:] = physics_data.mocap_quat
        data.time = physics_data.time
        mujoco.mj_kinematics(m, data)
        mujoco.mj_comPos(m, data)  # cameras that track a centre of mass
        mujoco.mj_camlight(m, data)
        return data
