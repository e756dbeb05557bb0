"""Uploaded lists as the autopilot uses them: AUTO flying the mission, the fence as geometry, rally points.

Positions of mission items are read the way the vehicles report theirs (about the swarm origin, so a
latitude and longitude read from GLOBAL_POSITION_INT and sent back land where they were read);
relative and terrain altitudes are above the vehicle's home. World frame ENU metres throughout.
"""

from __future__ import annotations

import math

import numpy as np

from bmo3d.mavlink import frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.mission_rules import RELATIVE_FRAMES
from bmo3d.mavlink.missions import Item

#: A waypoint counts as reached within this (m); both autopilots default to about 1-2 m.
ACCEPT_M = 1.0

_POLY_IN, _POLY_OUT = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
_CIRCLE_IN, _CIRCLE_OUT = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def item_point_w(item: Item, home_w: np.ndarray, here_w: np.ndarray, swarm_origin, home_amsl: float) -> np.ndarray:
    """Where an item points, world ENU (3,); latitude and longitude 0 mean "here", as both autopilots read it."""
    if item.x == 0 and item.y == 0:
        xy = here_w[:2]
    else:
        ned = frames.geodetic_to_ned(item.lat, item.lon, home_amsl, swarm_origin)
        xy = frames.ned_to_enu(ned)[:2]
    z = float(item.z)
    if not math.isfinite(z):
        up = here_w[2]
    elif item.frame in RELATIVE_FRAMES:
        up = home_w[2] + z
    else:  # AMSL
        up = home_w[2] + (z - home_amsl)
    return np.array([xy[0], xy[1], up])


class FenceShapes:
    """One vehicle's uploaded fence: inclusion and exclusion polygons and circles, world ENU."""

    def __init__(self, items: list[Item], swarm_origin, inclusion_any: bool):
        self.polygons: list[tuple[bool, np.ndarray]] = []  # (inclusion, (K, 2) vertices)
        self.circles: list[tuple[bool, np.ndarray, float]] = []  # (inclusion, centre (2,), radius)
        self.inclusion_any = inclusion_any
        k = 0
        while k < len(items):
            it = items[k]
            if it.command in (_POLY_IN, _POLY_OUT):
                n = int(it.params[0]) if math.isfinite(it.params[0]) else 0
                run = items[k : k + n]
                whole = n >= 3 and len(run) == n and all(r.command == it.command and r.params[0] == n for r in run)
                vertices = np.array([self._xy(r, swarm_origin) for r in run]) if whole else np.zeros((0, 2))
                if whole and np.isfinite(vertices).all():  # PX4 stores broken polygons; its geofence skips them
                    self.polygons.append((it.command == _POLY_IN, vertices))
                k += max(n, 1) if whole else 1
                continue
            if it.command in (_CIRCLE_IN, _CIRCLE_OUT):
                centre, radius = self._xy(it, swarm_origin), float(it.params[0])
                if np.isfinite(centre).all() and math.isfinite(radius) and radius > 0:
                    self.circles.append((it.command == _CIRCLE_IN, centre, radius))
            k += 1

    @staticmethod
    def _xy(it: Item, origin) -> np.ndarray:
        return frames.ned_to_enu(frames.geodetic_to_ned(it.lat, it.lon, origin[2], origin))[:2]

    def __bool__(self) -> bool:
        return bool(self.polygons or self.circles)

    def contains(self, p_xy: np.ndarray) -> np.ndarray:
        """Whether each of the points ``(..., 2)`` lies inside this fence."""
        p = np.asarray(p_xy, dtype=float)
        inside_in, any_in = [], False
        outside_ex = np.ones(p.shape[:-1], dtype=bool)
        shapes = [(inc, _in_polygon(p, v)) for inc, v in self.polygons]
        shapes += [(inc, np.linalg.norm(p - c, axis=-1) <= r) for inc, c, r in self.circles]
        for inclusion, inside in shapes:
            if inclusion:
                any_in = True
                inside_in.append(inside)
            else:
                outside_ex &= ~inside
        if not any_in:
            return outside_ex
        inc = np.any(inside_in, axis=0) if self.inclusion_any else np.all(inside_in, axis=0)
        return inc & outside_ex


def _in_polygon(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Even-odd rule for points ``(..., 2)`` against the polygon with vertices ``v`` (K, 2)."""
    x, y = p[..., 0:1], p[..., 1:2]
    x0, y0 = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (np.sum(crosses & (x < xc), axis=-1) % 2) == 1


def rally_points_w(items: list[Item], swarm_origin) -> np.ndarray:
    """(K, 2) the rally points' ground positions, world ENU."""
    points = np.array([FenceShapes._xy(it, swarm_origin) for it in items]).reshape(-1, 2)
    return points[np.isfinite(points).all(axis=1)]  # PX4 stores any number; a point that is none is no spot
