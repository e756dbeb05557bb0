"""Benchmark fields have the paper's peak counts; moving fields move their peaks as described."""

import numpy as np
import pytest

from bmo3d.core.errors import BmoInputError
from bmo3d.fields import GaussianSources, Lamps, MovingField, Rastrigin, Schwefel, ThreePeaks, shifting_three_peaks
from bmo3d.fields.motion import Circle, Linear, Static, UpDown


def count_interior_maxima(field, n):
    lo, hi = field.bounds
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    z = field.value(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(n, n)
    c = z[1:-1, 1:-1]
    is_max = np.ones_like(c, dtype=bool)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx or dy:
                is_max &= c > z[1 + dx : n - 1 + dx, 1 + dy : n - 1 + dy]
    return int(is_max.sum())


@pytest.mark.parametrize("field, count", [(ThreePeaks(), 3), (Rastrigin(), 100), (Schwefel(), 15)])
def test_peak_counts_on_a_fine_grid_match_the_paper(field, count):
    assert count_interior_maxima(field, 1201) == count
    assert len(field.peaks()) == count


def test_three_peaks_maxima_are_matlabs():
    f = ThreePeaks()
    p = f.peaks()
    assert f.value(p) == pytest.approx([8.106, 3.777, 3.593], abs=1e-3)
    assert p[0] == pytest.approx([-0.009, 1.581], abs=1e-3)


def test_known_peaks_are_local_maxima():
    for f in (Rastrigin(), Schwefel()):
        p = f.peaks()
        v = f.value(p)
        h = 1e-3 * (f.bounds[1] - f.bounds[0])
        for d in np.array([[1, 0], [-1, 0], [0, 1], [0, -1]]):
            assert (f.value(p + d * h) < v).all()


def test_wrong_dimension_is_a_clear_error():
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        ThreePeaks().value(np.zeros((4, 3)))


def test_gaussian_sources_in_any_dimension():
    for d in (1, 3, 6):
        c = np.zeros((2, d))
        c[1, 0] = 3.0
        f = GaussianSources(c, amplitudes=[1.0, 0.5], widths=0.5)
        assert f.dim == d
        assert f.value(c) == pytest.approx([1.0, 0.5], abs=1e-6)
        assert np.array_equal(f.peaks(), c)


def test_lamp_light_is_brightest_straight_below_and_falls_with_distance():
    lamp = Lamps([Static([1.0, 1.0, 0.6])], [14.0])
    r = np.linspace(0, 1, 50)
    pts = np.stack([1 + r, np.ones_like(r)], axis=1)
    v = lamp.value(pts)
    assert np.all(np.diff(v) < 0)
    assert lamp.peaks() == pytest.approx(np.array([[1.0, 1.0]]))


def test_motions_linear_circle_updown():
    lin = Linear([0.0, 0.0], [1.0, 0.0], speed=0.1)
    assert lin.position(5.0) == pytest.approx([0.5, 0.0])
    assert lin.position(10.0) == pytest.approx([1.0, 0.0])
    assert lin.position(15.0) == pytest.approx([0.5, 0.0])  # and back
    c = Circle([0.0, 0.0], radius=2.0, speed=1.0)
    pts = np.array([c.position(t) for t in np.linspace(0, 10, 30)])
    assert np.linalg.norm(pts, axis=1) == pytest.approx(2.0)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert step.max() <= 10 / 29 + 1e-9  # chord <= arc at speed 1
    u = UpDown([0.0, 0.0, 1.0], amplitude=0.3, speed=0.1, axis=1)
    ys = np.array([u.position(t)[1] for t in np.linspace(0, 30, 301)])
    assert ys.max() == pytest.approx(0.3, abs=1e-6) and ys.min() == pytest.approx(-0.3, abs=1e-6)
    assert u.position(0.0) == pytest.approx([0.0, 0.0, 1.0])


def test_moving_field_carries_every_peak():
    f = MovingField(ThreePeaks(), Linear([0.0, 0.0], [1.0, 1.0], speed=0.01))
    p0, p1 = f.peaks(0.0), f.peaks(50.0)
    assert p1 - p0 == pytest.approx(
        np.full((3, 2), 0.5 / np.sqrt(2) * np.sqrt(2) / np.sqrt(2) * np.sqrt(2) / 2 * 2 / np.sqrt(2))
    )
    assert f.value(p1, 50.0) == pytest.approx(ThreePeaks().value(p0))


def test_shifting_three_peaks_moves_along_x_only():
    f = shifting_three_peaks(k=0.01)
    d = f.peaks(100.0) - f.peaks(0.0)
    assert d[:, 0] == pytest.approx(1.0)
    assert d[:, 1] == pytest.approx(0.0)


def test_bad_motion_parameters_are_reported_by_name():
    with pytest.raises(BmoInputError, match="motion.speed"):
        Linear([0, 0], [1, 0], speed=-1)
    with pytest.raises(BmoInputError, match="motion.radius"):
        Circle([0, 0], radius=0.0, speed=1)
