"""``render_mode="rgb_array"``: a frame of the mission's MuJoCo world from MuJoCo's offscreen renderer
(set ``MUJOCO_GL=egl`` on a machine without a display). Point missions (no physics) have no frame."""

from __future__ import annotations

import numpy as np


class Frames:
    """An offscreen camera over a run's arena, looking down at 60 degrees."""

    def __init__(self, width: int = 480, height: int = 360):
        self.width, self.height = width, height
        self._renderer = None

    def frame(self, run) -> np.ndarray | None:
        """(height, width, 3) uint8 of ``run``'s world now, or None for a world without physics."""
        world = run.world
        if getattr(world, "look", None) is None:
            return None
        import mujoco

        if self._renderer is None:
            self._renderer = mujoco.Renderer(world.look.model, self.height, self.width)
            self._camera = mujoco.MjvCamera()
            a = run.mission.arena
            self._camera.lookat[:] = [0.0, 0.0, 0.0]
            self._camera.distance = 1.6 * float(max(a.size))
            self._camera.elevation = -60.0
            self._camera.azimuth = 90.0
        self._renderer.update_scene(world.look.pose(world.data), camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
