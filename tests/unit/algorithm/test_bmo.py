"""The paper's four phases: exact equations, the l-mate rule against a plain loop, memory bounds."""

import tracemalloc

import numpy as np
import pytest

from bmo3d.algorithm import bmo
from bmo3d.algorithm.reference import iteration_loop, lmates_loop


def test_update_uv_is_the_paper_equation_and_never_negative():
    uv = np.array([10.0, 1.0, 0.0])
    f = np.array([0.5, -1.0, 2.0])
    new = bmo.update_uv(uv, f, 0.3, 25.0)
    assert new == pytest.approx([0.3 * 10 + 25 * 0.5, 0.0, 50.0])


def test_distribute_uv_shares_each_uv_by_inverse_distance():
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (7, 3))
    uv = rng.uniform(0, 5, 7)
    r = bmo.distribute_uv(uv, x)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = 2, 5
    inv_j = 1 / d[j][np.arange(7) != j]
    assert r[i, j] == pytest.approx(uv[j] * (1 / d[i, j]) / inv_j.sum())
    assert np.allclose(np.diag(r), 0.0)  # no Bfly keeps a share of its own UV
    assert r.sum(axis=0) == pytest.approx(uv)  # each Bfly gives out exactly its UV


def test_worked_example_skips_the_first_in_order_when_its_uv_is_not_larger():
    # Bfly 0 receives most UV from 1 (the nearest) but 1's own UV is smaller: 0 skips it for 2.
    x = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 0.0], [-3.0, 0.0]])
    uv = np.array([5.0, 4.0, 6.0, 1.0])
    f = np.array([1.0, 2.0, 2.0, 0.0])
    r = bmo.distribute_uv(uv, x)
    assert np.argmax(r[0]) == 1
    lm = bmo.select_lmates(uv, f, x)
    assert lm[0] == 2
    assert lm[2] == 2  # the best Bfly is its own l-mate
    assert (lm == lmates_loop(uv, f, x)).all()


def _random_state(rng, trial):
    n = int(rng.integers(2, 40))
    d = int(rng.integers(1, 5))
    x = rng.uniform(-1, 1, (n, d))
    if trial % 3 == 0:  # coincident Bflies
        x[rng.integers(0, n, n // 2)] = x[0]
    if trial % 2 == 0:  # a lattice: many equal distances
        x = np.round(x, 1)
    uv = rng.integers(0, 4, n).astype(float)  # few values: many ties
    f = rng.integers(0, 4, n).astype(float)
    return uv, f, x


@pytest.mark.parametrize("chunk", [None, 1, 3, 7])
def test_select_lmates_matches_the_plain_loop_on_many_random_states(chunk):
    rng = np.random.default_rng(12345)
    for trial in range(150):
        uv, f, x = _random_state(rng, trial)
        assert np.array_equal(bmo.select_lmates(uv, f, x, chunk=chunk), lmates_loop(uv, f, x)), trial


@pytest.mark.slow
def test_chunked_and_single_pass_agree_on_large_swarm():
    rng = np.random.default_rng(7)
    x = rng.uniform(-3, 3, (3000, 3))
    uv = rng.uniform(0, 10, 3000)
    f = rng.uniform(0, 1, 3000)
    assert np.array_equal(bmo.select_lmates(uv, f, x), bmo.select_lmates(uv, f, x, chunk=3000))


@pytest.mark.slow
def test_lmates_respect_the_communication_radius():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, (300, 2))
    uv = rng.uniform(0, 10, 300)
    f = rng.uniform(0, 1, 300)
    lm = bmo.select_lmates(uv, f, x, radius=1.5, chunk=64)
    d = np.linalg.norm(x - x[lm], axis=1)
    assert d.max() <= 1.5
    assert (lm != np.arange(300)).sum() > 50  # and many still found one


def test_selection_memory_stays_far_below_n_squared():
    n = 20_000  # an N x N float64 matrix would be 3.2 GB
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, (n, 3))
    uv = rng.uniform(0, 10, n)
    f = np.exp(-np.sum(x**2, axis=1))
    tracemalloc.start()
    bmo.select_lmates(uv, f, x)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1 << 30
    assert peak < 0.05 * n * n * 8


def test_move_takes_exact_steps_and_own_mates_stay():
    x = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [1.0, 1.0, 1.0]])
    lm = np.array([1, 1, 0])
    new = bmo.move(x, lm, 0.5)
    assert new[0] == pytest.approx([0.3, 0.4, 0.0])
    assert new[1] == pytest.approx(x[1])
    assert np.linalg.norm(new[2] - x[2]) == pytest.approx(0.5)


def test_move_on_sphere_is_a_geodesic_step_that_stays_on_the_sphere():
    rng = np.random.default_rng(2)
    v = rng.normal(size=(50, 3))
    x = 2.0 * v / np.linalg.norm(v, axis=1)[:, None]
    lm = rng.integers(0, 50, 50)
    new = bmo.move_on_sphere(x, lm, 0.1, radius=2.0)
    assert np.abs(np.linalg.norm(new, axis=1) / 2.0 - 1).max() < 1e-12
    moved = lm != np.arange(50)
    arc = 2.0 * np.arccos(np.clip(np.sum(new * x, axis=1) / 4.0, -1, 1))
    assert arc[moved] == pytest.approx(0.1, abs=1e-9)
    # and toward the mate: the angle to the mate shrinks
    before = np.arccos(np.clip(np.sum(x * x[lm], axis=1) / 4, -1, 1))
    after = np.arccos(np.clip(np.sum(new * x[lm], axis=1) / 4, -1, 1))
    assert (after[moved] < before[moved] + 1e-12).all()


def test_a_whole_iteration_matches_the_loop_version():
    rng = np.random.default_rng(5)
    x = rng.uniform(-1, 1, (60, 3))
    uv = rng.uniform(0, 3, 60)
    f = rng.uniform(0, 1, 60)
    u2, l2, p2 = iteration_loop(uv, f, x, 0.3, 25, 0.01)
    u1 = bmo.update_uv(uv, f, 0.3, 25)
    l1 = bmo.select_lmates(u1, f, x)
    assert np.array_equal(l1, l2)
    assert np.allclose(bmo.move(x, l1, 0.01), p2, atol=1e-15)


def test_selection_from_received_messages_equals_the_global_rule_when_nothing_is_lost():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(2, 30))
        x = rng.uniform(0, 1, (n, 2))
        uv = rng.integers(0, 5, n).astype(float)
        f = rng.integers(0, 5, n).astype(float)
        valid = ~np.eye(n, dtype=bool)
        s = bmo.received_share_normalisers(x, x, valid)
        assert np.array_equal(s, bmo.share_normalisers(x))
        got = bmo.select_lmates_received(uv, f, x, uv, f, x, s, valid)
        assert np.array_equal(got, bmo.select_lmates(uv, f, x))


def test_a_robot_chooses_only_among_messages_it_received():
    rng = np.random.default_rng(4)
    n = 12
    x = rng.uniform(0, 1, (n, 2))
    uv = rng.uniform(0, 10, n)
    f = rng.uniform(0, 1, n)
    valid = rng.random((n, n)) > 0.5
    np.fill_diagonal(valid, False)
    s = bmo.received_share_normalisers(x, x, valid)
    lm = bmo.select_lmates_received(uv, f, x, uv, f, x, s, valid)
    for i in range(n):
        assert lm[i] == i or valid[i, lm[i]]
