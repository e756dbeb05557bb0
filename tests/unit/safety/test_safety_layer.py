"""The safety layer: barrier certificates keep robots apart along their paths and inside the fence."""

import dataclasses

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
    # every row (no speed bound keeps them all), and the rows the filter builds (without those no
    # velocity within the box, or as fast as the nominal, can break): the same answer to the bit
    c = _Constraints(*constraints.rows(x, pairs, moving, np.zeros_like(x), *consts, np.full(len(x), np.inf)))
    pruned = _Constraints(
        *constraints.rows(x, pairs, moving, np.zeros_like(x), *consts, np.maximum(cfg.v_max, np.abs(v).max(axis=1)))
    )
    assert len(pruned.b) <= len(c.b)
    u, ok = qp.grow_solve(c.i, c.j, c.a_i, c.a_j, c.b, v, cfg.box(dims))
    u_p, ok_p = qp.grow_solve(pruned.i, pruned.j, pruned.a_i, pruned.a_j, pruned.b, v, cfg.box(dims))
    assert ok_p == ok and np.array_equal(u_p, u)
    if ok:  # not ok (degenerate speed bounds): barrier_filter hands the step to the general solvers
        assert np.allclose(u, _solve_all(c, v, cfg.box(dims)), atol=1e-5)
        assert np.all(c.residual(u) <= 1e-6) and np.all(np.abs(u) <= cfg.v_max + 1e-12)
    out = barrier_filter(x, v, cfg, fence)
    assert np.all(c.residual(out.u) <= 1e-6)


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


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 25),
    gamma=st.floats(0.5, 10.0),
    aspect=st.floats(1.0, 4.0),
    crowd=st.booleans(),
)
def test_drones_kept_in_downwash_ellipsoids_never_enter_one_over_a_step_nor_leave_the_fence(
    seed, n, gamma, aspect, crowd
):
    rng = np.random.default_rng(seed)
    radius, side, dt = 1.0, 8.0, 0.1
    stretch = np.array([1.0, 1.0, 1.0 / aspect])  # into coordinates where the ellipsoid is a sphere
    x = _safe_swarm(rng, n, 3, radius, side) / stretch  # apart in the ellipsoid's metric
    x[:, 2] *= side / max(float(x[:, 2].max()), side)  # and inside the fence, floor to ceiling
    fence = Fence.box([0, 0], [side, side], 0.0, side)
    d = x[:, None] - x[None]
    ell = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (d[..., 2] / aspect) ** 2) + np.eye(len(x)) * 1e9
    x = x[np.all(ell >= radius, axis=1) | (np.arange(len(x)) == 0)]
    x = x[fence.contains(x)]
    if len(x) < 2 or _path_min_distance(x * stretch, np.zeros_like(x), 0.0) < radius:
        return
    cfg = BarrierCfg(radius=radius, gamma=gamma, dt=dt, v_max=2.0, vertical_radius=aspect * radius)
    v = (np.array([side / 2, side / 2, 0.0]) - x) * 3.0 if crowd else rng.normal(0, 3, x.shape)
    out = barrier_filter(x, v, cfg, fence)
    u = out.u
    assert np.all(np.abs(u[out.changed]) <= cfg.v_max + 1e-12)  # no axis asked for more than v_max
    assert np.array_equal(u[~out.changed], v[~out.changed])
    assert _path_min_distance(x * stretch, u * stretch, dt) >= radius * (1 - 1e-9)  # outside every ellipsoid
    assert out.min_distance == pytest.approx(_path_min_distance(x * stretch, np.zeros_like(x), 0.0))
    for t in np.linspace(0, dt, 11):
        assert fence.contains(x + t * u, tol=1e-9).all()
    # a sphere of the same radius lets a drone under another far closer than the ellipsoid does
    below = np.array([[4.0, 4.0, 4.0], [4.0, 4.0, 4.0 - 1.2 * radius]])
    sphere = barrier_filter(below, np.zeros((2, 3)), dataclasses.replace(cfg, vertical_radius=None))
    ellipsoid = barrier_filter(below, np.zeros((2, 3)), cfg)
    assert sphere.min_distance == pytest.approx(1.2 * radius)
    assert ellipsoid.min_distance == pytest.approx(1.2 * radius / aspect)


@pytest.mark.parametrize("aspect", [2.0, 2.5])
def test_the_ellipsoid_bounds_only_the_vertical_speed_more_tightly_than_the_sphere(aspect):
    """A drone the filter corrects along x keeps its sideways speed: only z is scaled into the sphere's
    coordinates, so only the vertical bound shrinks there (it stays v_max in the world)."""
    cfg = BarrierCfg(radius=1.5, gamma=5.0, dt=0.1, v_max=2.0, vertical_radius=aspect * 1.5)
    pos = np.array([[0.0, 0.0, 10.0], [1.7, 0.0, 10.0]])
    v = np.array([[2.0, 1.9, 0.0], [0.0, 0.0, 0.0]])
    sphere = barrier_filter(pos, v, dataclasses.replace(cfg, vertical_radius=None))
    ellipsoid = barrier_filter(pos, v, cfg)
    assert sphere.changed[0] and ellipsoid.changed[0]
    assert ellipsoid.u[0] == pytest.approx(sphere.u[0])  # level with each other: the same answer
    assert ellipsoid.u[0, 1] == pytest.approx(1.9) and ellipsoid.u[0, 0] < 1.0
    # climbing at v_max: allowed (the world's bound), never more
    up = barrier_filter(pos, np.array([[2.0, 0.0, 2.0], [0.0, 0.0, -2.0]]), cfg)
    assert np.all(np.abs(up.u) <= cfg.v_max + 1e-12)
