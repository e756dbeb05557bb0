# pyright: reportOptionalMemberAccess=false, reportOptionalSubscript=false
# (a world's effects, a kind's aero and a peer's last message are Optional in the API; each test's
# setup makes them present, and a None would fail the test at once)
"""The [physics] effects, each against its own model's curve, in MuJoCo flight (issue 22)."""

import numpy as np
import pytest
from scipy.optimize import brentq

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission
from bmo3d.sim import build_world
from bmo3d.sim.aero import downwash_force, ground_effect_gain
from bmo3d.sim.battery import V_FULL, induced_power, open_circuit_voltage
from bmo3d.sim.crazyflie import CRAZYFLIE
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.physics_cfg import BatteryCfg, CurrentCfg, PhysicsCfg, WindCfg
from bmo3d.sim.quadrotor import GRAVITY, QuadParams
from bmo3d.sim.waterbot import WaterbotParams, level_wet
from bmo3d.sim.wind import WindField, dryden_correlation

CF = kind_spec("crazyflie").aero


@pytest.mark.parametrize("z", [0.08, 0.12, 0.2])
def test_near_the_floor_a_hovering_crazyflie_needs_the_thrust_the_ground_effect_law_says(z):
    w = build_world("crazyflie", 1, [[0.0, 0.0, z]], physics=PhysicsCfg(ground_effect=True))
    w.set_targets([[0.0, 0.0, z]])
    w.step(int(4.0 / w.dt))
    gain = ground_effect_gain(w.positions()[0, 2] + CF.rotor_z, CF.rotor_radius, CF.ground_coeff)
    assert gain > 0.008
    assert w.thrust()[0] == pytest.approx(CRAZYFLIE.mass * GRAVITY / (1.0 + gain), rel=2e-3)


def test_a_crazyflie_held_0_3_m_under_another_is_pushed_down_as_the_downwash_law_says():
    start = np.array([[0.0, 0.0, 1.3], [0.0, 0.0, 1.0]])
    # held: no safety layer, and a separation small enough that neither world spreads the two targets
    # (spread_targets would part them sideways, and by more in the downwash world, whose metric is the
    # ellipsoid's: that, not the physics, was the upper drone's "coupling" to the lower one's push)
    worlds = [
        build_world("crazyflie", 2, start, physics=PhysicsCfg(downwash=on), safety=False, min_separation=0.1)
        for on in (False, True)
    ]
    for w in worlds:
        w.set_targets(start)
        assert np.array_equal(w.targets_adjusted, start)
        w.step(5)  # one update of the effects, before the position loop sees a difference
    weight = CRAZYFLIE.mass * GRAVITY
    law = float(downwash_force(0.3, 0.0, CF.rotor_radius, CF.downwash))
    assert law == pytest.approx(0.843, abs=1e-3)  # gym-pybullet-drones' law: 3.2 times the weight ...
    push = float(downwash_force(0.3, 0.0, CF.rotor_radius, CF.downwash, thrust=weight))
    assert push == pytest.approx(weight)  # ... held to the upper drone's thrust (it starts hovering)
    dv = worlds[1].velocities() - worlds[0].velocities()
    # the upper one feels nothing, to the bit (the model pushes only the drone below); the lower one
    # only falls
    assert np.array_equal(worlds[1].positions()[0], worlds[0].positions()[0]) and np.all(dv[0] == 0.0)
    assert np.all(dv[1, :2] == 0.0)
    assert dv[1, 2] == pytest.approx(-push / CRAZYFLIE.mass * 5 * worlds[0].dt, rel=3e-3)  # (rotor drag: 0.1%)
    # it falls: its controller's stiffness (m Kp = 0.24 N/m) is no match for a push its own weight
    heights = []
    for _ in range(50):
        worlds[1].step(10)
        heights.append(worlds[1].positions()[1, 2])
    assert min(heights) < 0.8  # at least 20 cm down within a second (0.70 m here), where without it holds to 1 cm
    worlds[0].step(500)
    assert worlds[0].positions()[1, 2] == pytest.approx(1.0, abs=0.01)  # without the downwash it holds


