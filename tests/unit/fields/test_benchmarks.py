"""Benchmark fields (bmo3d.fields.benchmarks) have the paper's peak counts, at MATLAB's maxima."""

import numpy as np
import pytest

from bmo3d.fields import Rastrigin, Schwefel, ThreePeaks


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
        assert f.bounds is not None
        h = 1e-3 * (f.bounds[1] - f.bounds[0])
        for d in np.array([[1, 0], [-1, 0], [0, 1], [0, -1]]):
            assert (f.value(p + d * h) < v).all()


def test_wrong_dimension_is_a_clear_error():
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        ThreePeaks().value(np.zeros((4, 3)))
