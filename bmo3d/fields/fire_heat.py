"""The heat that quadrotors sense above a :class:`~bmo3d.fields.fire.Wildfire`, and fire-search metrics.

:class:`FireHeatField` is a 3-D field: at a point (x, y, z) the heat is the sum, over burning cells,
of a Gaussian kernel that widens with height and drifts downwind (see :class:`Plume`). It is
computed per CA step as separable 1-D convolutions of the burning grid at a few fixed heights,
then sampled bilinearly in x, y and linearly in z, so one evaluation costs O(N) whatever the fire's
size. Several fire fronts give several peaks that move as the fire spreads.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import KDTree

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._components import components
from bmo3d.fields._polygons import cluster_agents
from bmo3d.fields.base import Field
from bmo3d.fields.fire import BURNING, BURNT, Wildfire, _number


@dataclass(frozen=True)
class Plume:
    """How heat spreads above the fire: a Gaussian per burning cell that widens and drifts with height.

    At height z the kernel has ``sigma(z) = sigma0 + spread * z`` metres and peak
    ``(sigma0 / sigma(z))^2`` (the heat through each level stays the same), and its centre is
    carried downwind by ``wind_speed * z / updraft`` metres (the plume rises at ``updraft`` m/s).
    Heights between ``levels`` are interpolated linearly; above the last level it is held.
    """

    sigma0: float = 15.0
    spread: float = 0.5
    updraft: float = 3.0
    levels: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 80.0, 160.0)

    def sigma(self, z):
        return self.sigma0 + self.spread * np.asarray(z, float)


def _gauss_blur(grid: np.ndarray, sigma_cells: float) -> np.ndarray:
    """``sum over cells c of grid[c] exp(-|x - c|^2 / (2 sigma^2))`` at every cell centre (unnormalised)."""
    r = int(np.ceil(4 * sigma_cells))
    x = np.arange(-r, r + 1, dtype=float)
    k = np.exp(-0.5 * (x / sigma_cells) ** 2)
    out = ndimage.correlate1d(grid, k, axis=0, mode="constant")
    return ndimage.correlate1d(out, k, axis=1, mode="constant")


class FireHeatField(Field):
    """Heat intensity (dimensionless; one isolated burning cell gives ~1 at ground) over a wildfire.

    ``peaks(t)``: the centroids of the burning clusters (cells joined by chains less than
    ``cluster_gap`` m apart, see :meth:`Wildfire.clusters`), carried downwind by the plume
    drift at ``survey_altitude`` and placed at that altitude: where a survey at that height finds
    each cluster's heat maximum.
    """

    dim = 3
    name = "fire"

    def __init__(
        self, fire: Wildfire, plume: Plume | None = None, survey_altitude: float = 30.0, cluster_gap: float = 30.0
    ):
        self.fire = fire
        self.cluster_gap = _number("fire.cluster_gap", cluster_gap, 0)
        self.plume = plume or Plume()
        pl = self.plume
        _number("fire.plume.sigma0", pl.sigma0, 0, strict=True)
        _number("fire.plume.spread", pl.spread, 0)
        _number("fire.plume.updraft", pl.updraft, 0, strict=True)
        lv = np.asarray(pl.levels, float)
        if lv.ndim != 1 or len(lv) < 1 or lv[0] != 0 or np.any(np.diff(lv) <= 0):
            raise BmoInputError(f"fire.plume.levels: expected increasing heights starting at 0, got {pl.levels!r}")
        self.levels = lv
        self.survey_altitude = _number("fire.survey_altitude", survey_altitude, 0)
        h, w = fire.shape
        lo = np.array([*fire.origin, 0.0])
        self.bounds = (lo, lo + np.array([w * fire.cell, h * fire.cell, max(lv[-1], self.survey_altitude)]))
        wind = fire.wind_speed * np.array([np.cos(fire.wind_direction), np.sin(fire.wind_direction)])
        self._drift = wind / pl.updraft  # metres downwind per metre of height
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()

    def _stack(self, t: float) -> np.ndarray:
        """(L, H, W) heat at each of the plume levels, for the CA step current at ``t`` (cached)."""
        k = self.fire.step_index(t)
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        burning = self.fire.burning(t).astype(float)
        s = self.plume.sigma(self.levels)
        stack = np.stack([_gauss_blur(burning, si / self.fire.cell) * (self.plume.sigma0 / si) ** 2 for si in s])
        self._cache[k] = stack
        if len(self._cache) > 8:
            self._cache.popitem(last=False)
        return stack

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        p = self._points(points)
        stack = self._stack(t)
        lv = self.levels
        z = np.clip(p[:, 2], 0.0, lv[-1])
        if len(lv) == 1:
            lo = hi = np.zeros(len(p), int)
            frac = np.zeros(len(p))
        else:
            lo = np.clip(np.searchsorted(lv, z, side="right") - 1, 0, len(lv) - 2)
            hi = lo + 1
            frac = (z - lv[lo]) / (lv[hi] - lv[lo])
        samples = np.empty((len(lv), len(p)))
        for li, zl in enumerate(lv):  # a handful of heights, each vectorised over all points
            xy = p[:, :2] - zl * self._drift - self.fire.origin
            coords = [xy[:, 1] / self.fire.cell - 0.5, xy[:, 0] / self.fire.cell - 0.5]
            samples[li] = ndimage.map_coordinates(stack[li], coords, order=1, mode="constant", cval=0.0)
        idx = np.arange(len(p))
        return (1 - frac) * samples[lo, idx] + frac * samples[hi, idx]

    def peaks(self, t: float = 0.0) -> np.ndarray:
        c = self.fire.cluster_centroids(t, self.cluster_gap) + self.survey_altitude * self._drift
        return np.column_stack([c, np.full(len(c), self.survey_altitude)])


def _horizontal_hits(peaks: np.ndarray, positions: np.ndarray, radius: float) -> np.ndarray:
    """(P,) bool: some drone within ``radius`` (horizontally) of each peak."""
    if len(peaks) == 0 or len(positions) == 0:
        return np.zeros(len(peaks), bool)
    d = np.linalg.norm(peaks[:, None, :2] - positions[None, :, :2], axis=2)  # (P, N)
    return (d <= radius).any(axis=1)


def clusters_with_drone(field: FireHeatField, positions: np.ndarray, t: float, radius: float) -> np.ndarray:
    """(P,) bool, one per burning cluster at ``t``: a drone (N, 3) is within ``radius`` m horizontally."""
    return _horizontal_hits(field.peaks(t), np.asarray(positions, float), radius)


def coverage_over_time(field: FireHeatField, times, positions, radius: float) -> dict[str, np.ndarray]:
    """Per time (T,): ``clusters`` burning and ``covered`` (with a drone within ``radius``); positions (T, N, 3)."""
    times = np.asarray(times, float)
    positions = np.asarray(positions, float)
    covered = np.array([clusters_with_drone(field, positions[k], t, radius).sum() for k, t in enumerate(times)])
    clusters = np.array([len(field.peaks(t)) for t in times])
    return {"clusters": clusters, "covered": covered}


def time_to_detection(field: FireHeatField, times, positions, radius: float) -> np.ndarray:
    """(K,) first time each ignition was detected (NaN: never); positions (T, N, 3) at ``times`` (T,).

    Ignition k is detected when a drone is within ``radius`` m (horizontally) of the centroid of a
    burning cluster that lies in the burn scar (burning or burnt cells) grown from ignition k.
    """
    fire = field.fire
    times = np.asarray(times, float)
    positions = np.asarray(positions, float)
    first = np.full(len(fire.ignition_cells), np.nan)
    r, c = fire.ignition_cells.T
    for k, t in enumerate(times):  # over time steps; everything inside is vectorised
        state = fire.state(t)
        scar, _ = components((state == BURNING) | (state == BURNT))
        labels, n = fire.clusters(t, field.cluster_gap)
        if n == 0:
            continue
        hit = clusters_with_drone(field, positions[k], t, radius)  # (P,)
        # The scar label of each burning cluster: any of its cells will do.
        cluster_scar = ndimage.maximum(scar, labels, np.arange(1, n + 1)).astype(int)
        detected_scars = set(cluster_scar[hit].tolist())
        new = np.isnan(first) & np.isin(scar[r, c], list(detected_scars)) & (scar[r, c] > 0)
        first[new] = t
    return first


def false_detections(
    field: FireHeatField, positions, t: float, radius: float, link: float | None = None, min_agents: int = 3
) -> int:
    """Groups of ``min_agents`` or more drones (single linkage at ``link`` m, default ``radius``)
    whose horizontal centroid is farther than ``radius`` m from every burning cell at ``t``
    (after the plume drift at the survey altitude)."""
    positions = np.asarray(positions, float)
    groups = cluster_agents(positions[:, :2], radius if link is None else link, min_agents)
    if not groups:
        return 0
    centers = np.array([positions[g, :2].mean(axis=0) for g in groups])  # (G, 2)
    rows, cols = np.nonzero(field.fire.burning(t))
    if len(rows) == 0:
        return len(groups)
    cells = field.fire.cell_centers(rows, cols) + field.survey_altitude * field._drift  # (M, 2)
    d = KDTree(cells).query(centers)[0]
    return int((d > radius).sum())