@pytest.mark.parametrize("kind", ["crazyflie", "quadrotor"])
def test_the_compiled_downwash_over_a_swarm_is_the_law_summed_over_every_pair_not_under_its_floor(kind):
    from bmo3d.core.cells import near_pairs
    from bmo3d.sim.aero import DOWNWASH_FLOOR, downwash_cutoff, downwash_kernel, downwash_reach

    aero, p = kind_spec(kind).aero, (CRAZYFLIE if kind == "crazyflie" else QuadParams())
    weight, top = p.mass * GRAVITY, 4 * p.thrust_max
    reach = downwash_reach(aero.rotor_radius, aero.downwash, weight, top)
    cutoff = downwash_cutoff(weight, top)
    c1, c2, c3 = aero.downwash
    for seed in range(5):
        rng = np.random.default_rng(seed)
        n = 300
        side = 2.0 * reach[1] * np.sqrt(n) / 6.0  # about 6 drones within reach of each, across
        pos = np.column_stack([rng.uniform(0, side, (n, 2)), rng.uniform(0.0, 1.5 * reach[0], n)])
        thrust = rng.uniform(0.0, top, n)
        thrust[rng.random(n) < 0.1] = 0.0  # rotors still: nothing blown
        out = np.full(n, np.nan)
        force = np.ones((n, 3))
        pairs = near_pairs(pos[:, :2], reach[1])
        downwash_kernel(pos, pairs, thrust, aero.rotor_radius, c1, c2, c3, reach[0], cutoff, out, force)
        dz = pos[None, :, 2] - pos[:, None, 2]  # [i, j]: j above i
        dxy = np.hypot(pos[None, :, 0] - pos[:, None, 0], pos[None, :, 1] - pos[:, None, 1])
        f = downwash_force(dz, dxy, aero.rotor_radius, aero.downwash, thrust=thrust[None, :])
        f[(dz > reach[0]) | (dxy > reach[1]) | (thrust[None, :] <= 0.0)] = 0.0
        beta = np.maximum(np.abs(c2 * np.where(dz > 0, dz, 1.0) + c3), aero.rotor_radius)
        left_out = 0.5 * (dxy / beta) ** 2 > cutoff
        assert (f[left_out] < DOWNWASH_FLOOR * weight).all()  # every pair left out pushes under the floor
        f[left_out] = 0.0
        assert (f > 0).sum() > n  # pairs to weigh
        assert out == pytest.approx(f.sum(axis=1), rel=1e-12, abs=1e-300)
        assert np.array_equal(force[:, 2], 1.0 - out) and (force[:, :2] == 1.0).all()  # taken off the z


def test_one_compiled_pass_over_the_rotors_gives_the_ground_effect_and_the_induced_power():
    from bmo3d.sim.aero import rotor_kernel
    from bmo3d.sim.battery import RHO_AIR

    rng = np.random.default_rng(0)
    n = 200
    kf = CRAZYFLIE.kf
    omega = rng.uniform(0.0, CRAZYFLIE.omega_max, (n, 4))
    thrust = kf * omega**2
    height = rng.uniform(-0.01, 0.5, n)
    zb = rng.normal(size=(n, 3))
    body = rng.permutation(n + 3)[:n]  # the drones' bodies among others, in any order
    xpos, xmat = np.zeros((n + 3, 3)), np.zeros((n + 3, 9))
    xpos[body, 2] = height - 0.01
    xmat[body[:, None], [2, 5, 8]] = zb
    total, gain, power, force = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, 3))
    pos, xy = np.zeros((n, 3)), np.zeros((n, 2))
    k = 1.0 / (np.sqrt(2 * RHO_AIR * np.pi * CF.rotor_radius**2) * 0.14)
    args = (omega, kf, xpos, xmat, body, 0.01, CF.rotor_radius)
    rotor_kernel(*args, CF.ground_coeff, k, 0.5, total, gain, power, force, pos, xy)
    assert np.array_equal(pos, xpos[body]) and np.array_equal(xy, xpos[body, :2])
    want = ground_effect_gain(height, CF.rotor_radius, CF.ground_coeff)
    assert total == pytest.approx(thrust.sum(axis=1), rel=1e-14)
    assert gain == pytest.approx(want, rel=1e-12) and gain.max() == pytest.approx(4.0 / 15.0)
    assert force == pytest.approx((want * thrust.sum(axis=1))[:, None] * zb, rel=1e-12)
    assert power == pytest.approx(induced_power(thrust, CF.rotor_radius) / 0.14 + 0.5, rel=1e-14)
    rotor_kernel(*args, 0.0, k, 0.5, total, gain, power, force, pos, xy)
    assert not gain.any() and not force.any()  # no ground effect asked for


