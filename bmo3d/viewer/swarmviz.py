"""What the swarm is doing, drawn over the robots: UV colours, l-mate arrows and trails.

All three are one scene node each, whatever the swarm size: ``/agents/uv`` (batched small spheres
above the robots, coloured by UV with the plasma map, low UV dark blue, high UV yellow),
``/agents/lmates`` (a segment from each Bfly to its l-mate, as in the paper's figures, light at the
Bfly and dark at its l-mate; Bflies that are their own l-mate draw nothing) and ``/agents/trails``
(the last few positions of every robot).
"""

from __future__ import annotations

import time

import numpy as np
import viser

from bmo3d.viewer.fieldviz import PLASMA, colormap
from bmo3d.viewer.geoms import _uv_sphere

#: Trails cost N * (length - 1) segments per update: keep their total under this.
MAX_TRAIL_SEGMENTS = 8_000

#: Trails are re-sent at most this often (s of wall time): they are the largest message.
TRAIL_PERIOD_S = 0.2


class SwarmOverlay:
    def __init__(self, scene: viser.SceneApi, n: int, robot_size: float, trails: bool = True, arrows: bool = True):
        self.scene, self.n, self.size = scene, n, robot_size
        r = 0.25 * robot_size
        v, f = _uv_sphere(r, r, r, 6, 8)
        self.lift = np.array([0.0, 0.0, 1.2 * robot_size], dtype=np.float32)
        self.uv = scene.add_batched_meshes_simple(
            "/agents/uv",
            v,
            f,
            np.tile(np.array([1.0, 0, 0, 0], np.float32), (n, 1)),
            np.zeros((n, 3), np.float32),
            batched_colors=np.tile(PLASMA[0].astype(np.uint8), (n, 1)),
            lod="off",
            cast_shadow=False,
            receive_shadow=False,
        )
        self.arrows_on, self.trails_on = arrows, trails
        self.lmates = scene.add_line_segments(
            "/agents/lmates",
            np.zeros((1, 2, 3), np.float32),
            (255, 255, 255),
            thickness=0.15 * robot_size,
            visible=arrows,
        )
        self.trail_len = int(np.clip(MAX_TRAIL_SEGMENTS // max(n, 1) + 1, 2, 40))
        self.history = np.zeros((self.trail_len, n, 3), np.float32)  # ring buffer, oldest first
        self.filled = 0
        self.trails = scene.add_line_segments(
            "/agents/trails",
            np.zeros((1, 2, 3), np.float32),
            (120, 200, 255),
            thickness=0.08 * robot_size,
            visible=trails,
        )
        self._last_iteration = -1
        self._last_trail = 0.0

    def reset(self) -> None:
        self.filled = 0
        self._last_iteration = -1
        self.trails.points = np.zeros((1, 2, 3), np.float32)
        self.lmates.points = np.zeros((1, 2, 3), np.float32)

    def set_trails(self, on: bool) -> None:
        self.trails_on = on
        self.trails.visible = on

    def set_arrows(self, on: bool) -> None:
        self.arrows_on = on
        self.lmates.visible = on

    def update(self, pos: np.ndarray, record, iteration: int) -> None:
        """``pos`` (N, 3) robot positions now; ``record`` the last IterationRecord (or None)."""
        p = pos.astype(np.float32)
        self.uv.batched_positions = p + self.lift
        if record is not None and len(record.uv) == self.n:
            self.uv.batched_colors = colormap(np.asarray(record.uv), PLASMA, lo=0.0)
            if self.arrows_on:
                self.lmates.points, self.lmates.colors = _lmate_segments(p + 0.5 * self.lift, np.asarray(record.lmates))
        if iteration != self._last_iteration:  # trails grow once an iteration
            self._last_iteration = iteration
            self.history = np.roll(self.history, -1, axis=0)
            self.history[-1] = p
            self.filled = min(self.filled + 1, self.trail_len)
            now = time.monotonic()
            if self.trails_on and self.filled >= 2 and now - self._last_trail >= TRAIL_PERIOD_S:
                self._last_trail = now
                h = self.history[-self.filled :]  # (K, N, 3)
                self.trails.points = np.stack([h[:-1], h[1:]], axis=2).reshape(-1, 2, 3)


def _lmate_segments(p: np.ndarray, lmates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    moving = lmates != np.arange(len(lmates))
    if not moving.any():
        return np.zeros((1, 2, 3), np.float32), np.zeros((1, 2, 3), np.uint8)
    seg = np.stack([p[moving], p[lmates[moving]]], axis=1)  # (M, 2, 3)
    cols = np.empty(seg.shape, np.uint8)
    cols[:, 0] = (255, 255, 255)
    cols[:, 1] = (255, 120, 30)
    return seg, cols
