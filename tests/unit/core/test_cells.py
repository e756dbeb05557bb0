"""The cell list (bmo3d.core.cells) and the safety layer's screen against a loop over every pair."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bmo3d.safety.layer import (
    BarrierCfg,
    min_pairwise_distance,
    screen,
)


def _swarm(rng, n, dims, layout):
    """Random swarms for the cell list: spread out, clustered with coincident points, on a line, or two
    clumps far apart."""
    if layout == "uniform":
        return rng.uniform(0, 40, (n, dims))
    if layout == "clusters":
        x = rng.choice(rng.uniform(0, 20, (4, dims)), n) + rng.normal(0, 0.3, (n, dims))
        x[: n // 4] = x[:1]  # coincident points
        return x
    if layout == "line":
        return np.column_stack([rng.uniform(0, 50, n)] + [np.full(n, 1.0)] * (dims - 1))
    return rng.uniform(0, 5, (n, dims)) + np.where(rng.random((n, 1)) < 0.5, 0.0, 1e6)


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(0, 160),
    dims=st.sampled_from([2, 3]),
    layout=st.sampled_from(["uniform", "clusters", "line", "far"]),
    speed=st.sampled_from([0.0, 0.3, 3.0]),
    gamma=st.floats(0.5, 10.0),
)
def test_the_cell_list_finds_the_pairs_of_a_loop_over_all_pairs(seed, n, dims, layout, speed, gamma):
    """The screen, ``near_pairs``, ``close_pairs`` and the nearest pair against every pair checked, on
    random swarms."""
    from bmo3d.core import cells
    from bmo3d.safety import constraints
    from bmo3d.safety.qp import TOL

    rng = np.random.default_rng(seed)
    x = _swarm(rng, n, dims, layout)
    v = rng.normal(0, speed, (n, dims)) * (rng.random((n, 1)) < 0.8)
    drift = rng.normal(0, 0.2, (n, dims)) * (rng.random((n, 1)) < 0.5)
    active = rng.random(n) < 0.9
    cfg = BarrierCfg(radius=float(rng.uniform(0.2, 3.0)), gamma=gamma, dt=0.04, v_max=2.0)
    consts = constraints.fence_consts(cfg, None, dims)
    bad, min_d, u0, moving, listed = screen(x, v, drift, active, cfg, consts)
    # every pair, as numpy sees them
    i, j = np.triu_indices(n, 1)
    moving_ref = active & ((v * v).sum(1) >= cfg.rest_speed**2)
    u_ref = np.where(moving_ref[:, None], v, drift)
    r = x[i] - x[j]
    d2 = (r * r).sum(1)
    breaks = -2.0 * (r * (u_ref[i] - u_ref[j])).sum(1) - gamma * (d2 - cfg.radius**2) > TOL
    assert np.array_equal(moving, moving_ref) and np.array_equal(u0, u_ref)
    assert bad == bool((breaks & (moving_ref[i] | moving_ref[j])).any())
    assert min_d == (np.sqrt(d2.min()) if n >= 2 else np.inf)
    assert min_pairwise_distance(x) == min_d
    assert min_pairwise_distance(x[:, :1]) == (np.abs(x[i, 0] - x[j, 0]).min() if n >= 2 else np.inf)  # 1-D
    pairs = np.column_stack([i, j]).astype(np.int64)
    speed = max(float(np.sqrt((u_ref * u_ref).sum(1).max())) if n else 0.0, cfg.v_max * np.sqrt(dims))
    assert np.array_equal(listed, pairs[d2 < cfg.reach(dims, speed) ** 2])  # the pairs the rows come from
    for h in (0.0, 0.7, cfg.reach(dims), 30.0):
        assert np.array_equal(cells.near_pairs(x, h), pairs[d2 < h * h])
        assert np.array_equal(constraints.close_pairs(x, moving, h), pairs[(d2 < h * h) & (moving[i] | moving[j])])


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(0, 120),
    dims=st.sampled_from([2, 3]),
    layout=st.sampled_from(["uniform", "clusters", "line", "far"]),
    step=st.sampled_from([0.0, 0.01, 0.1, 1.0]),
    skin=st.sampled_from([0.0, 0.1, 0.5]),
)
def test_the_pair_list_gives_what_the_cell_list_gives_as_points_move(seed, n, dims, layout, step, skin):
    """``NearPairs`` over a sequence of moves (small drifts, a jump, a point that is not finite, a
    reach that grows and shrinks): at every call exactly ``near_pairs``' pairs, in its order."""
    from bmo3d.core import cells

    rng = np.random.default_rng(seed)
    x = _swarm(rng, n, dims, layout)
    near = cells.NearPairs(skin)
    for call in range(12):
        h = float(rng.choice([0.5, 1.0, 1.3, 4.0]))
        if call == 6 and n:  # one point jumps across the swarm
            x[rng.integers(n)] = x[rng.integers(n)] + 0.01
        if call == 9 and n:  # and one is lost
            x[rng.integers(n)] = np.nan
        assert np.array_equal(near(x, h), cells.near_pairs(x, h))
        x = x + rng.normal(0, step, x.shape)
    if step == 0.0 and skin > 0:
        assert near.builds < 12  # still points: the list is kept while the reach stays within it


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(0, 120),
    dims=st.sampled_from([2, 3]),
    layout=st.sampled_from(["uniform", "clusters", "line", "far"]),
    step=st.sampled_from([0.0, 0.01, 0.3]),
)
def test_the_screen_over_a_pair_list_answers_as_over_the_cell_list(seed, n, dims, layout, step):
    """The safety layer's screen fed a swarm's ``NearPairs`` (its listed pairs, a superset kept across
    moves) gives what it gives from a fresh cell list, bit for bit: broken or not, the distance, the
    nominal velocities, who moves, and the pairs the rows are built from, in their order."""
    from bmo3d.core import cells
    from bmo3d.safety import constraints

    rng = np.random.default_rng(seed)
    x = _swarm(rng, n, dims, layout)
    cfg = BarrierCfg(radius=float(rng.uniform(0.2, 3.0)), gamma=float(rng.uniform(0.5, 10.0)), dt=0.04, v_max=2.0)
    consts = constraints.fence_consts(cfg, None, dims)
    near = cells.NearPairs(float(rng.choice([0.1, 1.0])))
    for _ in range(6):
        v = rng.normal(0, 1.0, (n, dims)) * (rng.random((n, 1)) < 0.8)
        drift = rng.normal(0, 0.2, (n, dims)) * (rng.random((n, 1)) < 0.5)
        active = rng.random(n) < 0.9
        listed = screen(x, v, drift, active, cfg, consts, near)
        fresh = screen(x, v, drift, active, cfg, consts)
        assert listed[0] == fresh[0] and listed[1] == fresh[1]
        for a, b in zip(listed[2:], fresh[2:], strict=True):
            assert np.array_equal(a, b)
        x = x + rng.normal(0, step, x.shape)
