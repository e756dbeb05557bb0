"""The compiled BMO kernels against the plain loops: the same l-mates and the same S_j, bit for bit.

Every path is exercised: dense and neighbour lists (with a radius), serial and threaded, several
summation blocks (so that small swarms already cross block boundaries) and several candidate blocks.
"""

import contextlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bmo3d.algorithm import bmo
from bmo3d.algorithm.reference import lmates_loop


@contextlib.contextmanager
def knobs(**values):
    old = {k: getattr(bmo, k) for k in values}
    for k, v in values.items():
        setattr(bmo, k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            setattr(bmo, k, v)


def normalisers_loop(x, radius=None):
    """S_j as the reference sums it (blocks of SUM_BLOCK, each in index order)."""
    from bmo3d.algorithm.reference import _dist

    n = len(x)
    out = []
    for j in range(n):
        s = 0.0
        for b0 in range(0, n, bmo.SUM_BLOCK):
            part = 0.0
            for k in range(b0, min(n, b0 + bmo.SUM_BLOCK)):
                if k != j:
                    d = _dist(x[j], x[k])
                    if radius is None or d <= radius:
                        part += 1.0 / d
            s += part
        out.append(s)
    return np.array(out)


@st.composite
def states(draw):
    n = draw(st.integers(1, 40))
    dim = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, dim))
    if draw(st.booleans()):  # coincident Bflies
        x[rng.integers(0, n, n // 2)] = x[0]
    if draw(st.booleans()):  # a lattice: many equal distances
        x = np.round(x, 1)
    levels = draw(st.sampled_from([3, 5, 1000]))  # few values: many ties
    uv = rng.integers(0, levels, n).astype(float)
    f = rng.integers(0, levels, n).astype(float)
    scale = draw(st.sampled_from([1.0, 1e-120, 1e120, -1.0]))  # the pruning bound at its limits
    uv = uv * scale if scale > 0 else uv - 2.0  # negative UV: scores <= 0 still choose
    radius = draw(st.sampled_from([None, None, 0.3, 0.7, 1e-10]))
    heard = rng.random((n, n)) > 0.3 if draw(st.integers(0, 3)) == 0 else None
    return uv, f, x, radius, heard


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    states(),
    st.sampled_from([1, 3, 7, 256]),
    st.sampled_from([None, 1, 5]),
    st.sampled_from(["auto", "always", "never"]),
    st.sampled_from([0, 10**9]),
)
def test_kernel_matches_the_plain_loop(state, sum_block, chunk, lists, serial_below):
    uv, f, x, radius, heard = state
    with knobs(SUM_BLOCK=sum_block, NEIGHBOUR_LISTS=lists, SERIAL_BELOW=serial_below):
        got = bmo.select_lmates(uv, f, x, radius=radius, heard=heard, chunk=chunk)
        want = lmates_loop(uv, f, x, radius=radius, heard=heard)
        assert np.array_equal(got, want)
        assert np.array_equal(bmo.share_normalisers(x, radius), normalisers_loop(x, radius))


def _bench_state(n, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, 3))
    f = np.exp(-np.sum(x**2, axis=1))
    uv = bmo.update_uv(rng.uniform(0, 10, n), f, 0.3, 25.0)
    return uv, f, x


@pytest.mark.parametrize("radius", [None, 0.6])
def test_threaded_serial_dense_and_lists_agree_bit_for_bit_across_blocks(radius):
    uv, f, x = _bench_state(2500)
    results = []
    for serial_below in (0, 10**9):
        for lists in ["never", "always"] if radius else ["never"]:
            with knobs(SERIAL_BELOW=serial_below, NEIGHBOUR_LISTS=lists):
                results.append((bmo.select_lmates(uv, f, x, radius=radius), bmo.share_normalisers(x, radius)))
    for lm, s in results[1:]:
        assert np.array_equal(lm, results[0][0])
        assert np.array_equal(s, results[0][1])  # S_j bit for bit, whatever the path
    assert (results[0][0] != np.arange(len(uv))).sum() > 1000


def test_deterministic_for_a_seed_and_the_same_as_the_loop_on_a_bench_state():
    uv, f, x = _bench_state(700, seed=3)  # 700 > SUM_BLOCK: the blocks of S_j are crossed
    first = bmo.select_lmates(uv, f, x)
    for _ in range(3):
        assert np.array_equal(bmo.select_lmates(uv, f, x), first)
    with knobs(SERIAL_BELOW=0):
        assert np.array_equal(bmo.select_lmates(uv, f, x), first)
    assert np.array_equal(first, lmates_loop(uv, f, x))


