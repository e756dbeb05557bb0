"""Where robots think they are: the paper's PS2-mouse odometry (drifting), GPS-like noise, or truth.

Truth is kept separately by the world; the runner plans with these estimates only.
"""

from __future__ import annotations

import numpy as np


class Localisation:
    """Position estimates ``(N, 3)`` updated from the true motion of each robot.

    ``odometry``: each robot integrates its true displacement with a fixed scale error (drawn once,
    standard deviation ``odometry_drift``) plus a random walk of ``odometry_noise`` m per sqrt(m)
    travelled. ``gps``: truth plus white noise of ``gps_noise`` m (horizontal; half that vertically).
    """

    def __init__(self, cfg, true_positions: np.ndarray, rng: np.random.Generator):
        self.cfg = cfg
        self.rng = rng
        n = true_positions.shape[0]
        self.scale = 1.0 + cfg.odometry_drift * rng.standard_normal(n) if cfg.position == "odometry" else np.ones(n)
        self._last_true = true_positions.copy()
        self.estimates = self._observe(true_positions)

    def _observe(self, true_positions):
        if self.cfg.position == "gps":
            noise = self.cfg.gps_noise * self.rng.standard_normal(true_positions.shape)
            noise[:, 2] *= 0.5
            return true_positions + noise
        return true_positions.copy()

    def update(self, true_positions: np.ndarray) -> np.ndarray:
        """New estimates after the robots moved to ``true_positions``."""
        if self.cfg.position == "odometry":
            delta = true_positions - self._last_true
            travelled = np.linalg.norm(delta[:, :2], axis=1)
            walk = self.cfg.odometry_noise * np.sqrt(travelled)[:, None] * self.rng.standard_normal(delta.shape)
            walk[:, 2] = 0.0
            self.estimates = self.estimates + self.scale[:, None] * delta + walk
        else:
            self.estimates = self._observe(true_positions)
        self._last_true = true_positions.copy()
        return self.estimates
