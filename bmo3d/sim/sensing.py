"""What a robot's sensor reads at its pose: a point sample, or the paper's rotating LDR scan.

The LDR sits on a turret tilted up by ``elevation``; a stepper turns it through 360 degrees in
``scan_steps`` stops and the robot keeps the largest reading (the paper). At each stop the LDR sees
every lamp with a directional response ``max(0, s . l)^k`` (s the sensor axis, l the unit vector to
the lamp) times the lamp's irradiance ``P / (4 pi d^2)``; optional MuJoCo rays block lamps hidden
behind other robots. Noise is relative and Gaussian. All arrays are batch-first over robots.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bmo3d.fields.sources import Lamps

ELEVATION = np.deg2rad(60.0)  # LDR axis above the horizon


def point_reading(field, points_w: np.ndarray, t: float) -> np.ndarray:
    """The field at each sensor, ``(N,)``; 2-D fields are sampled at (x, y)."""
    return field.value(points_w[:, : field.dim], t)


def ldr_scan(
    lamps: Lamps,
    sensors_w: np.ndarray,
    yaws: np.ndarray,
    t: float,
    steps: int = 16,
    exponent: float = 1.0,
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """The maximum over a 360-degree turret scan of the directional LDR reading, ``(N,)``.

    ``sensors_w`` (N, 3) sensor positions; ``visible`` (N, P) optional line-of-sight mask.
    """
    c = lamps.centers(t)  # (P, 3)
    to = c[None, :, :] - sensors_w[:, None, :]  # (N, P, 3)
    d2 = np.maximum(np.sum(to**2, axis=2), 1e-6)
    unit = to / np.sqrt(d2)[:, :, None]
    irr = lamps.efficiency * lamps.amplitudes[None, :] / d2  # (N, P) irradiance facing the lamp
    if visible is not None:
        irr = irr * visible
    theta = yaws[:, None] + np.linspace(0.0, 2 * np.pi, steps, endpoint=False)[None, :]  # (N, K)
    axis = np.stack(
        [np.cos(ELEVATION) * np.cos(theta), np.cos(ELEVATION) * np.sin(theta), np.full_like(theta, np.sin(ELEVATION))],
        axis=2,
    )  # (N, K, 3)
    cos = np.einsum("nkc,npc->nkp", axis, unit)
    response = np.maximum(cos, 0.0) ** exponent  # (N, K, P)
    return np.max(np.einsum("nkp,np->nk", response, irr), axis=1)


def line_of_sight(model, data, sensors_w: np.ndarray, targets_w: np.ndarray, exclude_bodies: np.ndarray) -> np.ndarray:
    """(N, P) True where a MuJoCo ray from sensor i reaches target p without hitting geometry.

    Rays skip the robot's own body; geoms in groups 0, 1 and 3 (robot bodies, their visuals and
    collision shapes, the floor) block; group 2 (the drawn circles and source markers) does not.
    """
    n, p = sensors_w.shape[0], targets_w.shape[0]
    out = np.ones((n, p), dtype=bool)
    geomid = np.zeros(1, dtype=np.int32)
    groups = np.array([1, 1, 0, 1, 0, 0], dtype=np.uint8)
    for i in range(n):  # a handful of robots; MuJoCo's ray caster has no batched form across origins
        for k in range(p):
            vec = targets_w[k] - sensors_w[i]
            dist = float(np.linalg.norm(vec))
            hit = mujoco.mj_ray(model, data, sensors_w[i], vec / dist, groups, False, int(exclude_bodies[i]), geomid)
            out[i, k] = hit < 0 or hit >= dist
    return out


class Sensors:
    """The swarm's sensors: the reading model chosen once, noise, and failed sensors."""

    def __init__(self, field, cfg, n: int, rng: np.random.Generator):
        self.field = field
        self.cfg = cfg
        self.rng = rng
        self.failed = np.zeros(n, dtype=bool)  # (N,) a failed sensor reads 0
        self.ldr = cfg.model == "ldr" and isinstance(field, Lamps)

    def read(self, positions: np.ndarray, yaws: np.ndarray, t: float, world=None, offset=None) -> np.ndarray:
        """Readings ``(N,)`` at the robots' true poses ``positions`` (the field's frame).

        ``offset`` (3,) is where the field's origin sits in the MuJoCo ``world`` (rays are cast there).
        """
        cfg = self.cfg
        if self.ldr:
            sensors = positions.copy()
            sensors[:, 2] = cfg.height
            visible = None
            if cfg.occlusion and world is not None and world.model is not None:
                shift = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
                look = world.look  # the robots as they look block the light, not only their collision shapes
                visible = line_of_sight(
                    look.model,
                    look.pose(world.data),
                    sensors - shift,
                    self.field.centers(t) - shift,
                    world.robot_body_ids,
                )
            value = ldr_scan(self.field, sensors, yaws, t, cfg.scan_steps, cfg.directional_exponent, visible)
        else:
            value = point_reading(self.field, positions, t)
        if cfg.noise > 0:
            value = value * (1.0 + cfg.noise * self.rng.standard_normal(value.shape))
        return np.where(self.failed, 0.0, value)
