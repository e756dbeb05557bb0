"""Rotor aerodynamics between a drone, the floor and the other drones: pure, batch-first functions.

- Ground effect: a rotor at height z above the floor gives ``T = T_free (1 + k (R / 4 z)^2)``, the form
  gym-pybullet-drones identified for the Crazyflie (k = 11.36859; k = 1 is Cheeseman and Bennett's
  ``1 / (1 - (R / 4z)^2)`` to first order), the gain capped at 4/15 as gym-pybullet-drones clips its
  height (``GND_EFF_H_CLIP``: the rotor a quarter radius times sqrt(15 k / 4) above the floor).
- Downwash (gym-pybullet-drones' ``_downwash``): a drone dz > 0 below another, dxy away horizontally,
  is pushed down by ``C1 (R / 4 dz)^2 exp(-(dxy / beta)^2 / 2)`` newtons, ``beta = C2 dz + C3``. That
  law's width passes through zero at dz = -C3 / C2 (0.69 m for the Crazyflie); here it is held at
  least one rotor radius (a jet no narrower than the rotor that blows it), and the push is at most the
  upper drone's thrust (the momentum its rotors put into the air each second: the law alone grows
  without bound as dz -> 0, past the Crazyflie's own thrust closer than 0.55 m). Pairs whose push would
  be under 1% of the lower drone's weight are skipped (:func:`downwash_reach` bounds the search,
  :func:`downwash_cutoff` each pair).
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.jit import kernel

#: The largest relative thrust gain near the floor (gym-pybullet-drones' height clip).
GROUND_GAIN_MAX = 4.0 / 15.0
#: Downwash below this fraction of the lower drone's weight is left out (it sets the search reach).
DOWNWASH_FLOOR = 0.01


def ground_effect_gain(rotor_height: np.ndarray, radius: float, coeff: float) -> np.ndarray:
    """(N,) relative thrust gain ``T / T_free - 1`` of rotors ``rotor_height`` (N,) m above the floor."""
    z = np.maximum(np.asarray(rotor_height, dtype=float), 1e-6)
    return np.minimum(coeff * (radius / (4.0 * z)) ** 2, GROUND_GAIN_MAX)


def downwash_force(
    dz, dxy, radius: float, coeffs: tuple[float, float, float], thrust: float | np.ndarray = np.inf
) -> np.ndarray:
    """Downward push (N, >= 0) on a drone ``dz`` below and ``dxy`` beside another giving ``thrust``
    (N; arrays broadcast)."""
    c1, c2, c3 = coeffs
    dz = np.asarray(dz, dtype=float)
    dxy = np.asarray(dxy, dtype=float)
    above = dz > 0
    dzs = np.where(above, dz, 1.0)
    beta = np.maximum(np.abs(c2 * dzs + c3), radius)
    f = np.minimum(c1 * (radius / (4.0 * dzs)) ** 2, thrust) * np.exp(-0.5 * (dxy / beta) ** 2)
    return np.where(above, f, 0.0)


def downwash_reach(
    radius: float, coeffs: tuple[float, float, float], weight: float, thrust_max: float
) -> tuple[float, float]:
    """(vertical, horizontal) offsets (m) beyond which the push is under ``DOWNWASH_FLOOR`` of ``weight``.

    Vertically, where the law's peak falls under it. Horizontally, the larger of two bounds: where the
    width is at most max(|C3|, R) (dz below the law's zero width and above, while it is the floor) and
    the push at most ``thrust_max``; and for wider jets (beta <= C2 dz), the peak over dz of
    ``A / dz^2 exp(-dxy^2 / (2 C2^2 dz^2))``, ``2 A C2^2 / (e dxy^2)`` with ``A = C1 R^2 / 16``."""
    c1, c2, c3 = coeffs
    floor = DOWNWASH_FLOOR * weight
    dz_max = radius / 4.0 * np.sqrt(c1 / floor)
    narrow = max(abs(c3), radius) * np.sqrt(2.0 * np.log(max(thrust_max / floor, 1.0)))
    wide = np.sqrt(2.0 * c1 * radius**2 / 16.0 * c2**2 / (np.e * floor))
    return float(dz_max), float(max(narrow, wide))


def downwash_cutoff(weight: float, thrust_max: float) -> float:
    """The Gaussian exponent past which a drone giving at most ``thrust_max`` (N, all its rotors)
    pushes one of ``weight`` by less than ``DOWNWASH_FLOOR`` of it: ``ln(thrust_max / floor)``."""
    return float(np.log(max(thrust_max / (DOWNWASH_FLOOR * weight), 1.0)))


@kernel
def downwash_kernel(pos, pairs, thrust, radius, c1, c2, c3, dz_max, x_max, out, force):  # pragma: no cover
    """``out`` (N,) = the summed downward push on each drone from the drones above it, each giving
    ``thrust`` (N,) newtons (0: rotors still, nothing blown), over ``pairs`` (P, 2): every pair of
    drones within the law's horizontal reach of each other (e.g. :class:`bmo3d.core.cells.NearPairs`
    over x, y: O(N) for a swarm of bounded density). Each drone's pushes are summed in the pairs' order;
    the sum is taken off the z of ``force`` (N, 3) where that is not empty. A pair whose Gaussian's
    exponent ``dxy^2 / (2 beta^2)`` passes ``x_max`` is left out (:func:`downwash_cutoff`: its push is
    under the floor whatever the upper drone's thrust)."""
    for k in range(pos.shape[0]):
        out[k] = 0.0
    for q in range(pairs.shape[0]):
        i, j = pairs[q, 0], pairs[q, 1]
        dz = pos[j, 2] - pos[i, 2]
        if dz < 0.0:  # i is the one above
            i, j, dz = j, i, -dz
        if dz <= 0.0 or dz > dz_max or thrust[j] <= 0.0:
            continue
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        beta = max(abs(c2 * dz + c3), radius)
        x = 0.5 * (dx * dx + dy * dy) / (beta * beta)
        if x > x_max:
            continue
        r = radius / (4.0 * dz)
        out[i] += min(c1 * r * r, thrust[j]) * np.exp(-x)
    if force.shape[0]:
        for k in range(pos.shape[0]):
            force[k, 2] -= out[k]


@kernel
def rotor_kernel(  # pragma: no cover
    omega, kf, xpos, xmat, body, z_offset, radius, ground_coeff, power_scale, power_add, total, gain, power, force,
    pos, xy,
):  # fmt: skip
    """One pass over N drones with rotor speeds ``omega`` (N, 4; thrust ``kf omega^2``) whose bodies
    ``body`` (N,) have their poses in MuJoCo's ``xpos`` / ``xmat``: ``pos`` (N, 3) and ``xy`` (N, 2)
    their positions (for the effects that follow); ``total`` (N,) the summed thrust;
    ``gain`` (N,) the ground effect's :func:`ground_effect_gain` at the rotors' height (the body's z
    plus ``z_offset``; ``ground_coeff`` 0: none); ``force`` (N, 3) that gain times the total along the
    body z axis; ``power`` (N,) the rotors' ideal induced power times ``power_scale`` plus
    ``power_add`` (W: the battery's draw, :func:`bmo3d.sim.battery.induced_power` over an efficiency
    plus the avionics)."""
    q = radius / 4.0
    for i in range(omega.shape[0]):
        b = body[i]
        pos[i, 0], pos[i, 1], pos[i, 2] = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        xy[i, 0], xy[i, 1] = xpos[b, 0], xpos[b, 1]
        t, p = 0.0, 0.0
        for k in range(omega.shape[1]):
            tk = kf * (omega[i, k] * omega[i, k])
            t += tk
            if tk > 0.0:
                p += tk * np.sqrt(tk)
        total[i] = t
        power[i] = p * power_scale + power_add
        g = 0.0
        if ground_coeff != 0.0:
            r = q / max(xpos[b, 2] + z_offset, 1e-6)
            g = min(ground_coeff * r * r, GROUND_GAIN_MAX)
        gain[i] = g
        for a in range(3):
            force[i, a] = g * t * xmat[b, 3 * a + 2]
