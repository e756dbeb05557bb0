"""The stateful swarm: the paper's 3-peaks result, determinism, bounds, dimensions, comm radius."""

import numpy as np
import pytest

from bmo3d.algorithm import scoring
from bmo3d.algorithm.swarm import BMOCfg, Swarm
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box, Sphere
from bmo3d.fields import GaussianSources, ThreePeaks
from bmo3d.fields.seismic import NorthPoleField


def test_three_peaks_all_captured_in_nine_of_ten_seeds_with_defaults():
    f = ThreePeaks()
    wins = 0
    for seed in range(10):
        s = Swarm(f, 50, seed=seed).run(500)
        wins += bool(scoring.peaks_captured(s.positions, f.peaks(), 0.1).all())
    assert wins >= 9


def test_same_seed_same_run_bit_for_bit():
    f = ThreePeaks()
    a = Swarm(f, 50, seed=4, record=True).run(100)
    b = Swarm(f, 50, seed=4, record=True).run(100)
    assert np.array_equal(a.positions, b.positions)
    assert a.history is not None and b.history is not None
    for k, v in a.history.arrays().items():
        assert np.array_equal(v, b.history.arrays()[k]), k
    c = Swarm(f, 50, seed=5).run(100)
    assert not np.array_equal(a.positions, c.positions)


def test_history_shapes():
    s = Swarm(ThreePeaks(), 20, seed=0, record=True).run(7)
    assert s.history is not None
    h = s.history.arrays()
    assert h["positions"].shape == (8, 20, 2)
    assert h["uv"].shape == h["fitness"].shape == h["lmates"].shape == (7, 20)


@pytest.mark.parametrize("mode", ["clip", "reflect"])
def test_box_bounds_keep_bflies_inside(mode):
    f = GaussianSources([[0.9, 0.9]], widths=0.3)  # a peak near the corner pulls Bflies to the wall
    box = Box(np.array([0.0, 0.0]), np.array([1.0, 1.0]), mode=mode)
    s = Swarm(f, 40, BMOCfg(step_size=0.3), space=box, seed=1).run(50)
    assert (s.positions >= 0).all() and (s.positions <= 1).all()


def test_reflect_mirrors_the_overshoot():
    box = Box(np.array([0.0]), np.array([1.0]), mode="reflect")
    assert box.contain(np.array([[1.2], [-0.3], [2.5]])) == pytest.approx(np.array([[0.8], [0.3], [0.5]]))


@pytest.mark.parametrize("dim", [1, 3])
def test_any_dimension_finds_its_sources(dim):
    c = np.zeros((2, dim))
    c[0, 0], c[1, 0] = -1.5, 1.5
    f = GaussianSources(c, amplitudes=[1.0, 0.9], widths=0.6, bounds=(np.full(dim, -3.0), np.full(dim, 3.0)))
    s = Swarm(f, 60, BMOCfg(step_size=0.02), seed=0).run(300)
    assert scoring.peaks_captured(s.positions, f.peaks(), 0.3).all()


def test_six_dimensions_climb_to_the_source():
    f = GaussianSources(np.full((1, 6), 1.0), widths=1.0, bounds=(np.full(6, -3.0), np.full(6, 3.0)))
    s = Swarm(f, 50, BMOCfg(step_size=0.02), seed=0)
    start = np.median(np.linalg.norm(s.positions - 1.0, axis=1))
    s.run(300)
    # The best Bfly never moves (it is its own l-mate), so the swarm gathers near the best start
    # and creeps on by overshoots: much closer, not on top of the source.
    assert np.median(np.linalg.norm(s.positions - 1.0, axis=1)) < 0.4 * start


def test_comm_range_limits_who_a_bfly_follows():
    s = Swarm(ThreePeaks(), 100, BMOCfg(comm_range=0.5), seed=0)
    x0 = s.positions.copy()
    s.step()
    followed = s.lmates != np.arange(100)
    assert followed.sum() > 10
    assert np.linalg.norm(x0 - x0[s.lmates], axis=1).max() <= 0.5


def test_sphere_swarm_stays_on_the_sphere_and_climbs_to_the_pole():
    s = Swarm(NorthPoleField(radius=1.0), 30, BMOCfg(step_size=0.02), space=Sphere(1.0), seed=0).run(300)
    r = np.linalg.norm(s.positions, axis=1)
    assert np.abs(r - 1).max() < 1e-9
    assert np.median(s.positions[:, 2]) > 0.99


def test_adaptive_step_reaches_closer_than_its_large_start_step():
    f = ThreePeaks()
    fixed = Swarm(f, 50, BMOCfg(step_size=0.05), seed=2).run(300)
    adapt = Swarm(f, 50, BMOCfg(step_size=0.05, adaptive_step=True, min_step=0.0025), seed=2).run(300)
    d_fixed = scoring.mean_distance_to_nearest_peak(fixed.positions, f.peaks())
    d_adapt = scoring.mean_distance_to_nearest_peak(adapt.positions, f.peaks())
    assert d_adapt < 0.5 * d_fixed


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"b1": 1.5}, "b1"),
        ({"b2": 1.0}, "b2"),
        ({"step_size": 0.0}, "step_size"),
        ({"comm_range": -1.0}, "comm_range"),
    ],
)
def test_bad_parameters_name_themselves(kw, key):
    with pytest.raises(BmoInputError, match=key):
        BMOCfg(**kw)


def test_too_few_agents_and_dimension_mismatch():
    with pytest.raises(BmoInputError, match="agents"):
        Swarm(ThreePeaks(), 1)
    with pytest.raises(BmoInputError, match="dim"):
        Swarm(ThreePeaks(), 10, space=Box(np.zeros(3), np.ones(3)))


def test_clusters_find_groups_without_knowing_peaks():
    rng = np.random.default_rng(0)
    pts = np.vstack([rng.normal([0, 0], 0.01, (20, 2)), rng.normal([1, 1], 0.01, (10, 2)), [[5.0, 5.0]]])
    labels, centers, sizes = scoring.clusters(pts, 0.1, min_size=2)
    assert sizes.tolist() == [20, 10]
    assert centers[0] == pytest.approx([0, 0], abs=0.02)
    assert labels[-1] == -1
