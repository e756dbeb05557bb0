"""The signal field and its sources in the scene.

A 2-D field is a heat map (an image) lying on the ground or sea plane; a 3-D field searched at one
altitude (``mission.vehicles.altitude``, quadrotors) is a heat map of that horizontal slice, also
drawn on the ground; any other 3-D field is a coloured point cloud of its strongest samples; a
field on a sphere (one with ``center`` and ``radius`` attributes, or
``geometry == "sphere"``) is a coloured globe. Sources are small spheres with a detection circle each,
following ``sim.sources()`` as they move.

Fields and sources live in the mission's frame; the MuJoCo world is that frame shifted by
``-sim.offset`` (the runner centres the world on the arena), so everything is drawn at ``p - offset``.
A field without ``bounds`` is drawn over the mission's arena.
"""

from __future__ import annotations

import time

import numpy as np
import viser

from bmo3d.viewer.geoms import _uv_sphere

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


def _sphere_of(sim) -> tuple[np.ndarray, float] | None:
    """(centre, radius) in the mission frame when the agents live on a sphere, else None."""
    sphere = getattr(sim, "sphere", None)
    if sphere is not None:
        return np.zeros(3), float(sphere.radius)
    f = sim.field
    if getattr(f, "geometry", None) == "sphere" or hasattr(f, "radius") and hasattr(f, "center"):
        return np.asarray(getattr(f, "center", np.zeros(3)), dtype=float), float(getattr(f, "radius", 1.0))
    return None


def field_domain(sim) -> tuple[np.ndarray, np.ndarray] | None:
    """The box to draw the field over, mission frame: its ``bounds``, else the mission's arena."""
    f = sim.field
    if f.bounds is not None:
        return tuple(np.asarray(b, dtype=float) for b in f.bounds)
    arena = getattr(getattr(sim, "mission", None), "arena", None)
    if arena is None or f.dim != 2:
        return None
    lo = np.asarray(arena.origin, dtype=float)
    return lo, lo + np.asarray(arena.size, dtype=float)


class FieldView:
    """Draws ``sim.field`` under ``/field`` and the sources under ``/sources``.

    The field image is refreshed at most every ``refresh_s`` seconds of wall time, and only while the
    simulated time moves (a static field is drawn once).
    """

    def __init__(
        self, scene: viser.SceneApi, sim, ground_z: float = 0.0, resolution: int = 128, refresh_s: float = 0.5
    ):
        self.scene, self.sim, self.ground_z = scene, sim, ground_z
        self.resolution, self.refresh_s = resolution, refresh_s
        self.field = sim.field
        self.offset = np.asarray(getattr(sim, "offset", np.zeros(3)), dtype=float)  # world = mission - offset
        self.sphere = _sphere_of(sim)
        self.domain = None if self.sphere is not None else field_domain(sim)
        # A 3-D field searched at one altitude (quadrotors): a heat map of that slice, on the ground.
        alt = getattr(getattr(getattr(sim, "mission", None), "vehicles", None), "altitude", None)
        self.slice_z = float(alt) if self.field.dim == 3 and self.sphere is None and alt else None
        self.node = None
        self._last_t: float | None = None
        self._last_wall = 0.0
        self._sources = None
        self._rings = None
        self._src_pos: np.ndarray | None = None
        self.detection_radius = _detection_radius(sim)
        self.visible = True
        self._build()

    # -- the field ---------------------------------------------------------------------------
    def _samples(self, t: float):
        f = self.field
        if self.sphere is not None:
            c, r = self.sphere
            pts = c + r * _fibonacci_sphere(20000)
            return "globe", pts - self.offset, f.value(pts, t)
        lo, hi = self.domain
        if f.dim == 2 or self.slice_z is not None:
            n = self.resolution
            xs, ys = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
            gx, gy = np.meshgrid(xs, ys)  # (n, n), rows along y
            pts = np.column_stack([gx.ravel(), gy.ravel()])
            if f.dim == 3:  # the slice the swarm flies through
                pts = np.column_stack([pts, np.full(len(pts), self.slice_z)])
            vals = f.value(pts, t).reshape(n, n)
            return "heatmap", (lo[:2] - self.offset[:2], hi[:2] - self.offset[:2]), vals
        n = 24
        axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        return "cloud", pts - self.offset, f.value(pts, t)

    def _build(self) -> None:
        if self.field is not None and (self.domain is not None or self.sphere is not None):
            self._draw(self.sim.time)
        self._build_sources()

    def _draw(self, t: float) -> None:
        kind, where, vals = self._samples(t)
        self._last_t, self._last_wall = t, time.monotonic()
        if kind == "heatmap":
            lo, hi = where
            img = colormap(vals)  # (n, n, 3); row i is y_i: viser's image plane puts row 0 at -y
            if self.node is None:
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
            else:
                self.node.image = img
        elif kind == "cloud":
            lo_v, hi_v = float(vals.min()), float(vals.max())
            # Samples above a fifth of the range (and in the top fifth): the plume, not empty air.
            keep = (vals > lo_v + 0.2 * (hi_v - lo_v)) & (vals >= np.quantile(vals, 0.8))
            if not keep.any():
                keep = np.zeros(len(vals), bool)
                keep[int(np.argmax(vals))] = True
            pts = where[keep].astype(np.float32)
            cols = colormap(vals[keep], lo=lo_v + 0.2 * (hi_v - lo_v), hi=hi_v)
            span = float(np.max(where.max(0) - where.min(0)))
            if self.node is None:
                self.node = self.scene.add_point_cloud(
                    "/field/cloud",
                    pts,
                    cols,
                    point_size=span / 100,
                    point_shape="circle",
                    point_shading="flat",
                    visible=self.visible,
                )
            else:
                self.node.points, self.node.colors = pts, cols
        else:
            cols = colormap(vals)
            r = float(np.linalg.norm(where[0] - where.mean(0))) if len(where) > 1 else 1.0
            if self.node is None:
                self.node = self.scene.add_point_cloud(
                    "/field/globe",
                    where.astype(np.float32),
                    cols,
                    point_size=r * 0.03,
                    point_shape="circle",
                    point_shading="flat",
                    visible=self.visible,
                )
            else:
                self.node.colors = cols

    def set_visible(self, visible: bool) -> None:
        self.visible = visible
        if self.node is not None:
            self.node.visible = visible

    # -- sources -----------------------------------------------------------------------------
    def _source_positions(self) -> np.ndarray | None:
        try:
            p = self.sim.sources()
        except (AttributeError, NotImplementedError):
            return None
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
        if self._sources is not None:
            p = self._source_positions()
            if p is not None and p.shape == self._src_pos.shape and not np.array_equal(p, self._src_pos):
                self._sources.batched_positions = p.astype(np.float32)
                self._rings.points = self._ring_points(p)
                self._src_pos = p
        if (
            self.node is not None
            and self.visible
            and t != self._last_t
            and time.monotonic() - self._last_wall > self.refresh_s
        ):
            if getattr(self.field, "static", False):
                return
            self._draw(t)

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


def _detection_radius(sim) -> float:
    """``mission.metrics.detection_radius`` when the mission has one, else 5% of the field's span."""
    for path in (("mission", "success", "detection_radius"), ("mission", "metrics", "detection_radius")):
        obj = sim
        for name in path:
            obj = getattr(obj, name, None)
        if isinstance(obj, (int, float)) and obj > 0:
            return float(obj)
    box = field_domain(sim) if getattr(sim, "field", None) is not None else None
    return 0.05 * float(np.max(box[1] - box[0])) if box is not None else 0.2
