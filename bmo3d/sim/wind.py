"""Wind: a mean wind, Dryden turbulence and discrete gusts, a function of place and time.

Every robot at a point feels the same air: the turbulence is a frozen field carried downwind at the
mean speed (Taylor's hypothesis; at 0.5 m/s when calm), drawn as a sum of random Fourier modes whose
wavenumbers along the wind follow the Dryden spectra (MIL-F-8785C, MIL-HDBK-1797): longitudinal
``Phi_u = sigma^2 (2 L / pi) / (1 + (L W)^2)``, lateral and vertical
``Phi_v = sigma^2 (L / pi) (1 + 3 (L W)^2) / (1 + (L W)^2)^2``. With K modes of random phase,
``u = sigma sqrt(2 / K) sum_k cos(W_k s + kt_k . y + phi_k)``, the expected correlation along the
wind is the Dryden one exactly: ``exp(-r / L)`` (u), ``(1 - r / 2L) exp(-r / L)`` (v, w). The
longitudinal wavenumbers are Cauchy draws, the others are drawn from the lateral spectrum by
rejection; the transverse ones (kt) are Cauchy at the same scale. The vertical component's scale is
half the horizontal one's (near the ground L_w is small, MIL-HDBK-1797). The cosines are taken in single
precision of phases reduced in double (each within about 1e-7 of the double one: 1e-7 of sigma sqrt(2 K)
at most), a tenth of the time.

Gusts: the "1 - cosine" shape of MIL-F-8785C, ``(V / 2) (1 - cos(pi xi / d))`` rising over the ramp
length d and falling over the next, along the wind, their fronts sweeping downwind at the advection
speed and crossing the origin at seeded Poisson times.
"""

from __future__ import annotations

import bisect

import numpy as np

from bmo3d.core.jit import kernel
from bmo3d.sim.physics_cfg import WindCfg

#: Advection speed of the turbulence and gusts in calm air (m/s).
CALM_ADVECTION = 0.5


def dryden_correlation(r: np.ndarray, length: float, lateral: bool) -> np.ndarray:
    """The Dryden correlation coefficient at separation ``r`` (m) along the wind."""
    x = np.abs(np.asarray(r, dtype=float)) / length
    return (1.0 - 0.5 * x) * np.exp(-x) if lateral else np.exp(-x)


def _lateral_wavenumbers(rng: np.random.Generator, k: int, length: float) -> np.ndarray:
    """``k`` draws from the Dryden lateral spectrum (rejection from a Cauchy proposal, accepted with
    probability (1 + 3 x^2) / (3 (1 + x^2)) >= 1/3)."""
    out = np.empty(0)
    while len(out) < k:
        x = rng.standard_cauchy(3 * k)
        keep = rng.random(3 * k) < (1.0 + 3.0 * x * x) / (3.0 * (1.0 + x * x))
        out = np.concatenate([out, x[keep]])
    return out[:k] / length


@kernel
def turbulence_phases(p, along, across, shift, wn, wa, wz, phase, out):  # pragma: no cover
    """``out`` (N, 3, K) float32: each mode's phase at points ``p`` (N, 3), reduced to [-pi, pi] in double
    precision (so the single-precision cosine that follows loses nothing to the argument's size).

    Component c's mode k (along the wind, across it, up) has the phase ``wn[c, k] s + wa[c, k] a +
    wz[c, k] z + phase[c, k]`` with ``s = p . along - shift`` and ``a = p . across``."""
    two_pi, turns = 2.0 * np.pi, 0.5 / np.pi
    for i in range(p.shape[0]):
        s = (p[i, 0] * along[0] + p[i, 1] * along[1] + p[i, 2] * along[2]) - shift
        a = p[i, 0] * across[0] + p[i, 1] * across[1] + p[i, 2] * across[2]
        z = p[i, 2]
        for c in range(3):
            for k in range(wn.shape[1]):
                th = ((wn[c, k] * s + wa[c, k] * a) + wz[c, k] * z) + phase[c, k]
                out[i, c, k] = th - two_pi * np.floor(th * turns + 0.5)


@kernel
def turbulence_sum(cosines, along, across, amp, out):  # pragma: no cover
    """``out`` (N, 3): ``amp`` times each component's sum of ``cosines`` (N, 3, K), in the world frame."""
    for i in range(cosines.shape[0]):
        u0, u1, u2 = 0.0, 0.0, 0.0
        for k in range(cosines.shape[2]):
            u0 += cosines[i, 0, k]
            u1 += cosines[i, 1, k]
            u2 += cosines[i, 2, k]
        u0, u1, u2 = amp * u0, amp * u1, amp * u2
        for d in range(3):
            out[i, d] = u0 * along[d] + u1 * across[d]
        out[i, 2] += u2


@kernel
def along_kernel(p, along, out):  # pragma: no cover
    """``out`` (N,) = each point's distance along the wind, ``p . along``; returns the largest ``|out|``."""
    top = 0.0
    for i in range(p.shape[0]):
        out[i] = (p[i, 0] * along[0] + p[i, 1] * along[1]) + p[i, 2] * along[2]
        top = max(top, abs(out[i]))
    return top


@kernel
def gust_kernel(s, fronts, advection, t, d, speed, span, out):  # pragma: no cover
    """``out`` (N,) += each front's "1 - cosine" gust at the points ``s`` (N,) metres along the wind;
    the fronts crossed the origin at times ``fronts``; those more than ``span`` away reach no point."""
    for k in range(fronts.shape[0]):
        if abs(t - fronts[k]) * advection > span:
            continue
        shift = advection * (t - fronts[k])
        for i in range(s.shape[0]):
            xi = shift - s[i]
            if 0.0 <= xi <= 2.0 * d:
                out[i] += 0.5 * speed * (1.0 - np.cos(np.pi * xi / d))


