"""A spreading wildfire (Alexandridis et al. 2008 cellular automaton) and the heat field above it.

The fire model is the stochastic cellular automaton of A. Alexandridis, D. Vakalis, C. I. Siettos
and G. V. Bafas, "A cellular automata model for forest fire spread prediction: The case of the
wildfire that swept through Spetses Island in 1990", Applied Mathematics and Computation 204 (2008)
453-464. Each cell is one of: no fuel, unburnt fuel, burning, burnt. A burning cell ignites each of
its 8 neighbours with probability

    p_burn = p_h (1 + p_veg) (1 + p_den) p_w p_s
    p_w    = exp(c1 V) exp(V c2 (cos theta - 1))   (V wind speed m/s, theta wind-to-spread angle)
    p_s    = exp(a theta_s)                         (theta_s slope angle in degrees, uphill > 0)

with the paper's fitted constants p_h = 0.58, c1 = 0.045 s/m, c2 = 0.131 s/m, a = 0.078 /deg.
The slope angle toward a neighbour is atan((E_target - E_source) / l), l the centre distance (the
cell size, times sqrt(2) on diagonals). A burning cell is burnt after ``burn_steps`` CA steps
(Alexandridis et al.: one step). Cells without fuel never burn, so a strip of them is a firebreak.

One addition, not in the paper: fuel moisture m (fraction) scales p_burn by ``max(0, 1 - m / m_x)``
with a moisture of extinction ``m_x`` (Rothermel's idea; default 0.3, so m = 0 leaves the model
unchanged). The CA step lasts ``step_seconds`` (default 60 s of simulated time; the paper calibrates
the step against the observed fire, so it is a parameter here).

Grids are (H, W) arrays, row i along +y (north), column j along +x (east); cell (i, j) has its
centre at ``origin + ((j + 0.5) l, (i + 0.5) l)``. Time is in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._components import components

NO_FUEL, FUEL, BURNING, BURNT = 0, 1, 2, 3

#: The 8 neighbour offsets (di, dj): (row, column) from a burning source to its target.
OFFSETS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def _number(name: str, value, lo: float | None = None, hi: float | None = None, strict: bool = False) -> float:
    """``value`` as a finite float in [lo, hi] (or (lo, ...) when ``strict``), else BmoInputError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise BmoInputError(f"{name}: expected a number, got {value!r}") from None
    bad = not np.isfinite(v) or (lo is not None and (v <= lo if strict else v < lo)) or (hi is not None and v > hi)
    if bad:
        rel = ">" if strict else ">="
        rng = f" {rel} {lo}" if lo is not None else ""
        rng += f" and <= {hi}" if hi is not None else ""
        raise BmoInputError(f"{name}: expected a number{rng}, got {value!r}")
    return v


def _grid(name: str, value, shape: tuple[int, int], lo: float, hi: float) -> np.ndarray:
    """A scalar or (H, W) array as an (H, W) float grid with values in [lo, hi]."""
    a = np.broadcast_to(np.asarray(value, dtype=float), shape) if np.ndim(value) == 0 else np.asarray(value, float)
    if a.shape != shape:
        raise BmoInputError(f"{name}: expected a number or an array of shape {shape}, got shape {a.shape}")
    if not np.all(np.isfinite(a)) or a.min() < lo or a.max() > hi:
        raise BmoInputError(f"{name}: expected values in [{lo}, {hi}], got [{a.min()}, {a.max()}]")
    return np.array(a)


@dataclass(frozen=True)
class AlexandridisModel:
    """Constants of the CA (defaults: Alexandridis et al. 2008, fitted to the Spetses fire)."""

    p_h: float = 0.58
    c1: float = 0.045  # s/m
    c2: float = 0.131  # s/m
    a: float = 0.078  # 1/degree
    moisture_extinction: float = 0.3  # addition: fuel moisture fraction at which nothing burns
    step_seconds: float = 60.0  # duration of one CA step
    burn_steps: int = 1  # CA steps a cell burns before it is burnt out


