"""GSO: the rules on small cases, determinism, chunking, and the 3-peaks capture rate."""

import numpy as np
import pytest

from bmo3d.algorithm import gso, scoring
from bmo3d.algorithm.gso import GSOCfg, GSOSwarm
from bmo3d.algorithm.swarm import History
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box, Sphere
from bmo3d.fields.benchmarks import ThreePeaks


def test_defaults_are_krishnanand_ghose_and_ranges_scale_with_the_domain():
    cfg = GSOCfg()
    assert (cfg.rho, cfg.gamma, cfg.beta, cfg.n_t, cfg.step_size, cfg.l0) == (0.4, 0.6, 0.08, 5, 0.03, 5.0)
    assert cfg.ranges(Box(np.array([-3, -3]), np.array([3, 3]))) == (3.0, 3.0)
    assert cfg.ranges(Box(np.array([0, 0]), np.array([100, 40]))) == (20.0, 20.0)
    assert cfg.ranges(Sphere(2.0)) == (2.0, 2.0)
    assert GSOCfg(sensor_range=1.0, initial_range=0.5).ranges(Box(np.array([0]), np.array([9]))) == (1.0, 0.5)
    assert GSOCfg.for_space(Box(np.array([0, 0]), np.array([600, 600]))).step_size == pytest.approx(3.0)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"rho": 1.5}, "rho"),
        ({"gamma": 0}, "gamma"),
        ({"beta": -1}, "beta"),
        ({"n_t": 0}, "n_t"),
        ({"n_t": 2.5}, "n_t"),
        ({"step_size": 0}, "step_size"),
        ({"step_size": float("nan")}, "step_size"),
        ({"l0": float("inf")}, "l0"),
        ({"sensor_range": -1}, "sensor_range"),
        ({"sensor_range": 1, "initial_range": 2}, "initial_range"),
        ({"range_fraction": 0}, "range_fraction"),
    ],
)
def test_bad_parameters_name_the_parameter(kw, name):
    with pytest.raises(BmoInputError, match=f"^{name}:"):
        GSOCfg(**kw)


def test_bad_swarm_inputs():
    with pytest.raises(BmoInputError, match="^agents:"):
        GSOSwarm(ThreePeaks(), 1)
    with pytest.raises(BmoInputError, match="^initial_range:"):
        GSOSwarm(ThreePeaks(), 5, GSOCfg(initial_range=4.0))  # r_s is 3 on [-3, 3]^2


def test_neighbours_are_brighter_and_within_range_and_the_draw_follows_the_cdf():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [5.0, 0.0]])
    lum = np.array([1.0, 2.0, 4.0, 9.0])
    ranges = np.full(4, 2.0)
    # Glowworm 0 sees 1 (gain 1) and 2 (gain 3), not 3 (too far): the CDF splits at u = 0.25.
    for u0, want in ((0.0, 1), (0.2499, 1), (0.25, 2), (0.999, 2)):
        chosen, counts = gso.select_neighbours(lum, x, ranges, np.array([u0, 0.5, 0.5, 0.5]))
        assert chosen[0] == want
    assert counts.tolist() == [2, 1, 0, 0]
    assert chosen[1] == 2 and chosen[2] == 2 and chosen[3] == 3  # no brighter neighbour: stays


def test_range_update_and_luciferin():
    r = gso.update_ranges(np.array([1.0, 2.9, 0.05]), np.array([0, 0, 9]), 3.0, 0.08, 5)
    assert r == pytest.approx([1.4, 3.0, 0.0])
    assert gso.update_luciferin(np.array([5.0]), np.array([2.0]), 0.4, 0.6) == pytest.approx([4.2])


def test_chunked_and_small_chunk_neighbourhoods_are_identical():
    rng = np.random.default_rng(3)
    n = 301
    x = rng.uniform(-3, 3, (n, 2))
    x[7] = x[8]  # coincident glowworms
    lum = rng.normal(size=n)
    lum[10] = lum[11]
    ranges = rng.uniform(0, 2, n)
    u = rng.random(n)
    ref = gso.select_neighbours(lum, x, ranges, u)
    for chunk in (1, 7, 64):  # 64 rows: more than 4 chunks, so the two-thread path runs too
        got = gso.select_neighbours(lum, x, ranges, u, chunk=chunk)
        np.testing.assert_array_equal(got[0], ref[0])
        np.testing.assert_array_equal(got[1], ref[1])


def test_same_seed_gives_the_same_run_and_history_has_the_swarm_shapes():
    a = GSOSwarm(ThreePeaks(), 30, seed=4, record=True).run(40)
    b = GSOSwarm(ThreePeaks(), 30, seed=4, record=True).run(40)
    c = GSOSwarm(ThreePeaks(), 30, seed=5).run(40)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.history is not None and b.history is not None
    np.testing.assert_array_equal(a.history.arrays()["lmates"], b.history.arrays()["lmates"])
    assert not np.array_equal(a.positions, c.positions)
    h = a.history.arrays()
    assert isinstance(a.history, History)
    assert h["positions"].shape == (41, 30, 2)
    assert h["uv"].shape == h["fitness"].shape == h["lmates"].shape == (40, 30)
    assert a.iteration == 40 and a.n == 30 and a.t == 40.0
    np.testing.assert_array_equal(a.luciferin, h["uv"][-1])
    assert np.all((a.ranges >= 0) & (a.ranges <= a.r_s))


def test_moves_are_one_step_toward_the_chosen_neighbour():
    s = GSOSwarm(ThreePeaks(), 40, seed=1, record=True).run(5)
    assert s.history is not None
    h = s.history.arrays()
    moved = np.linalg.norm(h["positions"][1:] - h["positions"][:-1], axis=2)  # (T, N)
    stays = h["lmates"] == np.arange(40)
    assert np.all(moved[stays] == 0.0)
    assert np.allclose(moved[~stays], 0.03)  # nobody reaches the clip walls in 5 steps from inside


def test_runs_on_a_sphere():
    from bmo3d.fields.sources import GaussianSources

    f = GaussianSources([[0.0, 0.0, 1.0]], widths=0.5)
    s = GSOSwarm(f, 20, GSOCfg(step_size=0.05), space=Sphere(1.0), seed=0).run(10)
    assert np.allclose(np.linalg.norm(s.positions, axis=1), 1.0)


def test_captures_the_three_peaks_with_100_glowworms_in_most_seeds():
    f = ThreePeaks()
    ok = [scoring.peaks_captured(GSOSwarm(f, 100, seed=s).run(200).positions, f.peaks(), 0.1).all() for s in range(10)]
    assert sum(ok) >= 8  # measured: 20 of 20 seeds (0-19)
