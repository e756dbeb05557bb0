"""Sensing and the radio inside a mission run: latency, channel faults, a swarm with no working robot, occlusion in
the world frame.
"""

import numpy as np
import pytest


def test_latency_delays_both_broadcast_rounds_by_whole_iterations(small_mission):
    from bmo3d.mission.run import run_mission

    for latency in (1, 2):
        sim = run_mission(small_mission(comms={"latency": latency}), seed=0)
        followed = [int((r.lmates != np.arange(3)).sum()) for r in sim.records]
        assert followed[:latency] == [0] * latency  # nothing has arrived yet
        assert all(f > 0 for f in followed[latency:])


def test_channel_faults_hold_between_their_times_and_compound(small_mission):
    from bmo3d.mission.run import MissionRun

    faults = [{"type": "comms", "at_s": 2.0, "until_s": 4.0, "loss": 1.0}, {"type": "comms", "at_s": 6.0, "loss": 1.0}]
    sim = MissionRun(small_mission(iterations=10, faults=faults), seed=0)
    delivered = []
    for _ in range(9):
        before = sim.channel.delivered
        sim.step_iteration()
        delivered.append(sim.channel.delivered - before)
    assert delivered == [12, 12, 0, 0, 12, 12, 0, 0, 0]


def test_a_swarm_with_no_working_robot_still_reports(small_mission):
    from bmo3d.mission.run import run_mission

    faults = [{"type": "stop", "robot": k, "at_s": 1.0} for k in range(3)]
    s = run_mission(small_mission(faults=faults), seed=0).summary()
    assert s["robots_alive"] == 0 and s["success"] is False
    assert s["sources"][0]["robots_within"] == 0


def test_occlusion_in_a_mission_uses_the_world_frame():
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    # Four Bflybots in a row toward a low lamp: each hides the lamp from the one behind it.
    m = load_mission(
        "bflybot_one_lamp",
        [
            'vehicles.placement="explicit"',
            "vehicles.positions=[[0.3, 0.9], [0.55, 0.9], [1.5, 0.3], [1.5, 1.5]]",
            "field.sources.0.position=[0.9, 0.9, 0.1]",
            "sensing.occlusion=true",
            "sensing.noise=0.0",
        ],
    )
    sim = MissionRun(m, seed=0)
    shifted = sim.positions()[:, :2] - sim.offset[:2]
    assert np.allclose(sim.world.positions()[:, :2], shifted)
    blocked = sim.sensors.read(sim.positions(), sim.world.yaws(), 0.0, sim.world, sim.offset)
    clear = MissionRun(
        load_mission(
            "bflybot_one_lamp",
            [
                'vehicles.placement="explicit"',
                "vehicles.positions=[[0.3, 0.9], [0.55, 0.9], [1.5, 0.3], [1.5, 1.5]]",
                "field.sources.0.position=[0.9, 0.9, 0.1]",
                "sensing.noise=0.0",
            ],
        ),
        seed=0,
    )
    seen = clear.sensors.read(clear.positions(), clear.world.yaws(), 0.0)
    assert blocked[0] < 0.5 * seen[0]  # robot 1 stands between robot 0 and the lamp
    assert blocked[1:] == pytest.approx(seen[1:])  # the others see it; the lamp's marker blocks nothing
