"""The initial camera: from the south and above, fitted to where the swarm and the sources are.

A 600 m forest fire and a 1.8 m lamp arena get the same framing: the sphere around the robots'
and the sources' extent fills the view, and the near and far planes follow the distance (viser's
default far plane of 1 000 m would cut a big arena off).
"""

from __future__ import annotations

import numpy as np
import viser

from bmo3d.viewer.protocol import SimulationView

#: Where the camera looks from, relative to the target: south, about 40 degrees above the horizon.
VIEW_DIRECTION = np.array([0.0, -0.78, 0.63]) / np.linalg.norm([0.0, -0.78, 0.63])


def fit_camera(points: np.ndarray, fov: float, min_radius: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``(position, look_at, near, far)`` that show every one of ``points`` (K, 3) under a vertical
    field of view ``fov`` (rad); the fitted sphere has at least ``min_radius``."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    center = (lo + hi) / 2
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), float(min_radius))
    distance = 1.1 * radius / np.sin(fov / 2)
    return center + distance * VIEW_DIRECTION, center, distance / 1000.0, 10.0 * (distance + radius)


def frame_camera(server: viser.ViserServer, sim: SimulationView, robot_size: float) -> None:
    """Set ``server``'s initial camera on the robots and the sources of ``sim`` (world frame)."""
    points = [sim.world.positions()]
    sources = sim.sources()
    if sources is not None and len(sources):
        s = np.zeros((len(sources), 3))
        d = min(3, np.shape(sources)[1])
        s[:, :d] = np.asarray(sources, dtype=float)[:, :d]
        points.append(s - np.asarray(sim.offset, dtype=float))
    cam = server.initial_camera
    position, look_at, near, far = fit_camera(np.concatenate(points), cam.fov, 4 * robot_size)
    cam.near, cam.far = near, far
    cam.look_at, cam.position = look_at, position
