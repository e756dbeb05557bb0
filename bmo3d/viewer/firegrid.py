"""A wildfire's cell grid as a texture on the ground: ``/field/fire``, redrawn when the fire spreads.

Each cell of :class:`~bmo3d.fields.fire.Wildfire` is one colour (:data:`FIRE_RGB`): unburnt fuel
green, burning orange, burnt charcoal, no fuel (firebreaks: roads, rivers) sand. The image is the
grid scaled up by a whole factor (nearest neighbour) so cells stay sharp under the browser's
linear texture filter, and it is re-sent only when the automaton's step changes.
"""

from __future__ import annotations

import numpy as np
import viser

from bmo3d.fields.fire import BURNING, BURNT, FUEL, NO_FUEL, Wildfire

#: Colour of each cell state, indexed by state.
FIRE_RGB = np.zeros((4, 3), np.uint8)
FIRE_RGB[NO_FUEL] = (196, 178, 128)  # firebreak
FIRE_RGB[FUEL] = (46, 125, 50)
FIRE_RGB[BURNING] = (255, 110, 0)
FIRE_RGB[BURNT] = (45, 38, 36)

#: The texture is at most this many pixels a side.
MAX_TEXTURE_PX = 1024


def fire_image(states: np.ndarray) -> np.ndarray:
    """Cell states (H, W) to an RGB image (kH, kW, 3), row 0 the southern cells (viser puts it at -y)."""
    k = max(1, MAX_TEXTURE_PX // max(states.shape))
    img = FIRE_RGB[np.asarray(states, dtype=np.intp)]
    return np.repeat(np.repeat(img, k, axis=0), k, axis=1)


class FireGround:
    """The fire grid of ``fire`` drawn at height ``z``, its mission frame shifted by ``-offset``."""

    def __init__(self, scene: viser.SceneApi, fire: Wildfire, offset: np.ndarray, z: float, t: float, visible: bool):
        self.fire = fire
        h, w = fire.shape
        size = np.array([w, h], dtype=float) * fire.cell
        center = fire.origin + size / 2 - np.asarray(offset, dtype=float)[:2]
        self.step = fire.step_index(t)
        self.node = scene.add_image(
            "/field/fire",
            fire_image(fire.state(t)),
            float(size[0]),
            float(size[1]),
            format="png",
            position=(float(center[0]), float(center[1]), z),
            cast_shadow=False,
            receive_shadow=False,
            visible=visible,
        )

    def update(self, t: float) -> None:
        """Redraw when the automaton has stepped since the last drawing."""
        k = self.fire.step_index(t)
        if k != self.step:
            self.step = k
            self.node.image = fire_image(self.fire.state(t))