def test_downwash_fades_with_the_horizontal_offset_as_a_gaussian():
    dz = np.full(4, 1.0)
    beta = 0.16 * 1.0 - 0.11
    f = downwash_force(dz, np.array([0.0, beta, 2 * beta, 3 * beta]), CF.rotor_radius, CF.downwash)
    assert f[1:] / f[0] == pytest.approx(np.exp(-0.5 * np.array([1.0, 4.0, 9.0])))
    assert downwash_force(-0.3, 0.0, CF.rotor_radius, CF.downwash) == 0.0  # nothing pushes up


def test_dryden_turbulence_has_the_dryden_correlation_along_the_wind():
    cfg = WindCfg(turbulence=1.0, length_scale=10.0, modes=64)
    r = np.array([0.0, 2.5, 5.0, 10.0, 20.0])
    pts = np.column_stack([r, np.zeros_like(r), np.full_like(r, 0.0)])
    u = np.array([WindField(cfg, np.random.default_rng(s)).turbulence(pts, 0.0) for s in range(1500)])  # (S, 5, 3)
    assert u.var(axis=(0, 1)) == pytest.approx([1.0, 1.0, 1.0], rel=0.1)  # sigma^2 per component
    corr = (u[:, :1, :] * u).mean(axis=0) / (u[:, :1, :] ** 2).mean(axis=0)  # (5, 3) per component
    assert corr[:, 0] == pytest.approx(dryden_correlation(r, 10.0, lateral=False), abs=0.08)
    assert corr[:, 1] == pytest.approx(dryden_correlation(r, 10.0, lateral=True), abs=0.08)
    assert corr[:, 2] == pytest.approx(dryden_correlation(r, 5.0, lateral=True), abs=0.08)  # L_w = L / 2


def test_wind_is_seeded_the_same_for_every_robot_at_a_point_and_gusts_are_one_minus_cosine():
    cfg = WindCfg(speed=2.0, direction_deg=90.0, turbulence=0.5, gusts_per_minute=6.0, gust_speed=3.0, gust_length=4.0)
    pts = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [5.0, -1.0, 2.0]])
    a, b = WindField(cfg, np.random.default_rng(7)), WindField(cfg, np.random.default_rng(7))
    wa, wb = a.at(pts, 12.3), b.at(pts, 12.3)
    assert np.array_equal(wa, wb) and np.array_equal(wa[0], wa[1]) and not np.allclose(wa[0], wa[2])
    calm = WindField(
        WindCfg(speed=2.0, gusts_per_minute=1.0, gust_speed=3.0, gust_length=4.0), np.random.default_rng(1)
    )
    t = np.arange(0.0, 240.0, 0.05)
    g = np.array([calm.gust(np.zeros((1, 3)), ti)[0] for ti in t])
    gaps = np.diff(calm._gusts)
    k = next(k for k in range(1, len(gaps)) if gaps[k - 1] > 4.0 and gaps[k] > 4.0)  # a gust alone
    tk = calm._gusts[k]
    assert tk < 230.0
    xi = 2.0 * (t - tk)  # the front sweeps the origin at the mean speed
    first = (xi >= 0) & (xi <= 8.0)
    assert first.sum() > 50
    assert g[first] == pytest.approx(1.5 * (1 - np.cos(np.pi * xi[first] / 4.0)), abs=1e-9)
    assert g.max() == pytest.approx(3.0, abs=0.05)


