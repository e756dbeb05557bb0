"""How well a swarm did: sources detected, robots per source, the success test, tracking error, first
detection (:func:`score_frame` scores one moment, :func:`first_capture` folds moments), the CEC peak
ratio, clusters. The one place that scores a run: the mission loop
(``bmo3d run``), the bridge's flight summary and ``bmo3d optimize`` call it.

Pure functions of positions ``(N, D)`` and known peaks (a mission's sources) ``(P, D)``; ``distance``
is a function of two broadcastable point arrays: :func:`euclidean` by default, :func:`horizontal` for
robots on or over a plane (a mission's sources are found by the ground distance), ``Sphere(...).distance``
on a sphere (:func:`mission_distance` picks a mission's).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import KDTree


def euclidean(a, b):
    """Distance between matching points of ``a`` and ``b`` (broadcast), over all their coordinates."""
    return np.linalg.norm(a - b, axis=-1)


def horizontal(a, b):
    """Ground distance: over x and y only (or fewer when ``b`` has fewer coordinates)."""
    k = min(2, np.shape(b)[-1])
    return np.linalg.norm(a[..., :k] - b[..., :k], axis=-1)


def mission_distance(sphere=None) -> Callable:
    """The distance a mission is scored by: great-circle on its ``sphere`` (a :class:`~bmo3d.core.spaces.Sphere`),
    else :func:`horizontal`."""
    return horizontal if sphere is None else sphere.distance


#: Rows of a block in :func:`distances_to_peaks`: its broadcast temporary is (rows, P, D), not (N, P, D).
_BLOCK = 1 << 16


def distances_to_peaks(positions, peaks, distance=euclidean) -> np.ndarray:
    """``(N, P)`` distances from every Bfly to every peak (a block of rows at a time for large N)."""
    x, p = np.asarray(positions), np.asarray(peaks)[None, :, :]
    if len(x) <= _BLOCK:
        return distance(x[:, None, :], p)
    out = np.empty((len(x), p.shape[1]))
    for start in range(0, len(x), _BLOCK):
        out[start : start + _BLOCK] = distance(x[start : start + _BLOCK, None, :], p)
    return out


def agents_per_peak(positions, peaks, radius, distance=euclidean) -> np.ndarray:
    """``(P,)`` number of Bflies within ``radius`` of each peak."""
    return _within(distances_to_peaks(positions, peaks, distance), radius)


def peaks_captured(positions, peaks, radius, distance=euclidean) -> np.ndarray:
    """``(P,)`` bool: at least one Bfly within ``radius`` of the peak (the source is detected)."""
    return agents_per_peak(positions, peaks, radius, distance) > 0


def mean_distance_to_nearest_peak(positions, peaks, distance=euclidean) -> float:
    """Mean over Bflies of the distance to the nearest peak."""
    return float(distances_to_peaks(positions, peaks, distance).min(axis=1).mean())


def robot_rewards(positions, sources, radius: float, scale: float, distance=euclidean) -> np.ndarray:
    """``(N,)`` each robot's reward for a learning agent: 1 within ``radius`` of a source, else minus
    its distance to the nearest source over ``scale`` (the arena's size); 0 with no sources."""
    n = len(positions)
    if sources is None or len(sources) == 0:
        return np.zeros(n)
    d = distances_to_peaks(positions, sources, distance).min(axis=1)
    return np.where(d <= radius, 1.0, -d / scale)


@dataclass(frozen=True)
class FrameScore:
    """A mission's figures at one moment: ``robots_within`` (P,) the working robots within the
    detection radius of each source, ``success`` the mission's test, ``tracking_error`` the mean over
    sources of the distance to the nearest robot and ``robot_distance`` the mean over robots of the
    distance to the nearest source (both ``None`` without a robot or a source), and ``entered`` (N,)
    whether each working robot has been within the radius of a source by now."""

    robots_within: np.ndarray
    success: bool
    tracking_error: float | None
    robot_distance: float | None
    entered: np.ndarray

    @property
    def detected(self) -> np.ndarray:
        """``(P,)`` bool: a robot within the detection radius of the source."""
        return self.robots_within > 0


def score_frame(
    positions,
    peaks,
    radius,
    sources_detected: int | str = "all",
    robots: str = "any",
    distance=euclidean,
    entered=None,
) -> FrameScore:
    """Score the working robots' ``positions`` against the sources ``peaks`` at one moment.

    The success test: at least ``sources_detected`` sources (``"all"``: every one) have a robot
    within ``radius``; and, by ``robots``, nothing more (``"any"``), every robot within ``radius`` of
    one (``"all_within"``) or every robot within it now or in an earlier frame (``"all_entered"``;
    ``entered`` (N,) says who was before this frame). Nothing to find is not a success.
    """
    d = distances_to_peaks(positions, peaks, distance)
    nearest = d.min(axis=1) if d.shape[1] else np.full(len(d), np.inf)  # (N,) each robot's nearest source
    inside = nearest <= radius
    seen = inside if entered is None else np.asarray(entered, dtype=bool) | inside
    ok = False
    if d.shape[1] > 0:
        detected = int((d <= radius).any(axis=0).sum()) if len(d) else 0
        ok = detected >= (d.shape[1] if sources_detected == "all" else int(sources_detected))
        if robots != "any":
            ok = ok and len(d) > 0 and bool((inside if robots == "all_within" else seen).all())
    if d.size == 0:
        return FrameScore(_within(d, radius), ok, None, None, seen)
    return FrameScore(_within(d, radius), ok, float(d.min(axis=0).mean()), float(nearest.mean()), seen)


def first_capture(times: Iterable[float], detected: Iterable[np.ndarray]) -> dict[int, float]:
    """When each peak was first captured: ``{k: t}``, ``t`` the first of ``times`` whose ``detected``
    (``(P,)`` bool at that time; ``(T, P)`` or a list when the count changes, a peak being its index
    at that time) holds for peak ``k``; peaks never captured are left out."""
    first: dict[int, float] = {}
    for t, hit in zip(times, detected, strict=True):
        for k in np.nonzero(hit)[0]:
            first.setdefault(int(k), t)
    return first


def _within(d: np.ndarray, radius) -> np.ndarray:
    return (d <= radius).sum(axis=0)


def clusters(positions, link_radius: float, min_size: int = 1):
    """Groups the swarm forms without knowing the peaks: single linkage at ``link_radius``.

    Returns ``(labels (N,), centres (C, D), sizes (C,))``, clusters sorted by size, largest first;
    Bflies in clusters smaller than ``min_size`` get label -1.
    """
    x = np.asarray(positions, dtype=float)
    pairs = KDTree(x).query_pairs(link_radius, output_type="ndarray")
    n = len(x)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, raw = connected_components(graph, directed=False)
    sizes = np.bincount(raw)
    order = np.argsort(-sizes, kind="stable")
    keep = order[sizes[order] >= min_size]
    remap = np.full(len(sizes), -1)
    remap[keep] = np.arange(len(keep))
    labels = remap[raw]
    centers = np.array([x[labels == k].mean(axis=0) for k in range(len(keep))]).reshape(-1, x.shape[1])
    return labels, centers, sizes[keep]


#: The accuracies of the CEC niching competition's peak ratio.
PEAK_RATIO_ACCURACIES = (1e-1, 1e-2, 1e-3, 1e-4)


def _best_near(positions, fitness, peaks, radius, distance) -> np.ndarray:
    """``(P,)`` the highest fitness read by a Bfly within ``radius`` of each peak (-inf: none; NaN
    readings never count)."""
    fitness = np.asarray(fitness, dtype=float)
    near = (distances_to_peaks(positions, peaks, distance) <= radius) & ~np.isnan(fitness)[:, None]  # (N, P)
    return np.where(near, fitness[:, None], -np.inf).max(axis=0, initial=-np.inf)


def peaks_found(positions, fitness, peaks, peak_values, radius, accuracy, distance=euclidean) -> np.ndarray:
    """``(P,)`` bool: some Bfly lies within ``radius`` of the peak with a fitness within ``accuracy``
    of the peak's value (``peak_value - fitness <= accuracy``; a reading above the listed value counts).
    """
    best = _best_near(positions, fitness, peaks, radius, distance)
    return (np.asarray(peak_values, dtype=float) - best) <= accuracy


def peak_ratio(
    positions, fitness, peaks, peak_values, radius, accuracies=PEAK_RATIO_ACCURACIES, distance=euclidean
) -> dict[str, float]:
    """The CEC niching competition's peak ratio at each accuracy: the fraction of the known peaks
    found (:func:`peaks_found`). Keys are the accuracies as strings (``"0.1"``, ``"0.01"``, ...).

    With ``radius`` below half the smallest distance between peaks no Bfly counts for two of them.
    Every listed peak counts, each against its own value (CEC lists only the global ones; on fields
    whose peaks are all equal the two agree). ``fitness`` is what each Bfly reads where it is.
    """
    pk = np.asarray(peaks, dtype=float)
    if len(pk) == 0:
        return {str(a): float("nan") for a in accuracies}
    gap = np.asarray(peak_values, dtype=float) - _best_near(positions, fitness, pk, radius, distance)
    return {str(a): float((gap <= a).mean()) for a in accuracies}
