"""What the swarm is doing, drawn over the robots: markers coloured by UV, l-mate arrows, trails, close approaches.

Each is one scene node, whatever the swarm size:

- ``/agents/uv``: a marker per robot, a short upright stroke a few pixels wide *on screen* (line
  segments in screen units), so every robot stays visible at any zoom, beside its true-scale mesh;
  coloured by UV with the plasma map (low UV dark blue, high UV yellow).
- ``/agents/lmates``: a segment from each Bfly to its l-mate, as in the paper's figures, light at
  the Bfly and dark at its l-mate; Bflies that are their own l-mate draw nothing.
- ``/agents/trails``: the last few positions of every robot.
- ``/agents/close``: a segment from every robot to its nearest neighbour when that one is closer
  than the kind's safety radius, amber; red between robots in contact (MuJoCo's contacts).
"""

from __future__ import annotations

import time

import numpy as np
import viser
from scipy.spatial import KDTree

from bmo3d.viewer.fieldviz import PLASMA, colormap
from bmo3d.viewer.protocol import RecordView

#: Trails cost N * (length - 1) segments per update: keep their total under this.
MAX_TRAIL_SEGMENTS = 8_000

#: Trails are re-sent at most this often (s of wall time): they are the largest message.
TRAIL_PERIOD_S = 0.2

#: Close pairs are searched at most this often (s of wall time; ~2 ms for 1 000 robots); the
#: segments follow the robots every frame.
CLOSE_PERIOD_S = 0.25

#: On-screen widths (pixels) of the robot markers and of the close-approach segments.
MARKER_PX = 7.0
CLOSE_PX = 4.0

CLOSE_RGB = (255, 190, 0)
COLLISION_RGB = (255, 0, 0)

_NONE = np.zeros((1, 2, 3), np.float32)  # viser wants at least one segment; the node is hidden


class SwarmOverlay:
    """The overlay nodes of ``n`` robots of bounding size ``robot_size`` (m); ``safety_radius`` (m)
    marks close approaches (None: not drawn)."""

    def __init__(
        self,
        scene: viser.SceneApi,
        n: int,
        robot_size: float,
        trails: bool = True,
        arrows: bool = True,
        safety_radius: float | None = None,
    ):
        self.scene, self.n, self.size = scene, n, robot_size
        self.lift = np.array([0.0, 0.0, 1.2 * robot_size], dtype=np.float32)
        self.stroke = np.array([0.0, 0.0, 0.6 * robot_size], dtype=np.float32)
        self.uv = scene.add_line_segments(
            "/agents/uv",
            np.zeros((n, 2, 3), np.float32),
            np.tile(PLASMA[0].astype(np.uint8), (n, 2, 1)),
            thickness=MARKER_PX,
            thickness_units="screen",
        )
        self.arrows_on, self.trails_on = arrows, trails
        self.lmates = scene.add_line_segments(
            "/agents/lmates", _NONE, (255, 255, 255), thickness=0.15 * robot_size, visible=arrows
        )
        self.trail_len = int(np.clip(MAX_TRAIL_SEGMENTS // max(n, 1) + 1, 2, 40))
        self.history = np.zeros((self.trail_len, n, 3), np.float32)  # ring buffer, oldest first
        self.filled = 0
        self.trails = scene.add_line_segments(
            "/agents/trails", _NONE, (120, 200, 255), thickness=0.08 * robot_size, visible=trails
        )
        self.safety_radius = safety_radius
        self.close = scene.add_line_segments(
            "/agents/close", _NONE, CLOSE_RGB, thickness=CLOSE_PX, thickness_units="screen", visible=False
        )
        self.close_pairs = np.zeros((0, 2), int)  # (K, 2) the pairs drawn now
        self.collisions = 0  # of those, the pairs in contact
        self._last_iteration = -1
        self._last_trail = 0.0
        self._last_close = -np.inf
        self._touching = np.zeros((0, 2), int)
        self._last_uv: np.ndarray | None = None

    def nodes(self) -> list:
        return [self.uv, self.lmates, self.trails, self.close]

    def reset(self) -> None:
        self.filled = 0
        self._last_iteration = -1
        self._last_uv = None
        self.trails.points = _NONE
        self.lmates.points = _NONE

    def set_trails(self, on: bool) -> None:
        self.trails_on = on
        self.trails.visible = on

    def set_arrows(self, on: bool) -> None:
        self.arrows_on = on
        self.lmates.visible = on

    def update(
        self, pos: np.ndarray, record: RecordView | None, iteration: int, touching: np.ndarray | None = None
    ) -> None:
        """``pos`` (N, 3) robot positions now (world frame); ``record`` the last iteration's (or None);
        ``touching`` (K, 2) the robot pairs in contact."""
        p = pos.astype(np.float32)
        base = p + self.lift
        self.uv.points = np.stack([base, base + self.stroke], axis=1)
        if record is not None and len(record.uv) == self.n and record.uv is not self._last_uv:
            self._last_uv = record.uv  # a new iteration's UV: recolour once, not every frame
            c = colormap(np.asarray(record.uv), PLASMA, lo=0.0)
            self.uv.colors = np.repeat(c[:, None, :], 2, axis=1)
        if self.arrows_on and record is not None and len(record.lmates) == self.n:
            self.lmates.points, self.lmates.colors = _lmate_segments(p + 0.5 * self.lift, np.asarray(record.lmates))
        self._update_close(p, np.zeros((0, 2), int) if touching is None else touching)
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

    def _update_close(self, p: np.ndarray, touching: np.ndarray) -> None:
        now = time.monotonic()
        if now - self._last_close >= CLOSE_PERIOD_S or not np.array_equal(touching, self._touching):
            self._last_close, self._touching = now, touching
            near = close_pairs(p, self.safety_radius) if self.safety_radius is not None else np.zeros((0, 2), int)
            pairs, first = np.unique(np.concatenate([touching, near]).astype(int), axis=0, return_index=True)
            red = first < len(touching)
            if len(pairs) == 0 and len(self.close_pairs) == 0:
                return
            self.close_pairs, self.collisions = pairs, int(red.sum())
            if len(pairs) == 0:
                self.close.visible = False
                return
            cols = np.empty((len(pairs), 2, 3), np.uint8)
            cols[:] = np.where(red[:, None, None], COLLISION_RGB, CLOSE_RGB)
            self.close.colors = cols
            self.close.visible = True
        if len(self.close_pairs):
            self.close.points = (p[self.close_pairs] + 0.5 * self.lift).astype(np.float32)


def close_pairs(p: np.ndarray, radius: float) -> np.ndarray:
    """Each point's nearest neighbour when closer than ``radius``, as unique sorted pairs (K, 2),
    K < N (all pairs of a converged swarm would be N^2 segments)."""
    if len(p) < 2:
        return np.zeros((0, 2), int)
    d, j = (np.asarray(a) for a in KDTree(p).query(p, k=2))
    near = np.flatnonzero(d[:, 1] < radius)
    return np.unique(np.sort(np.column_stack([near, j[near, 1]]), axis=1), axis=0)


def _lmate_segments(p: np.ndarray, lmates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    moving = lmates != np.arange(len(lmates))
    if not moving.any():
        return _NONE, np.zeros((1, 2, 3), np.uint8)
    seg = np.stack([p[moving], p[lmates[moving]]], axis=1)  # (M, 2, 3)
    cols = np.empty(seg.shape, np.uint8)
    cols[:, 0] = (255, 255, 255)
    cols[:, 1] = (255, 120, 30)
    return seg, cols
