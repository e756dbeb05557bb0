"""A mission run (bmo3d.mission.run and world): each vehicle kind steps, determinism, placement, odometry, radio
range, the success rule.
"""

import numpy as np
import pytest

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission, mission_from_dict
from bmo3d.mission.run import MissionRun, run_mission


@pytest.mark.parametrize("name", ["bflybot_one_lamp", "waterbot_sources", "quadrotor_sources"])
def test_each_vehicle_kind_runs_iterations_with_finite_state(name):
    sim = run_mission(load_mission(name), seed=0, iterations=2)
    rec = sim.records[-1]
    assert np.isfinite(rec.positions).all() and np.isfinite(rec.uv).all()
    assert sim.iteration == 2 and sim.time > 0
    if name == "quadrotor_sources":  # flying at survey altitude
        assert rec.positions[:, 2] == pytest.approx(10.0, abs=1.0)
    moved = np.linalg.norm(sim.records[-1].positions - sim.records[0].positions, axis=1)
    assert moved.max() > 0


def test_same_mission_and_seed_give_the_same_run_bit_for_bit():
    a = run_mission(load_mission("bflybot_one_lamp"), seed=3, iterations=4)
    b = run_mission(load_mission("bflybot_one_lamp"), seed=3, iterations=4)
    for ra, rb in zip(a.records, b.records, strict=True):
        assert np.array_equal(ra.positions, rb.positions)
        assert np.array_equal(ra.uv, rb.uv) and np.array_equal(ra.lmates, rb.lmates)
    c = run_mission(load_mission("bflybot_one_lamp"), seed=4, iterations=1)
    assert not np.array_equal(c.records[0].positions, a.records[0].positions)


def test_quadrant_placement_puts_an_equal_share_in_each_quadrant():
    sim = MissionRun(load_mission("bflybot_two_lamps"), seed=1)
    p = sim.positions()[:, :2] - 1.15
    quadrant = (p[:, 0] > 0).astype(int) * 2 + (p[:, 1] > 0)
    assert sorted(np.bincount(quadrant, minlength=4)) == [2, 2, 2, 2]


def test_grid_placement_stays_inside_a_round_arena():
    sim = MissionRun(load_mission("bflybot_two_lamps", ['vehicles.placement="grid"']), seed=0)
    r = np.linalg.norm(sim.positions()[:, :2] - 1.15, axis=1)
    assert (r <= 1.15 - 0.15 + 1e-9).all()


def test_odometry_drifts_from_the_truth():
    sim = run_mission(load_mission("bflybot_one_lamp"), seed=0, iterations=8)
    err = np.linalg.norm(sim.records[-1].estimates[:, :2] - sim.records[-1].positions[:, :2], axis=1)
    assert err.max() > 1e-3  # estimates are not the truth...
    assert err.max() < 0.2  # ...but close after a metre or so of driving


def test_a_robot_only_hears_robots_within_range():
    data = {
        "name": "range",
        "iterations": 2,
        "vehicles": {
            "type": "point",
            "count": 6,
            "placement": "explicit",
            "positions": [[0, 0], [0.5, 0], [1, 0], [10, 0], [10.5, 0], [11, 0]],
        },
        "arena": {"size": [12, 2], "origin": [-0.5, -1]},
        "comms": {"range": 2.0},
        "field": {"type": "gaussian", "sources": [{"position": [11.0, 0.0], "width": 4.0}]},
        "bmo": {"step_size": 0.1},
    }
    sim = MissionRun(mission_from_dict(data), seed=0)
    sim.step_iteration()
    lm = sim.lmates
    assert (lm[:3] < 3).all() and (lm[3:] >= 3).all()  # no one follows a robot beyond radio range


def test_all_entered_needs_every_working_robot_to_have_been_inside():
    m = load_mission("bflybot_one_lamp")
    assert m.success.robots == "all_entered"
    s = run_mission(m, seed=0, iterations=2).summary()  # two steps from the quadrants: nobody is there yet
    assert not s["success"] and s["converged_iteration"] is None
    with pytest.raises(BmoInputError, match="robots"):
        load_mission("bflybot_one_lamp", ["success.robots=everyone"])


def test_a_mission_with_the_variant_loads_and_runs():
    from bmo3d.mission.load import load_mission, mission_from_dict
    from bmo3d.mission.run import run_mission

    m = load_mission("bflybot_one_lamp", ["bmo.variant=niching", "bmo.niche_radius=0.5"])
    assert m.bmo.variant == "niching" and m.bmo.niche_radius == 0.5
    sim = run_mission(m, seed=0, iterations=2)
    assert "sources_detected" in sim.summary()
    with pytest.raises(BmoInputError, match="quota"):
        load_mission("bflybot_one_lamp", ["bmo.variant=niching", "bmo.quota=-1"])
    assert mission_from_dict is not None
