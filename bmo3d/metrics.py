"""How well a swarm did: peaks captured, Bflies per peak, distances, tracking error, clusters.

Pure functions of positions ``(N, D)`` and known peaks ``(P, D)``; ``distance`` is a function of
two broadcastable point arrays (Euclidean by default; pass ``Sphere(...).distance`` on a sphere).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def _euclid(a, b):
    return np.linalg.norm(a - b, axis=-1)


def distances_to_peaks(positions, peaks, distance=_euclid) -> np.ndarray:
    """``(N, P)`` distances from every Bfly to every peak."""
    return distance(np.asarray(positions)[:, None, :], np.asarray(peaks)[None, :, :])


def agents_per_peak(positions, peaks, radius, distance=_euclid) -> np.ndarray:
    """``(P,)`` number of Bflies within ``radius`` of each peak."""
    return (distances_to_peaks(positions, peaks, distance) <= radius).sum(axis=0)


def peaks_captured(positions, peaks, radius, distance=_euclid) -> np.ndarray:
    """``(P,)`` bool: at least one Bfly within ``radius`` of the peak."""
    return agents_per_peak(positions, peaks, radius, distance) > 0


def mean_distance_to_nearest_peak(positions, peaks, distance=_euclid) -> float:
    """Mean over Bflies of the distance to the nearest peak."""
    return float(distances_to_peaks(positions, peaks, distance).min(axis=1).mean())


def tracking_error(positions, peaks, distance=_euclid) -> float:
    """Mean over peaks of the distance from the peak to the nearest Bfly (moving sources)."""
    return float(distances_to_peaks(positions, peaks, distance).min(axis=0).mean())


def first_capture(positions_over_time, peaks_over_time, radius, distance=_euclid) -> np.ndarray:
    """``(P,)`` index of the first frame where each peak is captured, -1 if never.

    ``positions_over_time`` ``(T, N, D)``; ``peaks_over_time`` ``(T, P, D)`` or ``(P, D)``.
    """
    pos = np.asarray(positions_over_time)
    pk = np.asarray(peaks_over_time)
    if pk.ndim == 2:
        pk = np.broadcast_to(pk, (pos.shape[0],) + pk.shape)
    hit = np.stack([peaks_captured(p, q, radius, distance) for p, q in zip(pos, pk, strict=True)])  # (T, P)
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)


def iterations_to_capture_all(positions_over_time, peaks_over_time, radius, distance=_euclid) -> int | None:
    """First frame at which every peak is captured at once, or ``None``."""
    pos = np.asarray(positions_over_time)
    pk = np.asarray(peaks_over_time)
    if pk.ndim == 2:
        pk = np.broadcast_to(pk, (pos.shape[0],) + pk.shape)
    for t in range(pos.shape[0]):
        if peaks_captured(pos[t], pk[t], radius, distance).all():
            return t
    return None


def clusters(positions, link_radius: float, min_size: int = 1):
    """Groups the swarm forms without knowing the peaks: single linkage at ``link_radius``.

    Returns ``(labels (N,), centres (C, D), sizes (C,))``, clusters sorted by size, largest first;
    Bflies in clusters smaller than ``min_size`` get label -1.
    """
    x = np.asarray(positions, dtype=float)
    pairs = cKDTree(x).query_pairs(link_radius, output_type="ndarray")
    n = len(x)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, raw = connected_components(graph, directed=False)
    sizes = np.bincount(raw)
    order = np.argsort(-sizes, kind="stable")
    keep = order[sizes[order] >= min_size]
    remap = np.full(len(sizes), -1)
    remap[keep] = np.arange(len(keep))
    labels = remap[raw]
    centres = np.array([x[labels == k].mean(axis=0) for k in range(len(keep))]).reshape(-1, x.shape[1])
    return labels, centres, sizes[keep]


#: The accuracies of the CEC niching competition's peak ratio.
PEAK_RATIO_ACCURACIES = (1e-1, 1e-2, 1e-3, 1e-4)


def peaks_found(positions, fitness, peaks, peak_values, radius, accuracy, distance=_euclid) -> np.ndarray:
    """``(P,)`` bool: some Bfly lies within ``radius`` of the peak with a fitness within ``accuracy``
    of the peak's value (``peak_value - fitness <= accuracy``; a reading above the listed value counts).
    """
    fitness = np.asarray(fitness, dtype=float)
    peak_values = np.asarray(peak_values, dtype=float)
    near = distances_to_peaks(positions, peaks, distance) <= radius  # (N, P)
    close = (peak_values[None, :] - fitness[:, None]) <= accuracy  # (N, P)
    return (near & close).any(axis=0)


def peak_ratio(
    positions, fitness, peaks, peak_values, radius, accuracies=PEAK_RATIO_ACCURACIES, distance=_euclid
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
    return {
        str(a): float(peaks_found(positions, fitness, pk, peak_values, radius, a, distance).mean()) for a in accuracies
    }
