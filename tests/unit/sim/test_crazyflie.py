"""The Crazyflie 2.x kind: its identified constants, its firmware controller's flight, its payload."""

import mujoco
import numpy as np
import pytest

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission
from bmo3d.sim import build_world, model_path
from bmo3d.sim.crazyflie import CRAZYFLIE
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.quadrotor import GRAVITY


def test_crazyflie_constants_match_its_mjcf_and_the_published_tables():
    model = mujoco.MjModel.from_xml_path(str(model_path("crazyflie")))
    p = CRAZYFLIE
    assert model.body_mass[1] == pytest.approx(p.mass) == pytest.approx(0.027)
    assert model.body_inertia[1] == pytest.approx(p.inertia)
    assert np.hypot(*p.rotor_xy[0]) == pytest.approx(0.0397)  # cf2x.urdf's arm
    rpm_max = p.omega_max * 60 / (2 * np.pi)
    assert p.kf * p.omega_max**2 == pytest.approx(3.16e-10 * rpm_max**2)  # kf 3.16e-10 N/rpm^2
    assert 4 * p.thrust_max / (p.mass * GRAVITY) == pytest.approx(2.25)  # thrust-to-weight
    # the firmware's torque gains, exactly: controller_lee.c's KR and Komega
    assert np.asarray(p.inertia) * p.k_r == pytest.approx([0.0055, 0.0055, 0.01])
    assert np.asarray(p.inertia) * p.k_w == pytest.approx([0.0013, 0.0013, 0.002])
    assert p.kp_vel * p.kp_pos == pytest.approx(9.0) and p.kp_vel == 7.0  # Kpos_P, Kpos_D


def test_crazyflie_hovers_on_its_weight_and_settles_a_one_metre_step():
    world = build_world("crazyflie", 1, [[0.0, 0.0, 0.0]])
    assert world.dt == 0.002
    assert world.positions()[0, 2] == pytest.approx(CRAZYFLIE.rest_height)
    world.set_targets([[0.0, 0.0, 1.0]])
    world.step(int(6.0 / world.dt))
    assert world.thrust()[0] == pytest.approx(CRAZYFLIE.mass * GRAVITY, rel=0.01)
    assert world.positions()[0] == pytest.approx([0.0, 0.0, 1.0], abs=0.03)
    world.set_targets([[1.0, 0.0, 1.0]])
    world.step(int(5.0 / world.dt))
    assert np.linalg.norm(world.positions()[0] - [1.0, 0.0, 1.0]) < 0.03


def test_a_payload_weighs_on_the_rotors_and_more_than_a_crazyflie_lifts_is_refused():
    world = build_world("crazyflie", 1, [[0.0, 0.0, 1.0]], payload=0.01)
    world.set_targets([[0.0, 0.0, 1.0]])
    world.step(int(3.0 / world.dt))
    assert world.thrust()[0] == pytest.approx((CRAZYFLIE.mass + 0.01) * GRAVITY, rel=0.01)
    assert kind_spec("crazyflie").max_payload == 0.015
    with pytest.raises(
        BmoInputError, match=r"vehicles.payload: expected at most 0.015 kg for a crazyflie robot, got 1"
    ):
        load_mission("crazyflie_lights", ["vehicles.payload=1.0"])


def test_the_side_by_side_manoeuvres_fly_bmo3ds_crazyflie_to_its_figures():
    from bmo3d.bench.crazyflow import _Bmo3d, _manoeuvres, format_side_by_side

    figures = _manoeuvres(_Bmo3d)
    assert figures["thrust_over_weight"] == pytest.approx(1.0, abs=0.01)
    for mode in ("jump", "ramp"):
        step = figures[f"step_{mode}"]
        assert not step["lost_height"] and step["final_error_m"] < 0.05 and 0.5 < step["rise_time_s"] < 3.0
    assert figures["circle_rms_error_m"] < 0.5  # positions only, no feed-forward: it lags ~v / kp_pos
    assert "hover thrust (N)" in format_side_by_side({"bmo3d": figures})
