"""Sensors (bmo3d.sim.sensing): the LDR scan, noise, a failed sensor, occlusion by MuJoCo geometry."""

import numpy as np
import pytest

from bmo3d.fields import Lamps
from bmo3d.fields.motion import Static
from bmo3d.mission.schema import SensingCfg
from bmo3d.sim.sensing import Sensors, ldr_scan, line_of_sight


def lamp():
    return Lamps([Static(np.array([1.0, 0.0, 0.6]))], [14.0])


def test_ldr_reads_more_nearer_the_lamp_and_the_scan_beats_a_fixed_look():
    f = lamp()
    sensors = np.array([[0.0, 0.0, 0.08], [0.5, 0.0, 0.08], [0.9, 0.0, 0.08]])
    full = ldr_scan(f, sensors, np.zeros(3), 0.0, steps=16)
    assert full[0] < full[1] < full[2]
    # A single look backwards (yaw pi, away from the lamp) reads less than the 360-degree scan.
    away = ldr_scan(f, sensors[:1], np.array([np.pi]), 0.0, steps=1)
    assert away[0] < full[0]


def test_sensor_noise_is_relative_and_seeded_and_a_failed_sensor_reads_zero():
    cfg = SensingCfg(model="point", noise=0.05)
    pts = np.array([[0.9, 0.0, 0.0]] * 200)
    a = Sensors(lamp(), cfg, 200, np.random.default_rng(1)).read(pts, np.zeros(200), 0.0)
    b = Sensors(lamp(), cfg, 200, np.random.default_rng(1)).read(pts, np.zeros(200), 0.0)
    assert np.array_equal(a, b)
    truth = lamp().value(pts[:1, :2])[0]
    assert np.std(a / truth) == pytest.approx(0.05, rel=0.25)
    s = Sensors(lamp(), cfg, 200, np.random.default_rng(1))
    s.failed[3] = True
    assert s.read(pts, np.zeros(200), 0.0)[3] == 0.0


def test_a_robot_between_a_sensor_and_a_lamp_blocks_its_light():
    from bmo3d.sim import build_world

    w = build_world("bflybot", 2, np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]))
    w.step(5)
    sensors = np.array([[-0.3, 0.0, 0.05], [-0.3, 0.0, 0.05]])
    targets = np.array([[0.3, 0.0, 0.05], [-0.3, 0.0, 1.0]])  # straight through robot 0 / straight up
    seen = line_of_sight(w.model, w.data, sensors, targets, np.array([-1, -1]))
    assert seen[0, 0] == False  # noqa: E712  (robot 0 sits in the way)
    assert seen[0, 1] == True  # noqa: E712