def test_radius_lists_hold_pairs_on_the_boundary():
    # Points exactly `radius` apart count (d <= radius), whatever the k-d tree's own rounding.
    x = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.4, 0.0], [0.3, 0.4, 0.0]])
    uv = np.array([1.0, 2.0, 3.0, 4.0])
    f = np.array([1.0, 2.0, 3.0, 4.0])
    r = float(np.sqrt(0.3**2 + 0.4**2))  # d(0, 3) as the kernels compute it
    for lists in ("always", "never"):
        with knobs(NEIGHBOUR_LISTS=lists):
            got = bmo.select_lmates(uv, f, x, radius=r)
            assert np.array_equal(got, lmates_loop(uv, f, x, radius=r))
            assert np.array_equal(bmo.share_normalisers(x, r), normalisers_loop(x, r))


def test_received_normalisers_sum_in_the_same_order():
    rng = np.random.default_rng(9)
    x = rng.uniform(0, 1, (40, 2))
    valid = ~np.eye(40, dtype=bool)
    with knobs(SUM_BLOCK=7):
        assert np.array_equal(bmo.received_share_normalisers(x, x, valid), bmo.share_normalisers(x))


def test_empty_and_single_swarms():
    for n in (0, 1):
        x = np.zeros((n, 3))
        assert bmo.select_lmates(np.ones(n), np.ones(n), x).tolist() == list(range(n))
        assert bmo.select_lmates(np.ones(n), np.ones(n), x, radius=1.0).tolist() == list(range(n))
        assert bmo.share_normalisers(x).tolist() == [0.0] * n


def lmates_numpy(uv, f, x, s, radius=None):
    """The choice with every score computed (N x N): an exact check for larger swarms."""
    d = np.maximum(np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=2)), bmo.MIN_DISTANCE)
    score = (1.0 / d) * bmo._received_weights(uv, s)[None, :]
    ok = (uv[None, :] > uv[:, None]) & (f[None, :] > f[:, None])
    if radius is not None:
        ok &= d <= radius
    score = np.where(ok, score, -np.inf)
    best = np.argmax(score, axis=1)  # the first maximum: ties to the lower index
    return np.where(ok.any(axis=1), best, np.arange(len(uv)))


@pytest.mark.parametrize("chunk", [None, 1, 8])
def test_pruned_choice_equals_every_score_computed(chunk):
    # Many candidates per row and many near-ties between them: the pruning bound must never
    # drop a candidate that would have won.
    uv, f, x = _bench_state(1500, seed=11)
    s = bmo.share_normalisers(x)
    assert np.array_equal(bmo.select_lmates(uv, f, x, chunk=chunk), lmates_numpy(uv, f, x, s))
    q = np.round(x, 1)  # a lattice with coincident points: exact ties in distance
    uq = np.round(uv)
    fq = np.round(f, 1)
    sq = bmo.share_normalisers(q)
    assert np.array_equal(bmo.select_lmates(uq, fq, q, chunk=chunk), lmates_numpy(uq, fq, q, sq))
    assert np.array_equal(
        bmo.select_lmates(uq, fq, q, radius=1.0, chunk=chunk),
        lmates_numpy(uq, fq, q, bmo.share_normalisers(q, 1.0), radius=1.0),
    )


@pytest.mark.parametrize("dim", [1, 2, 4])
def test_tree_choice_in_other_dimensions_equals_every_score_computed(dim):
    # D < 3 runs the D = 3 kernels on zero-padded coordinates, D > 3 the generic loops.
    rng = np.random.default_rng(dim)
    x = rng.uniform(-3, 3, (1200, dim))
    f = np.exp(-np.sum(x**2, axis=1))
    uv = bmo.update_uv(rng.uniform(0, 10, 1200), f, 0.3, 25.0)
    with knobs(SUM_BLOCK=60):  # several tiles, eight-row groups and leftover rows
        assert np.array_equal(bmo.share_normalisers(x[:400]), normalisers_loop(x[:400]))
    for leaf in (None, 2, 64):
        got = bmo.select_lmates(uv, f, x, chunk=leaf)
        assert np.array_equal(got, lmates_numpy(uv, f, x, bmo.share_normalisers(x)))
    q = np.round(x, 1)  # ties in distance and coincident points
    assert np.array_equal(bmo.select_lmates(uv, f, q, chunk=4), lmates_numpy(uv, f, q, bmo.share_normalisers(q)))


def test_results_do_not_depend_on_the_number_of_threads():
    import numba

    uv, f, x = _bench_state(3000, seed=5)
    first = (bmo.select_lmates(uv, f, x), bmo.share_normalisers(x))
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        single = (bmo.select_lmates(uv, f, x), bmo.share_normalisers(x))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(first[0], single[0])
    assert np.array_equal(first[1], single[1])


def test_serial_and_threaded_kernels_have_their_own_disk_cache_entries():
    # numba's cache keys a kernel by its name and line, not by parallel=: the same name would let
    # the serial twin load the threaded code (or the reverse), whichever was saved last.
    assert len(bmo._TWINS) == 5
    for threaded, serial in bmo._TWINS.values():
        assert serial.py_func.__qualname__ != threaded.py_func.__qualname__
        assert threaded.targetoptions.get("parallel") and not serial.targetoptions.get("parallel")