@kernel
def wind_sum_kernel(cosines, along, across, amp, mean, gust, out):  # pragma: no cover
    """``out`` (N, 3): the wind, ``amp`` times each component's sum of ``cosines`` (N, 3, K) in the world
    frame (:func:`turbulence_sum`), plus the ``mean`` (3,) and the ``gust`` (N,) along the wind."""
    turbulence_sum(cosines, along, across, amp, out)
    for i in range(out.shape[0]):
        for d in range(3):
            out[i, d] = (out[i, d] + mean[d]) + gust[i] * along[d]


class WindField:
    """The air's velocity ``at(points (N, 3), t) -> (N, 3)`` (world frame, m/s) for one seeded run."""

    def __init__(self, cfg: WindCfg, rng: np.random.Generator):
        self.cfg = cfg
        a = np.deg2rad(cfg.direction_deg)
        self.along = np.array([np.cos(a), np.sin(a), 0.0])  # (3,) downwind
        self.across = np.array([-np.sin(a), np.cos(a), 0.0])
        self._up = np.array([0.0, 0.0, 1.0])
        self.mean_w = cfg.speed * self.along
        self.advection = max(cfg.speed, CALM_ADVECTION)
        k, length = cfg.modes, cfg.length_scale
        scales = (length, length, 0.5 * length)  # u, v, w
        self._wn = np.stack(  # (3, K) wavenumbers along the wind
            [
                rng.standard_cauchy(k) / scales[0],
                _lateral_wavenumbers(rng, k, scales[1]),
                _lateral_wavenumbers(rng, k, scales[2]),
            ]
        )
        wt = rng.standard_cauchy((3, k, 2)) / np.array(scales)[:, None, None]  # across, up
        self._wa, self._wz = np.ascontiguousarray(wt[:, :, 0]), np.ascontiguousarray(wt[:, :, 1])
        self._phase = rng.uniform(0.0, 2.0 * np.pi, (3, k))
        self._amp = cfg.turbulence * np.sqrt(2.0 / k)
        self._cos = np.empty((0, 3, k), dtype=np.float32)  # (N, 3, K) the modes' phases, then cosines
        self._gust_rng = rng.spawn(1)[0]
        self._gusts: list[float] = []  # front crossing times, in order
        self._gust_until = -np.inf  # gusts are drawn up to this time

    def _cosines(self, p: np.ndarray, t: float) -> np.ndarray:
        """(N, 3, K) float32: the cosine of each mode's phase at points ``p`` (N, 3) (a buffer reused)."""
        if len(self._cos) != len(p):
            self._cos = np.empty((len(p), 3, self.cfg.modes), dtype=np.float32)
        c = self._cos
        turbulence_phases(p, self.along, self.across, self.advection * t, self._wn, self._wa, self._wz, self._phase, c)
        np.cos(c, out=c)  # numpy's vectorised single-precision cosine: a tenth of the double one's time
        return c

    def turbulence(self, points: np.ndarray, t: float) -> np.ndarray:
        """(N, 3) the turbulent part (components along the wind, across it and up, in the world frame)."""
        p = np.ascontiguousarray(points, dtype=float)
        out = np.zeros((len(p), 3))
        if self.cfg.turbulence != 0.0:
            turbulence_sum(self._cosines(p, t), self.along, self.across, self._amp, out)
        return out

    def _draw_gusts(self, until: float) -> None:
        rate = self.cfg.gusts_per_minute / 60.0
        if self._gust_until == -np.inf:
            self._gust_until = 0.0
        while self._gust_until <= until:
            self._gust_until += float(self._gust_rng.exponential(1.0 / rate))
            self._gusts.append(self._gust_until)

    def gust(self, points: np.ndarray, t: float) -> np.ndarray:
        """(N,) the gusts' speed along the wind at ``points`` (m/s)."""
        p = np.ascontiguousarray(points, dtype=float)
        out = np.zeros(len(p))
        if self.cfg.gusts_per_minute == 0.0 or self.cfg.gust_speed == 0.0 or len(p) == 0:
            return out
        d = self.cfg.gust_length
        s = np.empty(len(p))
        # a gust lasts 2 d / c at a point: the robots see the fronts that cross the origin within
        # (extent + 2 d) / c of now
        span = 2.0 * d + along_kernel(p, self.along, s)
        self._draw_gusts(t + span / self.advection)
        reach = 1.01 * span / self.advection  # the fronts (in order) that can be near now, and a margin
        lo, hi = bisect.bisect_left(self._gusts, t - reach), bisect.bisect_right(self._gusts, t + reach)
        gust_kernel(s, np.asarray(self._gusts[lo:hi]), self.advection, t, d, self.cfg.gust_speed, span, out)
        return out

    def at(self, points: np.ndarray, t: float) -> np.ndarray:
        """(N, 3) wind velocity at ``points`` (world frame) at time ``t``."""
        p = np.ascontiguousarray(points, dtype=float)
        g = self.gust(p, t)
        if self.cfg.turbulence == 0.0:
            return (np.zeros((len(p), 3)) + self.mean_w) + g[:, None] * self.along
        out = np.empty((len(p), 3))
        wind_sum_kernel(self._cosines(p, t), self.along, self.across, self._amp, self.mean_w, g, out)
        return out