@dataclass(frozen=True)
class Landscape:
    """The terrain and fuel the fire burns through.

    ``elevation`` (H, W) in metres, ``cell_size`` in metres; ``fuel`` (H, W) bool (False: no fuel,
    e.g. a firebreak, road or lake; default all True); ``p_veg`` and ``p_den`` (Alexandridis'
    vegetation type and density terms, scalar or (H, W), in [-1, 1]); ``moisture`` in [0, 1].
    """

    elevation: np.ndarray
    cell_size: float = 10.0
    fuel: np.ndarray | None = None
    p_veg: float | np.ndarray = 0.0
    p_den: float | np.ndarray = 0.0
    moisture: float | np.ndarray = 0.0
    origin: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def flat(cls, width_m: float, height_m: float, cell_size: float = 10.0, **kw) -> Landscape:
        """A flat forest of ``width_m`` x ``height_m`` metres."""
        w = int(round(_number("fire.width_m", width_m, 0, strict=True) / cell_size))
        h = int(round(_number("fire.height_m", height_m, 0, strict=True) / cell_size))
        return cls(np.zeros((max(h, 1), max(w, 1))), cell_size, **kw)


class Wildfire:
    """The CA run forward from ``ignitions`` (K, 2) in metres, lazily, one seeded step at a time.

    ``wind_speed`` in m/s; ``wind_direction`` in radians, the direction the wind blows TOWARD,
    counter-clockwise from +x (east). The same seed gives the same fire, bit for bit, whatever
    order the times are queried in.
    """

    def __init__(
        self,
        landscape: Landscape,
        ignitions,
        wind_speed: float = 0.0,
        wind_direction: float = 0.0,
        model: AlexandridisModel | None = None,
        seed: int = 0,
    ):
        self.model = model or AlexandridisModel()
        m = self.model
        _number("fire.step_seconds", m.step_seconds, 0, strict=True)
        if int(m.burn_steps) != m.burn_steps or m.burn_steps < 1:
            raise BmoInputError(f"fire.burn_steps: expected an integer >= 1, got {m.burn_steps!r}")
        _number("fire.moisture_extinction", m.moisture_extinction, 0, strict=True)
        self.wind_speed = _number("fire.wind_speed", wind_speed, 0)
        self.wind_direction = _number("fire.wind_direction", wind_direction)
        elev = np.asarray(landscape.elevation, dtype=float)
        if elev.ndim != 2 or min(elev.shape) < 1 or not np.all(np.isfinite(elev)):
            raise BmoInputError(f"fire.elevation: expected a finite (H, W) grid, got shape {elev.shape}")
        self.shape = elev.shape
        self.cell = _number("fire.cell_size", landscape.cell_size, 0, strict=True)
        self.origin = np.asarray(landscape.origin, dtype=float).reshape(2)
        fuel = np.ones(self.shape, bool) if landscape.fuel is None else np.asarray(landscape.fuel, bool)
        if fuel.shape != self.shape:
            raise BmoInputError(f"fire.fuel: expected a bool grid of shape {self.shape}, got {fuel.shape}")
        veg = _grid("fire.p_veg", landscape.p_veg, self.shape, -1, 1)
        den = _grid("fire.p_den", landscape.p_den, self.shape, -1, 1)
        moist = _grid("fire.moisture", landscape.moisture, self.shape, 0, 1)
        factor = m.p_h * (1 + veg) * (1 + den) * np.maximum(0.0, 1 - moist / m.moisture_extinction)
        self._p = self._neighbour_probabilities(elev, factor)  # (8, H, W)
        self.elevation = elev
        ign = np.asarray(ignitions, dtype=float).reshape(-1, 2)
        self.ignition_cells = self.cells_of(ign)
        inside = (self.ignition_cells >= 0).all(1) & (self.ignition_cells < self.shape).all(1)
        if not inside.all():
            raise BmoInputError(f"fire.ignitions: {ign[~inside].tolist()} lie outside the landscape")
        state = np.where(fuel, FUEL, NO_FUEL).astype(np.int8)
        age = np.zeros(self.shape, np.int16)
        r, c = self.ignition_cells.T
        state[r, c] = np.where(fuel[r, c], BURNING, NO_FUEL)
        self.ignitions = ign
        self._rng = np.random.default_rng(seed)
        self._states = [state]
        self._age = age

    def _neighbour_probabilities(self, elev: np.ndarray, factor: np.ndarray) -> np.ndarray:
        """``P[k, i, j]``: chance that a burning cell at (i, j) - OFFSETS[k] ignites cell (i, j)."""
        m, h, w = self.model, *self.shape
        p = np.zeros((8, h, w))
        for k, (di, dj) in enumerate(OFFSETS):  # 8 whole-grid shifts, not a per-cell loop
            src = np.full((h, w), np.nan)
            src[max(di, 0) : h + min(di, 0), max(dj, 0) : w + min(dj, 0)] = elev[
                max(-di, 0) : h + min(-di, 0), max(-dj, 0) : w + min(-dj, 0)
            ]
            dist = self.cell * np.hypot(di, dj)
            slope_deg = np.degrees(np.arctan((elev - np.nan_to_num(src)) / dist))
            theta = np.arctan2(di, dj) - self.wind_direction  # spread direction vs wind
            v = self.wind_speed
            p_w = np.exp(m.c1 * v) * np.exp(v * m.c2 * (np.cos(theta) - 1))
            p[k] = np.where(np.isnan(src), 0.0, np.clip(factor * p_w * np.exp(m.a * slope_deg), 0, 1))
        return p

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        """Grid (row, column) of points (N, 2) in metres, (N, 2) int (may lie outside the grid)."""
        rc = np.floor((np.asarray(xy, float)[:, ::-1] - self.origin[::-1]) / self.cell)
        return rc.astype(int)

    def cell_centers(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Centres (N, 2) in metres of the cells (rows, cols)."""
        return self.origin + (np.stack([cols, rows], axis=-1) + 0.5) * self.cell

    def step_index(self, t: float) -> int:
        """The CA step that is current at time ``t`` seconds (0 before the fire starts)."""
        return max(0, int(np.floor(float(t) / self.model.step_seconds + 1e-9)))

    def _advance(self) -> None:
        s = self._states[-1]
        burning = s == BURNING
        h, w = self.shape
        keep = np.ones((h, w))  # probability that no burning neighbour ignites the cell
        for k, (di, dj) in enumerate(OFFSETS):
            shifted = np.zeros((h, w), bool)
            shifted[max(di, 0) : h + min(di, 0), max(dj, 0) : w + min(dj, 0)] = burning[
                max(-di, 0) : h + min(-di, 0), max(-dj, 0) : w + min(-dj, 0)
            ]
            keep *= np.where(shifted, 1.0 - self._p[k], 1.0)
        ignite = (s == FUEL) & (self._rng.random((h, w)) >= keep)
        age = np.where(burning, self._age + 1, 0).astype(np.int16)
        new = s.copy()
        new[burning & (age >= self.model.burn_steps)] = BURNT
        new[ignite] = BURNING
        self._age = np.where(new == BURNING, age, 0).astype(np.int16)
        self._states.append(new)

    def state(self, t: float) -> np.ndarray:
        """Cell states (H, W) int8 at time ``t`` s: NO_FUEL, FUEL, BURNING or BURNT."""
        k = self.step_index(t)
        while len(self._states) <= k:
            self._advance()
        return self._states[k]

    def burning(self, t: float) -> np.ndarray:
        """(H, W) bool: the cells on fire at time ``t``."""
        return self.state(t) == BURNING

    def clusters(self, t: float, gap: float = 0.0) -> tuple[np.ndarray, int]:
        """Burning clusters at ``t``: ``(labels (H, W), count)``, label 0 where nothing burns.

        Cells are in one cluster when 8-connected, or, with ``gap`` metres, when chains of burning
        cells less than ``gap`` apart join them (a ragged front is one front).
        """
        burning = self.burning(t)
        reach = int(np.ceil(_number("fire.cluster_gap", gap, 0) / self.cell))
        joined = ndimage.binary_dilation(burning, np.ones((3, 3)), iterations=reach // 2) if reach > 1 else burning
        labels, n = components(joined)
        labels = np.where(burning, labels, 0)
        present = np.unique(labels[labels > 0])  # dilation can merge, never split: relabel 1..n
        lookup = np.zeros(labels.max() + 1, int)
        lookup[present] = np.arange(1, len(present) + 1)
        return lookup[labels], len(present)

    def cluster_centroids(self, t: float, gap: float = 0.0) -> np.ndarray:
        """Ground centroids (P, 2) in metres of the burning clusters at time ``t`` (see :meth:`clusters`)."""
        labels, n = self.clusters(t, gap)
        if n == 0:
            return np.zeros((0, 2))
        rc = np.array(ndimage.center_of_mass(np.ones(self.shape), labels, np.arange(1, n + 1)))
        return self.origin + (rc[:, ::-1] + 0.5) * self.cell
