"""The signal field and its sources in the scene.

A 2-D field is a heat map (an image) lying on the ground or sea plane; a 3-D field searched at one
altitude (``mission.vehicles.altitude``, quadrotors) is a heat map of that horizontal slice, also
drawn on the ground; any other 3-D field is a coloured point cloud of its strongest samples; a
field over agents on a sphere (``sim.sphere``) is a coloured globe; a wildfire is its cell grid
(:mod:`bmo3d.viewer.firegrid`). Sources are small spheres with a detection circle each,
following ``sim.sources()`` as they move.

Fields and sources live in the mission's frame; the MuJoCo world is that frame shifted by
``-sim.offset`` (the runner centres the world on the arena), so everything is drawn at ``p - offset``.
A field without ``bounds`` is drawn over the mission's arena.
"""

from __future__ import annotations

import time

import numpy as np
import viser

from bmo3d.fields.base import Field
from bmo3d.fields.fire_heat import FireHeatField
from bmo3d.viewer.firegrid import FireGround
from bmo3d.viewer.geoms import _uv_sphere
from bmo3d.viewer.protocol import SimulationView

# Colour maps as a few stops, linearly interpolated: viridis for the field, plasma for UV.
VIRIDIS = np.array(
    [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ],
    dtype=float,
)
PLASMA = np.array([(13, 8, 135), (126, 3, 168), (204, 71, 120), (248, 149, 64), (240, 249, 33)], dtype=float)


