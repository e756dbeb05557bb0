"""Moving fields (bmo3d.fields.motion, bmo3d.fields.moving): the motions move their peaks as described."""

import numpy as np
import pytest

from bmo3d.core.errors import BmoInputError
from bmo3d.fields import MovingField, ThreePeaks, shifting_three_peaks
from bmo3d.fields.motion import Circle, Linear, UpDown


def test_motions_linear_circle_updown():
    lin = Linear(np.array([0.0, 0.0]), np.array([1.0, 0.0]), speed=0.1)
    assert lin.position(5.0) == pytest.approx([0.5, 0.0])
    assert lin.position(10.0) == pytest.approx([1.0, 0.0])
    assert lin.position(15.0) == pytest.approx([0.5, 0.0])  # and back
    c = Circle(np.array([0.0, 0.0]), radius=2.0, speed=1.0)
    pts = np.array([c.position(t) for t in np.linspace(0, 10, 30)])
    assert np.linalg.norm(pts, axis=1) == pytest.approx(2.0)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert step.max() <= 10 / 29 + 1e-9  # chord <= arc at speed 1
    u = UpDown(np.array([0.0, 0.0, 1.0]), amplitude=0.3, speed=0.1, axis=1)
    ys = np.array([u.position(t)[1] for t in np.linspace(0, 30, 301)])
    assert ys.max() == pytest.approx(0.3, abs=1e-6) and ys.min() == pytest.approx(-0.3, abs=1e-6)
    assert u.position(0.0) == pytest.approx([0.0, 0.0, 1.0])


def test_moving_field_carries_every_peak():
    f = MovingField(ThreePeaks(), Linear(np.array([0.0, 0.0]), np.array([1.0, 1.0]), speed=0.01))
    p0, p1 = f.peaks(0.0), f.peaks(50.0)
    assert p0 is not None and p1 is not None
    assert p1 - p0 == pytest.approx(
        np.full((3, 2), 0.5 / np.sqrt(2) * np.sqrt(2) / np.sqrt(2) * np.sqrt(2) / 2 * 2 / np.sqrt(2))
    )
    assert f.value(p1, 50.0) == pytest.approx(ThreePeaks().value(p0))


def test_shifting_three_peaks_moves_along_x_only():
    f = shifting_three_peaks(k=0.01)
    p0, p1 = f.peaks(0.0), f.peaks(100.0)
    assert p0 is not None and p1 is not None
    d = p1 - p0
    assert d[:, 0] == pytest.approx(1.0)
    assert d[:, 1] == pytest.approx(0.0)


def test_bad_motion_parameters_are_reported_by_name():
    with pytest.raises(BmoInputError, match="motion.speed"):
        Linear(np.array([0, 0]), np.array([1, 0]), speed=-1)
    with pytest.raises(BmoInputError, match="motion.radius"):
        Circle(np.array([0, 0]), radius=0.0, speed=1)
