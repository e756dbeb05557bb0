"""The compiled per-step kernels compute the same maths as the numpy reference (issue 13)."""

import numpy as np
import pytest

from bmo3d.core.conventions import GRAVITY
from bmo3d.sim._rot import mat_from_quat
from bmo3d.sim.build import build_world
from bmo3d.sim.quadrotor import (
    QuadParams,
    attitude_loop,
    body_wrench_q,
    inner_step_kernel,
    mix,
    motor_lag,
    outer_loop,
    outer_step_kernel,
    pack_inner_params,
    velocity_command,
)
from bmo3d.sim.state import RootState


def _random_state(rng, n):
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    rot = mat_from_quat(quat)
    st = RootState(
        pos_w=rng.normal(size=(n, 3)) * 5,
        quat_wb=quat,
        rot_wb=rot,
        vel_w=rng.normal(size=(n, 3)) * 2,
        omega_b=rng.normal(size=(n, 3)),
    )
    return st


def test_quadrotor_inner_kernel_matches_numpy():
    rng = np.random.default_rng(3)
    p = QuadParams()
    n = 64
    st = _random_state(rng, n)
    mass = np.full(n, p.mass)
    v_cmd = rng.normal(size=(n, 3))
    f_w, rot_d = outer_loop(p, mass, st, v_cmd, rng.uniform(-np.pi, np.pi, n))
    on = rng.random(n) < 0.8
    omega = rng.uniform(0, p.omega_max, (n, 4))
    alloc = p.allocation()
    alloc_inv = np.linalg.inv(alloc)
    a_up, a_down = 1 - np.exp(-0.004 / p.tau_up), 1 - np.exp(-0.004 / p.tau_down)
    # numpy reference
    f_cmd = mix(alloc_inv, attitude_loop(p, st, f_w, rot_d), p.thrust_max) * on[:, None]
    omega_ref = motor_lag(omega, np.sqrt(f_cmd / p.kf), a_up, a_down)
    wrench_ref = body_wrench_q(alloc, p.kf * omega_ref**2, st, np.asarray(p.drag_b))
    # kernel on MuJoCo-shaped arrays (body 0 is the world, robots in shuffled bodies and dofs)
    body = rng.permutation(n) + 1
    dof = rng.permutation(n) * 6 + 6  # dofs 0-5 belong to another body
    xmat = np.zeros((n + 1, 9))
    xmat[body] = st.rot_wb.reshape(n, 9)
    qvel = np.zeros(6 * n + 6)
    qvel[dof[:, None] + np.arange(3)] = st.vel_w
    qvel[dof[:, None] + 3 + np.arange(3)] = st.omega_b
    qfrc = np.full(6 * n + 6, np.nan)
    om = omega.copy()
    inner_step_kernel(
        xmat,
        qvel,
        qfrc,
        body.astype(np.int64),
        dof.astype(np.int64),
        f_w,
        rot_d,
        on,
        om,
        pack_inner_params(p, alloc, alloc_inv, a_up, a_down),
        np.full(n, p.thrust_max),
        np.zeros((n, 3)),
    )
    np.testing.assert_allclose(om, omega_ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(qfrc[dof[:, None] + np.arange(6)], wrench_ref, rtol=1e-10, atol=1e-9)
    assert np.isnan(qfrc[:6]).all()  # dofs of other bodies untouched


def test_quadrotor_outer_kernel_matches_numpy():
    rng = np.random.default_rng(5)
    p = QuadParams()
    n = 64
    st = _random_state(rng, n)
    st.pos_w[:, 2] = rng.uniform(-0.5, 3.0, n)
    targets = st.pos_w + rng.normal(size=(n, 3)) * rng.choice([0.1, 3.0], (n, 1))
    targets[::7, 2] = 0.0
    guard = rng.random(n) < 0.3
    v_safe = rng.normal(size=(n, 3))
    enabled = rng.random(n) < 0.9
    mass = rng.uniform(1.5, 2.5, n)
    yaw_d = rng.uniform(-np.pi, np.pi, n)
    v_cmd = velocity_command(p, st, targets)
    v_cmd[guard] = v_safe[guard]
    f_ref, rot_ref = outer_loop(p, mass, st, v_cmd, yaw_d)
    z_rest = p.rest_height + 0.05
    on_ref = enabled & ((targets[:, 2] > z_rest) | (st.pos_w[:, 2] > z_rest))
    body, dof = np.arange(n) + 1, np.arange(n) * 6
    xpos = np.vstack([np.zeros((1, 3)), st.pos_w])
    qvel = np.zeros(6 * n)
    qvel[dof[:, None] + np.arange(3)] = st.vel_w
    f_w, rot_d, on = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty(n, dtype=bool)
    integral = [0.0, 0.0, 0.02, 0.0]  # ki_pos, i_limit, dt, i_band: none
    prm = np.array([p.kp_pos, p.v_max_xy, p.v_max_z, p.kp_vel, GRAVITY * np.tan(p.tilt_max), z_rest, *integral])
    i_err = np.zeros((n, 3))
    outer_step_kernel(xpos, qvel, body, dof, targets, guard, v_safe, mass, yaw_d, enabled, prm, f_w, rot_d, on, i_err)
    np.testing.assert_allclose(f_w, f_ref, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(rot_d, rot_ref, rtol=1e-12, atol=1e-12)
    assert np.array_equal(on, on_ref)


def _fly(n_steps=300):
    pos = np.column_stack([np.arange(4) * 2.0, np.zeros(4), np.full(4, 2.0)])
    w = build_world("quadrotor", 4, pos)
    w.set_targets(pos + np.array([1.0, -0.5, 0.5]))
    w.step(n_steps)
    return w


def test_quadrotor_kernel_flies_like_numpy_and_is_deterministic():
    a, b = _fly(), _fly()
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    # the same flight with the numpy inner loop
    ref = build_world("quadrotor", 4, np.column_stack([np.arange(4) * 2.0, np.zeros(4), np.full(4, 2.0)]))
    ref.set_targets(ref.positions() + np.array([1.0, -0.5, 0.5]))
    ref.driver.use_kernel = False
    ref.step(300)
    np.testing.assert_allclose(a.data.qpos, ref.data.qpos, atol=1e-9)


def _crowd(filtered: bool):
    # two head-on pairs without the safety layer, two landing, two hovering far away
    pos = np.array(
        [[0, 0, 2.0], [3, 0, 2.0], [0, 4, 2.0], [3, 4.3, 2.0], [10, 0, 1.0], [12, 0, 0.5], [20, 20, 3.0], [30, 20, 3.0]]
    )
    w = build_world("quadrotor", len(pos), pos, safety=False)
    if not filtered:
        w._contact_filter = None
    tgt = pos.copy()
    tgt[0, 0], tgt[1, 0], tgt[2, 0], tgt[3, 0] = 3.0, 0.0, 3.0, 0.0
    tgt[4, 2] = tgt[5, 2] = 0.0
    w.set_targets(tgt)
    w.step(500)
    w.data.qvel[w._idx.vel[6]] = [0.0, 0.0, -30.0]  # a hand-made dive: refreshes the filter
    w.step(150)
    return w


def test_contact_filter_changes_nothing_but_the_work():
    a, b = _crowd(True), _crowd(False)
    cf = a._contact_filter
    assert cf is not None and cf.active and b._contact_filter is None
    assert a.collision_events == b.collision_events and a.collision_events >= 1
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    assert not cf.live.all()  # the far hover was skipped by the broad phase


def _collide_on_the_plane(kind: str, filtered: bool):
    # without the safety layer: robots 0-1 and 2-3 driven into each other, 4-5 far away and idle
    gap = {"bflybot": 0.5, "waterbot": 1.4}[kind]
    pos = np.array([[0, 0, 0], [gap, 0, 0], [0, 3, 0], [0, 3 + gap, 0], [20, 20, 0], [-20, -20, 0]], dtype=float)
    w = build_world(kind, len(pos), pos, yaws=np.array([0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi, 0.0, 0.0]), safety=False)
    assert not w.driver.contact_filter  # off by default for these kinds (it does not pay): asked for here
    w.driver.contact_filter = filtered
    tgt = pos.copy()
    tgt[0, 0], tgt[1, 0], tgt[2, 1], tgt[3, 1] = gap, 0.0, 3 + gap, 3.0
    w.set_targets(tgt)
    w.step(1500)
    return w


@pytest.mark.parametrize("kind", ["bflybot", "waterbot"])
def test_ground_and_water_robots_filter_the_broad_phase_and_change_nothing_else(kind):
    a, b = _collide_on_the_plane(kind, True), _collide_on_the_plane(kind, False)
    cf = a._contact_filter
    assert cf is not None and cf.active and b._contact_filter is None
    assert a.collision_events == b.collision_events >= 2  # both pairs touched, filtered or not
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    assert not cf.live[4:].any()  # the far pair was never in the broad phase


def _sail(use_kernel: bool):
    pos = np.column_stack([np.arange(5) * 1.5, np.zeros(5), np.zeros(5)])
    w = build_world("waterbot", 5, pos, yaws=np.linspace(-2, 2, 5))
    w.driver.use_kernel = use_kernel
    w.data.qvel[w._idx.omega[1]] = [0.5, -0.3, 0.2]  # a rocking start: pipes in and out of the water
    w.set_targets(pos + np.array([1.0, 0.7, 0.0]))
    w.step(400)
    return w


def test_waterbot_kernel_sails_like_numpy_and_is_deterministic():
    a, b, ref = _sail(True), _sail(True), _sail(False)
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    np.testing.assert_allclose(a.data.qpos, ref.data.qpos, atol=1e-9)
    np.testing.assert_allclose(a.driver.prop_thrust, ref.driver.prop_thrust, atol=1e-7)
    assert np.abs(a.driver.prop_thrust).max() > 0.0


def _drive(use_kernel: bool):
    # six Bflybots in a tight ring sent across it: turns, drives, the safety layer steering some, one disabled
    ang = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    pos = np.column_stack([0.35 * np.cos(ang), 0.35 * np.sin(ang), np.zeros(6)])
    w = build_world("bflybot", 6, pos, yaws=ang)
    w.driver.use_kernel = use_kernel
    w.enabled = np.arange(6) != 4
    w.set_targets(-pos)
    guarded = 0
    for _ in range(300):
        w.step(5)
        guarded += int(w._guard.sum())
    return w, guarded


def test_bflybot_kernel_drives_like_numpy_and_is_deterministic():
    (a, guarded), (b, _), (ref, _) = _drive(True), _drive(True), _drive(False)
    assert guarded > 0  # the safety layer's command went through the kernel too
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    np.testing.assert_allclose(a.data.qpos, ref.data.qpos, atol=1e-9)
    np.testing.assert_allclose(a.data.ctrl, ref.data.ctrl, atol=1e-7)
    np.testing.assert_allclose(a.driver.wheel_cmd, ref.driver.wheel_cmd, atol=1e-7)
    np.testing.assert_allclose(a.data.qfrc_applied, ref.data.qfrc_applied, atol=1e-7)
    assert np.abs(a.data.qfrc_applied).max() > 0.0
    assert np.array_equal(a.driver.mode, ref.driver.mode)
    ang = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    start = np.column_stack([0.35 * np.cos(ang), 0.35 * np.sin(ang)])
    moved = np.linalg.norm(a.positions()[:, :2] - start, axis=1)
    assert np.delete(moved, 4).min() > 0.05 and moved[4] < 0.002  # they drove; the disabled one stayed


def test_quadrotor_wrench_is_the_free_joints_generalised_force():
    """The wrench written to qfrc_applied is what MuJoCo makes of it at the centre of mass (mj_applyFT)."""
    import mujoco

    rng = np.random.default_rng(11)
    w = build_world("quadrotor", 3, [[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [6.0, 1.0, 3.0]])
    st = _random_state(rng, 3)
    w.data.qpos[w._idx.quat] = st.quat_wb
    w.data.qvel[w._idx.vel], w.data.qvel[w._idx.omega] = st.vel_w, st.omega_b
    mujoco.mj_forward(w.model, w.data)
    st = w._idx.read(w.data)
    p = QuadParams()
    q = body_wrench_q(p.allocation(), rng.uniform(0, p.thrust_max, (3, 4)), st, np.asarray(p.drag_b))
    for i, b in enumerate(w.robot_body_ids):
        qfrc = np.zeros(w.model.nv)
        torque_w = st.rot_wb[i] @ q[i, 3:]
        mujoco.mj_applyFT(w.model, w.data, q[i, :3].copy(), torque_w, w.data.xipos[b].copy(), int(b), qfrc)
        dof = w.scene.dof_adr[i] + np.arange(6)
        np.testing.assert_allclose(qfrc[dof], q[i], rtol=1e-12, atol=1e-12)
        assert not np.delete(qfrc, dof).any()


def test_the_compiled_nominal_velocity_is_the_numpy_one_bit_for_bit():
    from bmo3d.sim.quadrotor import velocity_kernel

    rng = np.random.default_rng(5)
    p = QuadParams()
    for n in (1, 7, 300):
        st = _random_state(rng, n)
        targets = st.pos_w + rng.normal(size=(n, 3)) * rng.choice([0.01, 1.0, 30.0], size=(n, 1))
        targets[: n // 3] = st.pos_w[: n // 3]  # at the waypoint: the speed limit's 1e-9 floor
        body = rng.permutation(n) + 2
        xpos = np.zeros((n + 2, 3))
        xpos[body] = st.pos_w
        prm = np.array([p.kp_pos, p.v_max_xy, p.v_max_z])
        out = np.empty((n, 3))
        velocity_kernel(xpos, body, targets, prm, out)
        assert np.array_equal(out, velocity_command(p, st, targets))


@pytest.mark.parametrize("kind", ["quadrotor", "crazyflie"])
def test_coasting_between_the_loops_events_changes_nothing_but_the_work(kind):
    """Between the position loop's, the safety layer's and the effects' updates a drone's steps run in
    one compiled call (``coast``): the flight is the same bits as stepping each from Python."""
    from bmo3d.bench.physics import _world, effects_for

    worlds, coasted = [], []
    for use in (True, False):
        w = _world(kind, 30, True, effects_for(kind))
        drive = w.driver.coast
        steps = [0]

        def counted(m, d, k, drive=drive, use=use, steps=steps):
            steps[0] += k
            return use and drive(m, d, k)

        w.driver.coast = counted
        w.step(400)
        w.set_targets(w.positions() + np.array([-1.0, 0.5, 0.3]))
        w.step(400)
        worlds.append(w)
        coasted.append(steps[0])
    a, b = worlds
    assert coasted[0] > 400  # most steps coasted (the others are the loops' events)
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    assert np.array_equal(a.driver.omega, b.driver.omega) and a._steps == b._steps == 800
    assert np.array_equal(a.battery_charge(), b.battery_charge())


def _live_by_definition(pos, vel, radius, floor, t, a_max):
    speed = np.linalg.norm(vel, axis=1)
    reach = radius + speed * t + a_max * t * t
    tol = lambda x: x * (1 + 1e-9) + 1e-9  # noqa: E731
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    off = ~np.eye(len(pos), dtype=bool)
    want = (pos[:, 2] - floor <= tol(reach)) | ((d <= tol(reach[:, None] + reach[None])) & off).any(axis=1)
    if want.any() and not want.all():
        pushed = np.where(want, reach + (2 * speed[want].max() + a_max * t) * t, reach)
        meet = (d <= tol(pushed[:, None] + pushed[None])) & off & (want[:, None] | want[None])
        want = want | meet.any(axis=1)
    return want


def test_the_contact_filters_live_set_is_its_definition_over_random_swarms():
    """``live_kernel``: a robot is tested when its sphere grown by its motion reaches the floor or a
    neighbour's, or a live robot's pushed sphere reaches it; checked against all pairs in numpy, with
    the kernel finding the pairs itself and with them from a Verlet list made before the robots moved."""
    from bmo3d.core.cells import NearPairs
    from bmo3d.sim.separation import live_kernel, reach_bound

    rng = np.random.default_rng(11)
    none = np.zeros((0, 2), dtype=np.int64)
    for _ in range(300):
        n = int(rng.integers(1, 40))
        pos = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(0.0, 2.0, n)])
        vel = rng.normal(0.0, rng.uniform(0.01, 3.0), (n, 3))
        radius = rng.uniform(0.05, 0.4, n)
        floor, t, a_max = float(rng.choice([0.0, -np.inf])), 0.04, float(rng.uniform(1.0, 60.0))
        want = _live_by_definition(pos, vel, radius, floor, t, a_max)
        assert np.array_equal(live_kernel(pos, vel, radius, floor, t, a_max, none, False), want)
        near = NearPairs(skin=1.0)
        for _step in range(3):  # listed once, then the robots move a little, or far enough to list again
            h = reach_bound(vel, radius, t, a_max)
            pairs = near(pos, 2.0 * h * (1.0 + 1e-9) + 1e-9)
            want = _live_by_definition(pos, vel, radius, floor, t, a_max)
            assert np.array_equal(live_kernel(pos, vel, radius, floor, t, a_max, pairs, True), want)
            pos = pos + rng.normal(0.0, rng.choice([0.01, 0.3]), pos.shape)
            vel = vel * rng.uniform(0.5, 1.5)


def test_the_compiled_steps_call_the_mujoco_library_the_bindings_loaded():
    import os

    from bmo3d.sim.mjcall import step_functions

    assert step_functions() is not None  # found beside the bindings: drones coast on every platform we ship
    if os.path.exists("/proc/self/maps"):  # one copy of the library in the process, not a second one
        with open("/proc/self/maps") as f:
            mapped = {line.split()[-1] for line in f if "libmujoco" in line}
        assert len(mapped) == 1


def test_the_compiled_wind_drag_is_the_rotated_linear_drag():
    from bmo3d.sim.quadrotor import wind_drag_kernel

    rng = np.random.default_rng(8)
    st = _random_state(rng, 50)
    wind = rng.normal(size=(50, 3)) * 3
    drag = np.asarray(QuadParams().drag_b)
    out = np.empty((50, 3))
    wind_drag_kernel(np.ascontiguousarray(st.rot_wb), wind, drag, out)
    w_b = np.einsum("nji,nj->ni", st.rot_wb, wind)  # R^T w
    np.testing.assert_allclose(out, np.einsum("nij,nj->ni", st.rot_wb, drag * w_b), rtol=1e-12, atol=1e-12)