def test_a_hovering_quadrotor_in_a_steady_wind_drifts_as_far_as_its_drag_over_its_stiffness():
    wind = WindCfg(speed=2.0, direction_deg=0.0)
    w = build_world("quadrotor", 1, [[0.0, 0.0, 3.0]], physics=PhysicsCfg(wind=wind))
    w.set_targets([[0.0, 0.0, 3.0]])
    w.step(int(8.0 / w.dt))
    p = QuadParams()
    expected = p.drag_b[0] * 2.0 / (p.mass * p.kp_vel * p.kp_pos)  # drag(w) = m Kp e in the steady state
    assert w.positions()[0, 0] == pytest.approx(expected, rel=0.02)
    assert w.effects.wind_w[0] == pytest.approx([2.0, 0.0, 0.0])


def test_a_drifting_waterbot_takes_the_current_and_the_wind_speeds_the_models_balance():
    current = CurrentCfg(speed=0.2, direction_deg=90.0)
    w = build_world("waterbot", 1, [[0.0, 0.0, 0.0]], physics=PhysicsCfg(current=current))
    w.enabled = [False]
    w.step(int(15.0 / w.dt))
    assert w.velocities()[0, :2] == pytest.approx([0.0, 0.2], abs=2e-3)
    w = build_world("waterbot", 1, [[0.0, 0.0, 0.0]], physics=PhysicsCfg(wind=WindCfg(speed=8.0)))
    w.enabled = [False]
    w.step(int(15.0 / w.dt))
    p = WaterbotParams()
    k, wet = 0.5 * 1.225 * p.air_cd * p.air_area, level_wet(p, float(w.driver.mass[0]))
    v = brentq(lambda v: k * (8.0 - v) ** 2 - wet * (p.damp_lin[0] * v + p.damp_quad[0] * v * v), 0.0, 8.0)
    assert w.velocities()[0, 0] == pytest.approx(v, rel=0.02)


def test_a_battery_sags_as_its_model_says_and_a_drained_crazyflie_comes_down():
    tiny = PhysicsCfg(battery=BatteryCfg(capacity_mah=3.0))
    w = build_world("crazyflie", 1, [[0.0, 0.0, 1.0]], physics=tiny)
    w.set_targets([[0.0, 0.0, 1.0]])
    w.step(int(1.0 / w.dt))
    bat, spec = w.effects.battery, CF.battery
    power = induced_power(w.driver.rotor_thrust(), CF.rotor_radius) / spec.efficiency + spec.avionics_w
    i = bat.current[0]
    e = open_circuit_voltage(bat.drawn_ah - i * w.effects.every * w.dt / 3600, 0.003)[0]  # at the last update
    assert bat.voltage[0] == pytest.approx(e - spec.resistance_ohm * i, rel=1e-9)
    assert i * bat.voltage[0] == pytest.approx(power[0], rel=0.02)  # the current that delivers the power
    assert w.driver.f_max[0] == pytest.approx(CRAZYFLIE.thrust_max * (bat.voltage[0] / V_FULL) ** 2, rel=1e-12)
    assert 1.0 - w.battery_charge()[0] == pytest.approx(i * 1.0 / 3600 / 0.003, rel=0.05)
    w.step(int(8.0 / w.dt))  # 3 mAh last ~5 s of hover: its top thrust falls below its weight
    assert w.battery_charge()[0] < 0.05
    assert 4 * w.driver.f_max[0] < CRAZYFLIE.mass * GRAVITY
    assert w.positions()[0, 2] < 0.5


