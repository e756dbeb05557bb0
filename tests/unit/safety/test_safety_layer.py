"""The safety layer: barrier certificates keep robots apart along their paths and inside the fence."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bmo3d.safety.layer import (
    BarrierCfg,
    Fence,
    barrier_filter,
    min_pairwise_distance,
    point_to_unicycle,
    unicycle_to_point,
)
from bmo3d.sim import MIN_SEPARATION, build_world


def _safe_swarm(rng, n, dims, radius, side):
    """Up to ``n`` points in [0, side]^dims, no two closer than ``radius`` (rejection sampling)."""
    pts = []
    for _ in range(50 * n):
        p = rng.uniform(0, side, dims)
        if all(np.linalg.norm(p - q) >= radius for q in pts):
            pts.append(p)
        if len(pts) == n:
            break
    return np.array(pts)


def _path_min_distance(x, u, dt):
    """Smallest pairwise distance over t in [0, dt] of points moving at u (exact: a quadratic per pair)."""
    i, j = np.triu_indices(len(x), 1)
    r, du = x[i] - x[j], u[i] - u[j]
    a, b, c = (du * du).sum(1), 2 * (r * du).sum(1), (r * r).sum(1)
    t = np.clip(np.where(a > 0, -b / (2 * np.where(a > 0, a, 1)), 0.0), 0.0, dt)
    return float(np.sqrt(np.min(a * t * t + b * t + c)))


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 25),
    dims=st.sampled_from([2, 3]),
    gamma=st.floats(0.5, 10.0),
    crowd=st.booleans(),
    cylinder=st.booleans(),
)
def test_no_pair_closer_than_the_radius_over_a_step_and_every_robot_inside_the_fence(
    seed, n, dims, gamma, crowd, cylinder
):
    rng = np.random.default_rng(seed)
    radius, side, dt = 1.0, 8.0, 0.1
    x = _safe_swarm(rng, n, dims, radius, side)
    fence = (
        Fence.cylinder([side / 2] * 2, side * 0.72, 0.0, side)
        if cylinder
        else Fence.box([0, 0], [side, side], 0.0, side)
    )
    x = x[fence.contains(x)]
    if len(x) < 2:
        return
    cfg = BarrierCfg(radius=radius, gamma=gamma, dt=dt, v_max=2.0)
    # random wishes, or everyone rushing at one corner of the fence (the crowding case)
    v = (np.zeros(dims) - x) * 3.0 if crowd else rng.normal(0, 3, x.shape)
    out = barrier_filter(x, v, cfg, fence)
    u = out.u
    assert np.all(np.abs(u[out.changed]) <= cfg.v_max + 1e-12)  # a changed velocity is within the box
    assert np.array_equal(u[~out.changed], v[~out.changed])  # the others fly what they asked for
    assert _path_min_distance(x, u, dt) >= radius * (1 - 1e-9)
    for t in np.linspace(0, dt, 11):
        assert fence.contains(x + t * u, tol=1e-9).all()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 30), dims=st.sampled_from([2, 3]))
def test_nothing_changes_when_nothing_is_at_risk(seed, n, dims):
    rng = np.random.default_rng(seed)
    cfg = BarrierCfg(radius=1.0, gamma=2.0, dt=0.04, v_max=2.0)
    spacing = 2 * cfg.reach(dims)
    x = np.stack([np.arange(n) * spacing] + [np.zeros(n)] * (dims - 1), axis=1) + rng.uniform(-0.1, 0.1, (n, dims))
    fence = Fence.box([-100, -100], [n * spacing + 100, 100], -100.0, 100.0)
    v = rng.uniform(0.05, cfg.v_max, (n, dims)) * rng.choice([-1.0, 1.0], (n, dims))  # all moving
    out = barrier_filter(x, v, cfg, fence)
    assert np.array_equal(out.u, v) and not out.changed.any()


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 20), dims=st.sampled_from([2, 3]))
def test_the_compiled_solver_finds_the_general_solvers_optimum(seed, n, dims):
    """The compiled active-set path and quadprog/OSQP over every row agree: the answer is the QP's optimum."""
    from bmo3d.safety import constraints, qp
    from bmo3d.safety.layer import _Constraints, _solve_all

    rng = np.random.default_rng(seed)
    cfg = BarrierCfg(radius=1.0, gamma=2.0, dt=0.1, v_max=1.5)
    fence = Fence.box([0, 0], [5, 5], 0.0, 5.0)
    x = _safe_swarm(rng, n, dims, 1.0, 5.0)
    # everyone at the middle, a tight crowd, within the speed box (robots not at risk keep theirs as is)
    v = np.clip((np.full(dims, 2.5) - x) * rng.uniform(0.5, 3.0), -cfg.v_max, cfg.v_max)
    consts = constraints.fence_consts(cfg, fence, dims)
    moving = np.ones(len(x), dtype=bool)
    pairs = constraints.close_pairs(x, moving, cfg.reach(dims, 10.0))
    c = _Constraints(*constraints.rows(x, pairs, moving, np.zeros_like(x), *consts))
    u, ok = qp.grow_solve(c.i, c.j, c.a_i, c.a_j, c.b, v, cfg.v_max)
    if ok:  # not ok (degenerate speed bounds): barrier_filter hands the step to the general solvers
        assert np.allclose(u, _solve_all(c, v, cfg.v_max), atol=1e-5)
        assert np.all(c.residual(u) <= 1e-6) and np.all(np.abs(u) <= cfg.v_max + 1e-12)
    out = barrier_filter(x, v, cfg, fence)
    assert np.all(c.residual(out.u) <= 1e-6)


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
    bad, min_d, u0, moving = constraints.screen(x, v, drift, active, *constraints.fence_consts(cfg, None, dims))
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
    for h in (0.0, 0.7, cfg.reach(dims), 30.0):
        assert np.array_equal(cells.near_pairs(x, h), pairs[d2 < h * h])
        assert np.array_equal(constraints.close_pairs(x, moving, h), pairs[(d2 < h * h) & (moving[i] | moving[j])])


