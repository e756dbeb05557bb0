"""Scene synchronisation: the simulation's MuJoCo world, field and swarm as viser scene nodes.

:class:`SceneSync` builds the nodes once from ``sim.world.model`` and, on every :meth:`update`,
copies the poses of ``sim.world.data`` into them. It works on any ``viser.SceneApi``: a live
server's, or a recording server's (see :mod:`bmo3d.viewer.record`).

Node names (stable, for tests and for anyone reading a recording):

- ``/robots/geom_{k}``: the k-th visible geom of every robot, one batched mesh with one instance per
  robot (instance i is robot i). So a swarm of 1 000 three-geom robots costs three nodes.
- ``/world/geom_{g}``: every other visible geom (ground, walls, lamps), by MuJoCo geom id.
- ``/agents/uv`` (every robot's marker, a few pixels wide at any zoom), ``/agents/lmates``,
  ``/agents/trails``, ``/agents/close``: see :mod:`bmo3d.viewer.swarmviz`.
- ``/field/heatmap`` | ``/field/cloud`` | ``/field/globe`` | ``/field/fire``, ``/sources/markers``,
  ``/sources/rings``: see :mod:`bmo3d.viewer.fieldviz`.

Lighting is the default lights without the environment map (image-based lighting is most of the
cost of a frame in a browser without a GPU, which then takes the simulation's CPU), with shadows
only for small swarms.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import viser

from bmo3d.viewer import geoms
from bmo3d.viewer.fieldviz import FieldView, field_domain
from bmo3d.viewer.protocol import RecordView, SimulationView, WorldView, safety_radius
from bmo3d.viewer.swarmviz import SwarmOverlay

#: Robots cast shadows (and the default lights make them) only up to this swarm size.
SHADOWS_UP_TO = 200


@dataclass
class SceneViewCfg:
    trails: bool = True
    arrows: bool = True
    field: bool = True


def _rgb(rgba: np.ndarray) -> tuple[int, int, int]:
    r, g, b = (int(c) for c in np.clip(np.round(rgba[:3] * 255), 0, 255))
    return r, g, b


class SceneSync:
    """Scene nodes for one simulation; call :meth:`update` to push the current state."""

    def __init__(self, scene: viser.SceneApi, sim: SimulationView, view_cfg: SceneViewCfg | None = None):
        self.scene, self.sim = scene, sim
        self.view_cfg = view_cfg or SceneViewCfg()
        self.build()

    # -- building ----------------------------------------------------------------------------
    def build(self) -> None:
        world = self.sim.world
        self.model = model = world.model
        self.n = int(world.n)
        self.scene.configure_environment_map(None)
        self.scene.configure_default_lights(True, cast_shadow=self.n <= SHADOWS_UP_TO)
        self.static_nodes: list[tuple[int, viser.MeshHandle]] = []
        self.moving_nodes: list[tuple[int, viser.MeshHandle]] = []
        self.robot_nodes: list[tuple[str, viser.BatchedMeshHandle]] = []
        ground_z = 0.0
        if model is None:  # point agents (no MuJoCo world): one batched sphere per agent
            self.layout, self._all_ids = geoms.GeomLayout(), np.zeros(0, int)
            self.robot_size = 0.01 * self._span()
            v, f = geoms._uv_sphere(self.robot_size, self.robot_size, self.robot_size, 6, 10)
            p = world.positions().astype(np.float32)
            h = self.scene.add_batched_meshes_simple(
                "/robots/geom_0",
                v,
                f,
                np.tile(np.array([1.0, 0, 0, 0], np.float32), (self.n, 1)),
                p,
                batched_colors=(230, 190, 60),
                lod="off",
                cast_shadow=False,
                receive_shadow=False,
            )
            self.robot_nodes.append(("/robots/geom_0", h))
        else:
            ground_z = self._build_mujoco(world)
        # Overlays stay visible when robots are specks in a big arena (drones over a 600 m fire).
        marker = max(self.robot_size, 0.012 * self._span())
        self.overlay = SwarmOverlay(
            self.scene,
            self.n,
            marker,
            self.view_cfg.trails,
            self.view_cfg.arrows,
            safety_radius=safety_radius(world),
        )
        f = self.sim.field
        self.field = FieldView(self.scene, self.sim, f, ground_z=ground_z) if f is not None else None
        if self.field is not None:
            self.field.set_visible(self.view_cfg.field)

    def _build_mujoco(self, world: WorldView) -> float:
        """Nodes for the geoms of a MuJoCo world as it looks (``world.look``: the geoms that only show
        too); returns the height of the floor."""
        assert world.model is not None and world.data is not None and world.look is not None
        self._look = world.look
        self._look_data = self._look.new_data()  # this thread's own: the simulation poses the look's default
        model, data = self._look.model, self._look.pose(world.data, self._look_data)
        self.layout = geoms.layout(model, world.robot_body_ids)
        # contacts are the physics model's: its geom ids
        self._geom_robot = geoms.robot_of_body(world.model, world.robot_body_ids)[world.model.geom_bodyid]
        extent = 2.0 * float(model.stat.extent)
        ground_z = None
        for g in self.layout.static + self.layout.moving:
            mesh = geoms.geom_mesh(model, g, plane_extent=extent)
            rgba = geoms.geom_rgba(model, g)
            if model.geom_type[g] == geoms.G.mjGEOM_PLANE and model.geom_bodyid[g] == 0:
                z = float(data.geom_xpos[g][2])
                ground_z = z if ground_z is None else max(ground_z, z)
            h = self.scene.add_mesh_simple(
                f"/world/geom_{g}",
                mesh[0],
                mesh[1],
                color=_rgb(rgba),
                opacity=float(rgba[3]) if rgba[3] < 1 else None,
                side="double",
                position=data.geom_xpos[g],
                wxyz=geoms.mat_to_wxyz(data.geom_xmat[g])[0],
                cast_shadow=False,
            )
            (self.moving_nodes if g in self.layout.moving else self.static_nodes).append((g, h))
        # One batched node per robot geom; names are unique even when robots differ.
        used: dict[int, int] = {}
        ids = [grp.geom_ids for grp in self.layout.robot_groups]
        self._all_ids = np.concatenate(ids) if ids else np.zeros(0, int)
        self._splits = np.cumsum([len(i) for i in ids])[:-1]
        pos, quat = self._robot_poses(data)
        for grp, p, q in zip(self.layout.robot_groups, pos, quat, strict=True):
            g0 = int(grp.geom_ids[0])
            v, f = geoms.geom_mesh(model, g0, segments=geoms.segments_for(self.n))
            rgba = geoms.geom_rgba(model, g0)
            j = used.get(grp.index, 0)
            used[grp.index] = j + 1
            name = f"/robots/geom_{grp.index}" + (f"_{j}" if j else "")
            h = self.scene.add_batched_meshes_simple(
                name,
                v,
                f,
                q,
                p,
                batched_colors=_rgb(rgba),
                opacity=float(rgba[3]) if rgba[3] < 1 else None,
                lod="off",
                cast_shadow=self.n <= SHADOWS_UP_TO,
                receive_shadow=False,
            )
            self.robot_nodes.append((name, h))
        size = float(np.max(model.geom_rbound[self._all_ids])) if len(self._all_ids) else 0.1
        self.robot_size = max(size, 1e-3)
        return 0.0 if ground_z is None else ground_z

    def _touching(self, data: mujoco.MjData) -> np.ndarray:
        """Robot pairs (K, 2) with geoms in contact (MuJoCo's contact list), each pair once."""
        k = int(data.ncon)
        if k == 0:
            return np.zeros((0, 2), int)
        r = self._geom_robot[data.contact.geom[:k]]  # (k, 2) robot of each geom, -1 if none
        keep = (r >= 0).all(axis=1) & (r[:, 0] != r[:, 1]) & (data.contact.dist[:k] <= 0)
        return np.unique(np.sort(r[keep], axis=1), axis=0)

    def _span(self) -> float:
        box = field_domain(self.sim)
        if box is not None:
            return float(np.max(box[1] - box[0]))
        p = self.sim.world.positions()
        return float(np.max(p.max(0) - p.min(0))) or 1.0

    def remove(self) -> None:
        """Remove every node this object made (before rebuilding for a new world)."""
        handles = [h for _, h in self.robot_nodes] + [h for _, h in self.static_nodes + self.moving_nodes]
        handles += self.overlay.nodes() + (self.field.nodes() if self.field is not None else [])
        for h in handles:
            h.remove()

    # -- per frame ---------------------------------------------------------------------------
    def _robot_poses(self, data: mujoco.MjData) -> tuple[list[np.ndarray], list[np.ndarray]]:
        pos = data.geom_xpos[self._all_ids].astype(np.float32)  # (K, 3)
        quat = geoms.mat_to_wxyz(data.geom_xmat[self._all_ids]).astype(np.float32)  # (K, 4)
        return np.split(pos, self._splits), np.split(quat, self._splits)

    def update(self, record: RecordView | None = None) -> None:
        """Push the current state into the scene nodes (call inside ``server.atomic()``).

        ``record`` is the last ``IterationRecord`` (UV, l-mates), or None before the first iteration.
        """
        world = self.sim.world  # read once: a reset may swap it while we draw
        if world.model is not self.model:
            return  # a new world: the driver rebuilds this SceneSync
        data = world.data
        touching = None
        if data is None:
            self.robot_nodes[0][1].batched_positions = world.positions().astype(np.float32)
        else:
            touching = self._touching(data)
            data = self._look.pose(data, self._look_data)
            pos, quat = self._robot_poses(data)
            for (_, h), p, q in zip(self.robot_nodes, pos, quat, strict=True):
                h.batched_positions = p
                h.batched_wxyzs = q
            for g, h in self.moving_nodes:
                h.position = data.geom_xpos[g]
                h.wxyz = geoms.mat_to_wxyz(data.geom_xmat[g])[0]
        self.overlay.update(world.positions(), record, int(self.sim.iteration), touching)
        if self.field is not None:
            self.field.update()

    # -- toggles -----------------------------------------------------------------------------
    def set_trails(self, on: bool) -> None:
        self.view_cfg.trails = on
        self.overlay.set_trails(on)

    def set_arrows(self, on: bool) -> None:
        self.view_cfg.arrows = on
        self.overlay.set_arrows(on)

    def set_field(self, on: bool) -> None:
        self.view_cfg.field = on
        if self.field is not None:
            self.field.set_visible(on)
