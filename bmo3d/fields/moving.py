"""Any field's peaks in motion: the whole field carried along a motion path.

``MovingField(base, motion).value(x, t) = base.value(x - (motion(t) - motion(0)), t)``, so every
peak of ``base`` follows the path. :func:`shifting_three_peaks` is the paper's horizontally shifting
3-peaks function (its equation 5: ``peaks(x - k t, y)``).
"""

from __future__ import annotations

import numpy as np

from bmo3d.fields.base import Field
from bmo3d.fields.benchmarks import ThreePeaks
from bmo3d.fields.motion import Drift


class MovingField(Field):
    """``base`` moved along ``motion`` (any object with ``position(t) -> (D,)``)."""

    def __init__(self, base: Field, motion):
        self.base = base
        self.motion = motion
        self.dim = base.dim
        self.bounds = base.bounds
        self.name = f"moving-{base.name}"
        self._origin = np.asarray(motion.position(0.0), dtype=float)

    def offset(self, t: float) -> np.ndarray:
        return np.asarray(self.motion.position(t), dtype=float) - self._origin

    def value(self, points, t=0.0):
        return self.base.value(self._points(points) - self.offset(t), t)

    def peaks(self, t=0.0):
        p = self.base.peaks(t)
        return None if p is None else p + self.offset(t)


def shifting_three_peaks(k: float = 0.002) -> MovingField:
    """The paper's moving 3-peaks: every peak shifts along +x by ``k`` per unit time."""
    return MovingField(ThreePeaks(), Drift(start=np.array([0.0, 0.0]), velocity=np.array([k, 0.0])))
