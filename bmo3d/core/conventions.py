"""Conventions shared by the simulator, the planner and the MAVLink boundary: gravity and angle wrapping."""

from __future__ import annotations

import numpy as np

#: Gravity (m/s^2) the controllers compensate: MuJoCo's default ``opt.gravity``, which the models keep.
GRAVITY = 9.81


def wrap_angle(a):
    """Angles in radians (a float or an array) wrapped into ``[-pi, pi)``.

    Plain arithmetic on purpose: numba kernels compile this same function (``numba.njit(wrap_angle)``).
    """
    return (a + np.pi) % (2.0 * np.pi) - np.pi
