"""The polygon geometry under ship detection (bmo3d.fields._polygons): IoU, clipping, hulls, the minimum-area
rectangle.
"""

import numpy as np
import pytest

from bmo3d.fields._polygons import RotatedBox, box_iou, clip_polygon, convex_hull, min_area_rect, polygon_area


def test_polygon_geometry():
    a = RotatedBox(0, 0, 4, 2, 0.0)
    assert box_iou(a, a) == pytest.approx(1.0)
    assert box_iou(a, RotatedBox(2, 0, 4, 2, 0.0)) == pytest.approx(4 / 12)
    assert box_iou(a, RotatedBox(10, 0, 4, 2, 0.0)) == 0.0
    # A square and the same square turned 45 degrees: the octagon, area 8 (sqrt 2 - 1).
    sq, diamond = RotatedBox(0, 0, 2, 2, 0.0), RotatedBox(0, 0, 2, 2, np.pi / 4)
    inter = polygon_area(clip_polygon(sq.corners(), diamond.corners()))
    assert inter == pytest.approx(8 * (np.sqrt(2) - 1))
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (200, 2)) * [30, 4]
    turn = 0.6
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    box = min_area_rect(pts @ rot.T + [5, 7])
    assert box.heading == pytest.approx(turn, abs=0.05)
    assert box.length == pytest.approx(60, rel=0.05) and box.width == pytest.approx(8, rel=0.1)
    hull = convex_hull(pts)
    assert polygon_area(hull) > 0 and len(hull) < 30
