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


def test_the_success_test_and_first_detections_are_scored_from_frames():
    from bmo3d.algorithm.scoring import first_capture, horizontal, score_frame

    robots = np.array([[0.0, 0.0, 2.0], [5.0, 0.0, 2.0]])  # flying 2 m over the ground sources
    sources = np.array([[0.0, 0.1], [9.0, 0.0]])
    now = score_frame(robots, sources, 0.5, distance=horizontal)
    assert now.robots_within.tolist() == [1, 0] and not now.success
    assert now.tracking_error == (0.1 + 4.0) / 2 and now.robot_distance == (0.1 + 4.0) / 2
    assert score_frame(robots, sources, 0.5, 1, distance=horizontal).success
    assert not score_frame(robots, sources, 0.5, 1, "all_within", horizontal).success
    empty = score_frame(robots, sources[:0], 0.5, distance=horizontal)  # nothing to find is no success
    assert not empty.success and empty.tracking_error is None
    # sources that come and go (fire clusters) count by their index at the time
    frames = [sources[:1] + [3.0, 0.0], sources[:1], np.vstack([sources, [5.0, 0.2]])]
    seen = [score_frame(robots, f, 0.5, distance=horizontal).detected for f in frames]
    assert first_capture([1.0, 2.0, 3.0], seen) == {0: 2.0, 2: 3.0}
    # robot by robot: who has been within the radius of a source so far
    got, before = [], None
    for f in frames:
        before = score_frame(robots, f, 0.5, distance=horizontal, entered=before).entered
        got.append(before.tolist())
    assert got == [[False, False], [True, False], [True, True]]
    assert not score_frame(robots, frames[1], 0.5, 1, "all_entered", horizontal, entered=[False, False]).success
    assert score_frame(robots, frames[1], 0.5, 1, "all_entered", horizontal, entered=[False, True]).success


def test_peak_ratio_on_hand_made_cases():
    peaks = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    values = np.array([1.0, 1.0, 1.0, 0.5])
    pos = np.array(
        [
            [0.0, 0.01],  # at peak 0, within every accuracy
            [1.02, 0.0],  # at peak 1, 0.05 short
            [0.0, 1.5],  # out of peak 2's radius, though its reading is perfect
            [1.0, 1.0],
        ]
    )  # at peak 3, its own value (0.5) counts, not the highest
    fit = np.array([1.0, 0.95, 1.0, 0.5 - 5e-4])
    r = scoring.peak_ratio(pos, fit, peaks, values, radius=0.1)
    assert r == {"0.1": 0.75, "0.01": 0.5, "0.001": 0.5, "0.0001": 0.25}
    assert (
        scoring.peak_ratio(pos, fit, np.zeros((0, 2)), [], 0.1)["0.1"]
        != scoring.peak_ratio(pos, fit, np.zeros((0, 2)), [], 0.1)["0.1"]
    )  # nan: no peaks to find
    # two Bflies on one peak find one peak
    assert scoring.peak_ratio(np.zeros((2, 2)), [1.0, 1.0], peaks, values, 0.1, accuracies=(0.1,)) == {"0.1": 0.25}
