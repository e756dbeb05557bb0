"""Plane geometry for detections: agent clusters, convex hulls, minimum-area rotated boxes, box IoU.

Rotated-box IoU clips one box by the other with Sutherland-Hodgman (exact for convex polygons)
and measures areas with the shoelace formula, so no polygon library is needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z of the cross product of two plane vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class RotatedBox:
    """A rectangle centred at (cx, cy) with its ``length`` side along ``heading`` (rad from +x)."""

    cx: float
    cy: float
    length: float
    width: float
    heading: float

    @property
    def area(self) -> float:
        return self.length * self.width

    def corners(self) -> np.ndarray:
        """The 4 corners (4, 2), counter-clockwise."""
        u = np.array([np.cos(self.heading), np.sin(self.heading)])
        v = np.array([-u[1], u[0]])
        hl, hw = self.length / 2, self.width / 2
        c = np.array([self.cx, self.cy])
        return np.array([c - hl * u - hw * v, c + hl * u - hw * v, c + hl * u + hw * v, c - hl * u + hw * v])


def cluster_agents(xy: np.ndarray, link: float, min_agents: int = 1) -> list[np.ndarray]:
    """Single-linkage groups of agents (N, 2) closer than ``link``; groups of >= ``min_agents``,
    largest first (ties: lowest first index), each as sorted agent indices."""
    xy = np.asarray(xy, float)
    if len(xy) == 0:
        return []
    if len(xy) == 1:
        labels = np.array([1])
    else:
        labels = fcluster(linkage(xy, "single"), t=link, criterion="distance")
    groups = [np.flatnonzero(labels == k) for k in np.unique(labels)]
    groups = [g for g in groups if len(g) >= min_agents]
    return sorted(groups, key=lambda g: (-len(g), g[0]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (M, 2) of points (N, 2), counter-clockwise, no repeated or collinear vertices
    (Andrew's monotone chain). Fewer than 3 distinct points come back as they are."""
    p = np.unique(np.asarray(points, float), axis=0)  # sorted by x, then y
    if len(p) < 3:
        return p

    def half(seq):
        out: list[np.ndarray] = []
        for q in seq:
            while len(out) >= 2 and _cross(out[-1] - out[-2], q - out[-2]) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    hull = np.array(lower[:-1] + upper[:-1])
    return hull if len(hull) >= 3 else p[[0, -1]]


def min_area_rect(points: np.ndarray, pad: float = 0.0) -> RotatedBox:
    """The minimum-area rectangle around points (N, 2) (rotating calipers over the hull edges),
    grown by ``pad`` on each of its sides. Heading is along the longer side, in [0, pi)."""
    hull = convex_hull(points)
    if len(hull) == 1:
        return RotatedBox(hull[0, 0], hull[0, 1], 2 * pad, 2 * pad, 0.0)
    if len(hull) == 2:
        d = hull[1] - hull[0]
        c = hull.mean(axis=0)
        return RotatedBox(c[0], c[1], np.hypot(*d) + 2 * pad, 2 * pad, float(np.arctan2(d[1], d[0]) % np.pi))
    edges = np.roll(hull, -1, axis=0) - hull
    ang = np.arctan2(edges[:, 1], edges[:, 0])  # (E,)
    cos, sin = np.cos(ang), np.sin(ang)
    u = hull[None, :, 0] * cos[:, None] + hull[None, :, 1] * sin[:, None]  # (E, M) along each edge
    v = -hull[None, :, 0] * sin[:, None] + hull[None, :, 1] * cos[:, None]
    area = (u.max(1) - u.min(1)) * (v.max(1) - v.min(1))
    k = int(np.argmin(area))
    lu, lv = u[k].max() - u[k].min(), v[k].max() - v[k].min()
    mu, mv = (u[k].max() + u[k].min()) / 2, (v[k].max() + v[k].min()) / 2
    cx, cy = mu * cos[k] - mv * sin[k], mu * sin[k] + mv * cos[k]
    heading = ang[k] if lu >= lv else ang[k] + np.pi / 2
    return RotatedBox(float(cx), float(cy), max(lu, lv) + 2 * pad, min(lu, lv) + 2 * pad, float(heading % np.pi))


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (shoelace) of a polygon (M, 2): positive when counter-clockwise."""
    poly = np.asarray(poly, float)
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def clip_polygon(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of polygon ``subject`` inside the convex CCW polygon ``clip``."""
    out = [np.asarray(q, float) for q in subject]
    clip = np.asarray(clip, float)
    for a, b in zip(clip, np.roll(clip, -1, axis=0), strict=True):
        if not out:
            break
        e = b - a
        inside = [_cross(e, q - a) >= 0 for q in out]
        nxt: list[np.ndarray] = []
        for i, q in enumerate(out):
            prev, pin = out[i - 1], inside[i - 1]
            if inside[i] != pin:  # the edge prev -> q crosses the clip line: add the crossing
                dp, dq = _cross(e, prev - a), _cross(e, q - a)
                nxt.append(prev + (q - prev) * (dp / (dp - dq)))
            if inside[i]:
                nxt.append(q)
        out = nxt
    return np.array(out).reshape(-1, 2)


def box_iou(a: RotatedBox, b: RotatedBox) -> float:
    """Intersection over union of two rotated boxes (0 when either has no area)."""
    if a.area <= 0 or b.area <= 0:
        return 0.0
    inter = abs(polygon_area(clip_polygon(a.corners(), b.corners())))
    return inter / (a.area + b.area - inter)


def match_boxes(pred: list[RotatedBox], truth: list[RotatedBox], iou_threshold: float) -> dict:
    """Greedy one-to-one matching by IoU (largest first); a pair matches at IoU >= threshold.

    Returns ``{"precision", "recall", "mean_iou", "matches": [(pred_i, truth_j, iou), ...]}``;
    precision is 1 with no predictions and recall is 1 with no truth (nothing was missed), and
    mean_iou is over matched pairs (0 when none).
    """
    iou = np.array([[box_iou(p, t) for t in truth] for p in pred]).reshape(len(pred), len(truth))
    matches = []
    if iou.size:
        order = np.argsort(-iou, axis=None, kind="stable")
        used_p, used_t = set(), set()
        for flat in order:
            i, j = divmod(int(flat), len(truth))
            if iou[i, j] < iou_threshold:
                break
            if i not in used_p and j not in used_t:
                used_p.add(i)
                used_t.add(j)
                matches.append((i, j, float(iou[i, j])))
    n = len(matches)
    return {
        "precision": n / len(pred) if pred else 1.0,
        "recall": n / len(truth) if truth else 1.0,
        "mean_iou": float(np.mean([m[2] for m in matches])) if matches else 0.0,
        "matches": matches,
    }