def test_robots_already_too_close_are_moved_apart():
    cfg = BarrierCfg(radius=1.0, gamma=2.0, dt=0.1, v_max=2.0)
    x = np.array([[0.0, 0.0], [0.5, 0.0]])
    u = barrier_filter(x, np.array([[1.0, 0.0], [-1.0, 0.0]]), cfg).u  # they want to close in further
    assert u[1, 0] - u[0, 0] > 0  # the gap opens instead


def test_six_robots_crowding_a_fence_corner_stay_apart_inside_it():
    cfg = BarrierCfg(radius=1.5, gamma=2.0, dt=0.1, v_max=2.0)
    fence = Fence.box([0, 0], [10, 10], 0.0, 10.0)
    x = np.array([[2.0, 2.0], [4.0, 2.0], [2.0, 4.0], [4.0, 4.0], [6.0, 3.0], [3.0, 6.0]])
    for _ in range(400):  # everyone flies at the corner (0, 0) for 40 s
        u = barrier_filter(x, -x, cfg, fence).u
        x = x + cfg.dt * u
    assert min_pairwise_distance(x) >= 1.5 * (1 - 1e-9)
    assert fence.contains(x).all()
    assert len(np.unique(np.round(x, 6), axis=0)) == 6  # no two collapsed onto the corner


def test_robots_held_still_are_kept_clear_of():
    cfg = BarrierCfg(radius=1.0, gamma=2.0, dt=0.1, v_max=2.0)
    x = np.array([[0.0, 0.0], [1.5, 0.0]])
    out = barrier_filter(x, np.array([[2.0, 0.0], [0.0, 0.0]]), cfg, active=np.array([True, False]))
    assert out.u[1].tolist() == [0.0, 0.0] and out.u[0, 0] < 2.0
    assert _path_min_distance(x, out.u, cfg.dt) >= 1.0


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), offset=st.sampled_from([-0.02, 0.05]))
def test_the_unicycle_maps_are_each_others_inverse(seed, offset):
    rng = np.random.default_rng(seed)
    v, w, yaw = rng.normal(size=20), rng.normal(size=20), rng.uniform(-np.pi, np.pi, 20)
    v2, w2 = point_to_unicycle(unicycle_to_point(v, w, yaw, offset), yaw, offset)
    assert np.allclose(v, v2) and np.allclose(w, w2)


def _converge(kind: str, safety: bool, n: int = 12, rounds: int = 3) -> tuple[int, float]:
    """``n`` robots on a grid sent toward their centre ``rounds`` times; (collisions, min distance)."""
    sep = MIN_SEPARATION[kind]
    pos = np.column_stack([np.arange(n) % 4, np.arange(n) // 4, np.zeros(n)]) * 1.3 * sep
    world = build_world(kind, n, pos, safety=safety)
    if kind == "quadrotor":
        world.takeoff(3.0)
        world.step(int(3.0 / world.dt))
    center = world.positions().mean(axis=0)
    for _ in range(rounds):
        p = world.positions()
        d = center - p
        d[:, 2] = 0.0
        world.set_targets(p + 0.6 * d)  # most of the way in at once: paths cross and crowd
        world.targets_adjusted = world.targets  # no target spreading: the safety layer alone
        world.driver.on_targets(world.state(), world.targets)
        world.step(int(4.0 / world.dt))
    return world.collision_events, world.min_distance


@pytest.mark.parametrize("kind", ["quadrotor", "waterbot", "bflybot"])
def test_converging_robots_never_touch_with_the_safety_layer(kind):
    collisions, closest = _converge(kind, safety=True)
    assert collisions == 0
    assert closest >= 0.9 * MIN_SEPARATION[kind]


@pytest.mark.parametrize("kind", ["quadrotor", "bflybot"])
def test_without_the_safety_layer_the_same_robots_collide(kind):
    collisions, closest = _converge(kind, safety=False)
    assert collisions > 0 and closest < 0.9 * MIN_SEPARATION[kind]