@pytest.mark.parametrize(
    "override, needle",
    [
        ("physics.wind.speed=-1", "physics.wind.speed: expected a number in [0, 60], got -1"),
        ("physics.battery.cells=0", "physics.battery.cells: expected an integer in [1, 24], got 0"),
        ("physics.battery.charge=0", "physics.battery.charge: expected a number in (0, 1]"),
        ("physics.current.speed=0.5", "physics.current: expected only the effects crazyflie robots feel"),
        ("physics.ground_effect=1", "physics.ground_effect: expected true or false"),
    ],
)
def test_bad_physics_values_are_refused_naming_the_key(override, needle):
    with pytest.raises(BmoInputError) as exc:
        load_mission("crazyflie_lights", [override])
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_effects_off_by_default_and_the_kinds_without_rotors_refuse_them():
    assert not load_mission("crazyflie_lights").physics.any
    with pytest.raises(BmoInputError, match="physics.downwash: expected only the effects waterbot robots feel"):
        load_mission("waterbot_sources", ["physics.downwash=true"])


def test_the_downwash_reach_bounds_every_push_left_out():
    from bmo3d.sim.aero import DOWNWASH_FLOOR, downwash_reach

    for kind in ("crazyflie", "quadrotor"):
        aero, p = kind_spec(kind).aero, (CRAZYFLIE if kind == "crazyflie" else QuadParams())
        weight, top = p.mass * GRAVITY, 4 * p.thrust_max
        dz_max, dxy_max = downwash_reach(aero.rotor_radius, aero.downwash, weight, top)
        dz = np.geomspace(1e-4, 3 * dz_max, 400)[:, None]
        dxy = np.linspace(0.0, 4 * dxy_max, 400)[None, :]
        f = downwash_force(dz, dxy, aero.rotor_radius, aero.downwash, thrust=top)
        left_out = (dz > dz_max) | (dxy > dxy_max)
        assert f[left_out].max() < DOWNWASH_FLOOR * weight
        assert f[~left_out].max() > DOWNWASH_FLOOR * weight


def test_a_bad_physics_value_on_the_command_line_is_one_line_and_exit_2():
    import subprocess
    import sys

    p = subprocess.run(
        [sys.executable, "-m", "bmo3d", "run", "crazyflie_lights", "--set", "physics.wind.speed=-1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr
    assert "physics.wind.speed: expected a number in [0, 60], got -1" in lines[0]


def test_the_wind_sums_every_front_near_its_points_over_a_long_mission():
    """The gusts sum each front that reaches a point, however many have passed before (the fronts
    looked up by time, not scanned), and the wind is the turbulence, the mean and the gusts."""
    cfg = WindCfg(speed=3.0, direction_deg=30.0, turbulence=0.4, gusts_per_minute=20.0, gust_speed=2.0, gust_length=5.0)
    wind = WindField(cfg, np.random.default_rng(11))
    pts = np.random.default_rng(4).uniform(-60.0, 60.0, (40, 3))
    s = pts @ wind.along
    hit = 0
    for t in np.arange(0.0, 1800.0, 7.7):
        g = wind.gust(pts, t)
        hit += int(np.count_nonzero(g > 0))
        xi = wind.advection * (t - np.asarray(wind._gusts))[:, None] - s[None, :]  # (fronts, points)
        ref = np.where((xi >= 0) & (xi <= 10.0), 1.0 * (1.0 - np.cos(np.pi * xi / 5.0)), 0.0).sum(axis=0)
        np.testing.assert_allclose(g, ref, atol=1e-12)
        np.testing.assert_allclose(
            wind.at(pts, t), wind.turbulence(pts, t) + wind.mean_w + g[:, None] * wind.along, rtol=0, atol=1e-12
        )
    assert len(wind._gusts) > 500 and hit > 100
