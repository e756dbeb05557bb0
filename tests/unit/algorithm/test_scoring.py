"""Scoring's building blocks against their definitions, on random swarms (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bmo3d.algorithm import scoring

swarms = st.tuples(st.integers(0, 40), st.integers(0, 6), st.integers(1, 3), st.integers(0, 2**32 - 1))


@settings(max_examples=60, deadline=None)
@given(swarms, st.integers(1, 7))
def test_distances_in_blocks_are_the_broadcast_distances(shape, block):
    n, p, d, seed = shape
    rng = np.random.default_rng(seed)
    x, peaks = rng.normal(size=(n, d)), rng.normal(size=(p, d))
    whole = scoring.euclidean(x[:, None, :], peaks[None, :, :])
    old, scoring._BLOCK = scoring._BLOCK, block
    try:
        got = scoring.distances_to_peaks(x, peaks)
    finally:
        scoring._BLOCK = old
    assert got.shape == (n, p)
    np.testing.assert_array_equal(got, whole)


@settings(max_examples=80, deadline=None)
@given(swarms, st.floats(0.05, 2.0))
def test_peak_ratio_is_its_definition(shape, radius):
    """A peak is found at accuracy a when some Bfly within the radius reads at most a below its value;
    NaN readings never count."""
    n, p, d, seed = shape
    rng = np.random.default_rng(seed)
    x, peaks = rng.normal(size=(n, d)), rng.normal(size=(p, d))
    values = rng.normal(size=p)
    below = 10.0 ** rng.uniform(-5, 0, size=n)  # readings a little under some peak's value
    fitness = values[rng.integers(0, p, size=n)] - below if p else rng.normal(size=n)
    fitness[rng.random(n) < 0.2] = np.nan
    got = scoring.peak_ratio(x, fitness, peaks, values, radius)
    near = scoring.euclidean(x[:, None, :], peaks[None, :, :]) <= radius
    for a in scoring.PEAK_RATIO_ACCURACIES:
        with np.errstate(invalid="ignore"):
            found = (near & ((values[None, :] - fitness[:, None]) <= a)).any(axis=0)
        want = float(found.mean()) if p else float("nan")
        assert (np.isnan(want) and np.isnan(got[str(a)])) or got[str(a)] == want
        if p:
            assert (scoring.peaks_found(x, fitness, peaks, values, radius, a) == found).all()