def colormap(
    values: np.ndarray, stops: np.ndarray = VIRIDIS, lo: float | None = None, hi: float | None = None
) -> np.ndarray:
    """``values`` (...,) to uint8 RGB (..., 3), scaled from ``lo`` to ``hi`` (default: their range)."""
    v = np.asarray(values, dtype=float)
    lo = float(np.nanmin(v)) if lo is None else lo
    hi = float(np.nanmax(v)) if hi is None else hi
    s = np.clip((v - lo) / (hi - lo), 0.0, 1.0) if hi > lo else np.zeros_like(v)
    s = np.nan_to_num(s) * (len(stops) - 1)
    i = np.minimum(s.astype(int), len(stops) - 2)
    f = (s - i)[..., None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _sphere_of(sim: SimulationView) -> tuple[np.ndarray, float] | None:
    """(centre, radius) in the mission frame when the agents live on a sphere, else None."""
    return None if sim.sphere is None else (np.zeros(3), float(sim.sphere.radius))


def field_domain(sim: SimulationView) -> tuple[np.ndarray, np.ndarray] | None:
    """The box to draw the field over, mission frame: its ``bounds``, else the mission's arena (2-D)."""
    f = sim.field
    if f is None:
        return None
    if f.bounds is not None:
        lo, hi = f.bounds
        return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if f.dim != 2:
        return None
    lo = np.asarray(sim.mission.arena.origin, dtype=float)
    return lo, lo + np.asarray(sim.mission.arena.size, dtype=float)


class FieldView:
    """Draws ``sim.field`` under ``/field`` and the sources under ``/sources``.

    The field image is refreshed at most every ``refresh_s`` seconds of wall time, and only while the
    simulated time moves; a wildfire's grid (:mod:`bmo3d.viewer.firegrid`) whenever it spreads.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        sim: SimulationView,
        field: Field,
        ground_z: float = 0.0,
        resolution: int = 128,
        refresh_s: float = 0.5,
    ):
        self.scene, self.sim, self.ground_z = scene, sim, ground_z
        self.resolution, self.refresh_s = resolution, refresh_s
        self.field = field
        self.offset = np.asarray(sim.offset, dtype=float)  # world = mission - offset
        self.sphere = _sphere_of(sim)
        self.domain = None if self.sphere is not None else field_domain(sim)
        # A 3-D field searched at one altitude (quadrotors): a heat map of that slice, on the ground.
        alt = float(sim.mission.vehicles.altitude)
        self.slice_z = alt if field.dim == 3 and self.sphere is None and alt else None
        self.node: viser.ImageHandle | viser.PointCloudHandle | None = None
        self.fire: FireGround | None = None
        self._last_t: float | None = None
        self._last_wall = 0.0
        self._sources: viser.BatchedMeshHandle | None = None
        self._rings: viser.LineSegmentsHandle | None = None
        self._src_pos: np.ndarray | None = None
        self.detection_radius = _detection_radius(sim)
        self.visible = True
        self._build()

    # -- the field ---------------------------------------------------------------------------
    def _build(self) -> None:
        if isinstance(self.field, FireHeatField):  # the burning grid itself, not the plume's heat
            span = float(np.max(np.asarray(self.field.fire.shape) * self.field.fire.cell))
            z = self.ground_z + 2e-4 * span
            self.fire = FireGround(self.scene, self.field.fire, self.offset, z, self.sim.time, self.visible)
            self.node = self.fire.node
        elif self.domain is not None or self.sphere is not None:
            self._draw(self.sim.time)
        self._build_sources()

    def _draw(self, t: float) -> None:
        self._last_t, self._last_wall = t, time.monotonic()
        if self.sphere is not None:
            self._draw_globe(t, *self.sphere)
            return
        assert self.domain is not None  # _build draws nothing without one
        lo, hi = self.domain
        if self.field.dim == 2 or self.slice_z is not None:
            self._draw_heatmap(t, lo, hi)
        else:
            self._draw_cloud(t, lo, hi)

    def _draw_heatmap(self, t: float, lo: np.ndarray, hi: np.ndarray) -> None:
        n = self.resolution
        xs, ys = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
        gx, gy = np.meshgrid(xs, ys)  # (n, n), rows along y
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        if self.field.dim == 3:  # the slice the swarm flies through
            pts = np.column_stack([pts, np.full(len(pts), self.slice_z)])
        img = colormap(self.field.value(pts, t).reshape(n, n))  # row i is y_i: viser puts row 0 at -y
        if isinstance(self.node, viser.ImageHandle):
            self.node.image = img
            return
        lo, hi = lo[:2] - self.offset[:2], hi[:2] - self.offset[:2]
        self.node = self.scene.add_image(
            "/field/heatmap",
            img,
            float(hi[0] - lo[0]),
            float(hi[1] - lo[1]),
            format="png",
            position=(float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2, self.ground_z + 0.002),
            cast_shadow=False,
            receive_shadow=False,
            visible=self.visible,
        )

    def _draw_cloud(self, t: float, lo: np.ndarray, hi: np.ndarray) -> None:
        n = 24
        axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        vals = self.field.value(pts, t)
        lo_v, hi_v = float(vals.min()), float(vals.max())
        # Samples above a fifth of the range (and in the top fifth): the plume, not empty air.
        keep = (vals > lo_v + 0.2 * (hi_v - lo_v)) & (vals >= np.quantile(vals, 0.8))
        if not keep.any():
            keep = np.zeros(len(vals), bool)
            keep[int(np.argmax(vals))] = True
        where = (pts[keep] - self.offset).astype(np.float32)
        cols = colormap(vals[keep], lo=lo_v + 0.2 * (hi_v - lo_v), hi=hi_v)
        if isinstance(self.node, viser.PointCloudHandle):
            self.node.points, self.node.colors = where, cols
            return
        self.node = self.scene.add_point_cloud(
            "/field/cloud",
            where,
            cols,
            point_size=float(np.max(hi - lo)) / 100,
            point_shape="circle",
            point_shading="flat",
            visible=self.visible,
        )

    def _draw_globe(self, t: float, center: np.ndarray, radius: float) -> None:
        pts = center + radius * _fibonacci_sphere(20000)
        cols = colormap(self.field.value(pts, t))
        if isinstance(self.node, viser.PointCloudHandle):
            self.node.colors = cols
            return
        self.node = self.scene.add_point_cloud(
            "/field/globe",
            (pts - self.offset).astype(np.float32),
            cols,
            point_size=radius * 0.03,
            point_shape="circle",
            point_shading="flat",
            visible=self.visible,
        )

    def set_visible(self, visible: bool) -> None:
        self.visible = visible
        if self.node is not None:
            self.node.visible = visible

    # -- sources -----------------------------------------------------------------------------
    def _source_positions(self) -> np.ndarray | None:
        p = self.sim.sources()
        if p is None or len(p) == 0:
            return None
        p = np.asarray(p, dtype=float)
        if p.shape[1] == 2:
            p = np.column_stack([p, np.zeros(len(p))])
        p = p[:, :3] - self.offset
        if self.sphere is None and self.field.dim == 2:
            p[:, 2] = self.ground_z  # a 2-D source is a point on the floor (a lamp's height is its model's)
        return p

    def _build_sources(self) -> None:
        p = self._source_positions()
        if p is None:
            return
        r = self.detection_radius
        v, f = _uv_sphere(0.15 * r, 0.15 * r, 0.15 * r)
        self._sources = self.scene.add_batched_meshes_simple(
            "/sources/markers",
            v,
            f,
            np.tile([1.0, 0, 0, 0], (len(p), 1)),
            p.astype(np.float32),
            batched_colors=(255, 60, 40),
            lod="off",
            cast_shadow=False,
        )
        self._rings = self.scene.add_line_segments(
            "/sources/rings", self._ring_points(p), (255, 90, 60), thickness=0.04 * r
        )
        self._src_pos = p

    def update(self) -> None:
        """Per frame: move the sources, and redraw a time-varying field now and then."""
        t = self.sim.time
        if self._sources is not None and self._rings is not None and self._src_pos is not None:
            p = self._source_positions()
            if p is not None and p.shape == self._src_pos.shape and not np.array_equal(p, self._src_pos):
                self._sources.batched_positions = p.astype(np.float32)
                self._rings.points = self._ring_points(p)
                self._src_pos = p
        if self.fire is not None:
            self.fire.update(t)
        elif (
            self.node is not None
            and self.visible
            and t != self._last_t
            and time.monotonic() - self._last_wall > self.refresh_s
        ):
            self._draw(t)

    def nodes(self) -> list:
        return [h for h in (self.node, self._sources, self._rings) if h is not None]

    def _ring_points(self, p: np.ndarray) -> np.ndarray:
        """Detection circles: on the floor under each source (detection is horizontal distance)."""
        q = p.copy()
        if self.sphere is None:
            q[:, 2] = self.ground_z
        return _rings(q, self.detection_radius)


def _rings(p: np.ndarray, r: float, n: int = 48) -> np.ndarray:
    """Circles of radius ``r`` in the xy plane around each of ``p`` (P, 3): segments (P*n, 2, 3)."""
    a = np.linspace(0, 2 * np.pi, n + 1)
    ring = np.column_stack([r * np.cos(a), r * np.sin(a), np.full(n + 1, 0.005)])  # (n+1, 3)
    pts = p[:, None, :] + ring[None, :, :]  # (P, n+1, 3)
    return np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3).astype(np.float32)


def _detection_radius(sim: SimulationView) -> float:
    """The mission's detection radius (horizontal, m)."""
    return float(sim.mission.success.detection_radius)
