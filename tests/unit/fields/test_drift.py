"""Drifting, spreading patches: advection with the current, diffusion, mass conservation."""

import numpy as np
import pytest

from bmo3d.algorithm.bmo import move, select_lmates, update_uv
from bmo3d.core.errors import BmoInputError
from bmo3d.fields.drift import DriftingPatches


def _field():
    return DriftingPatches(
        [[0.0, 0.0], [80.0, 20.0]], masses=[2.0, 1.0], sigma0=[5.0, 8.0], current=(0.3, -0.1), diffusivity=0.2
    )


def _grid(lo, hi, h):
    xs = np.arange(lo, hi, h) + h / 2
    gx, gy = np.meshgrid(xs, xs)
    return np.column_stack([gx.ravel(), gy.ravel()]), h * h


def test_center_follows_the_current():
    f = _field()
    for t in [0.0, 100.0, 600.0]:
        assert np.allclose(f.peaks(t), [[0.3 * t, -0.1 * t], [80 + 0.3 * t, 20 - 0.1 * t]])
    # The field's own mass centre, measured on a grid around patch 0, moves with the current.
    pts, area = _grid(-150, 350, 2.0)
    one = DriftingPatches([[0.0, 0.0]], sigma0=5.0, current=(0.3, -0.1), diffusivity=0.2)
    v = one.value(pts, 600.0)
    assert np.allclose((pts * v[:, None]).sum(0) / v.sum(), [180.0, -60.0], atol=1e-6)


def test_spread_grows_as_2dt():
    one = DriftingPatches([[0.0, 0.0]], sigma0=5.0, diffusivity=0.2)
    pts, _ = _grid(-200, 200, 2.0)
    for t in [0.0, 500.0, 2000.0]:
        v = one.value(pts, t)
        var_x = (pts[:, 0] ** 2 * v).sum() / v.sum()
        assert var_x == pytest.approx(25.0 + 2 * 0.2 * t, rel=1e-3)
    assert one.value(np.array([[0.0, 0.0]]), 2000.0)[0] < one.value(np.array([[0.0, 0.0]]), 0.0)[0] / 10


def test_mass_is_conserved():
    f = _field()
    pts, area = _grid(-300, 700, 2.5)
    for t in [0.0, 300.0, 1200.0]:
        assert f.value(pts, t).sum() * area == pytest.approx(3.0, rel=1e-6)
        assert f.mass(t).sum() == 3.0


def test_swarm_tracks_the_drifting_patch():
    f = DriftingPatches([[50.0, 50.0]], sigma0=10.0, current=(0.5, 0.0), diffusivity=0.5)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 100, (20, 2))
    uv = np.full(20, 10.0)
    for it in range(300):  # 1 s per iteration, robots at 1 m/s (faster than the 0.5 m/s current)
        v = f.value(x, float(it))
        uv = update_uv(uv, v, 0.3, 25.0)
        x = move(x, select_lmates(uv, v, x), 1.0)
    err = np.linalg.norm(x - f.peaks(299.0), axis=1)
    assert np.median(err) < 5.0


def test_bad_parameters():
    with pytest.raises(BmoInputError, match="drift.diffusivity: expected a number >= 0"):
        DriftingPatches([[0, 0]], diffusivity=-1)
    with pytest.raises(BmoInputError, match="drift.sigma0"):
        DriftingPatches([[0, 0]], sigma0=0.0)
    with pytest.raises(BmoInputError, match="drift.masses"):
        DriftingPatches([[0, 0], [1, 1]], masses=[1, 2, 3])
