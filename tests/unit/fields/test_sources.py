"""Sources (bmo3d.fields.sources): Gaussian sources in any dimension, lamps brightest straight below."""

import numpy as np
import pytest

from bmo3d.fields import GaussianSources, Lamps
from bmo3d.fields.motion import Static


def test_gaussian_sources_in_any_dimension():
    for d in (1, 3, 6):
        c = np.zeros((2, d))
        c[1, 0] = 3.0
        f = GaussianSources(c, amplitudes=[1.0, 0.5], widths=0.5)
        assert f.dim == d
        assert f.value(c) == pytest.approx([1.0, 0.5], abs=1e-6)
        assert np.array_equal(f.peaks(), c)


def test_lamp_light_is_brightest_straight_below_and_falls_with_distance():
    lamp = Lamps([Static(np.array([1.0, 1.0, 0.6]))], [14.0])
    r = np.linspace(0, 1, 50)
    pts = np.stack([1 + r, np.ones_like(r)], axis=1)
    v = lamp.value(pts)
    assert np.all(np.diff(v) < 0)
    assert lamp.peaks() == pytest.approx(np.array([[1.0, 1.0]]))
