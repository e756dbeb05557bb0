"""Sensors and the radio: the LDR scan, occlusion by MuJoCo geometry, noise, loss and latency."""

import numpy as np
import pytest

from bmo3d.fields import Lamps
from bmo3d.fields.motion import Static
from bmo3d.mission.schema import CommsCfg, SensingCfg
from bmo3d.sim.comms import Channel
from bmo3d.sim.sensing import Sensors, ldr_scan, line_of_sight


def lamp():
    return Lamps([Static([1.0, 0.0, 0.6])], [14.0])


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


def test_channel_loss_range_and_latency():
    n = 50
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 10, (n, 3))
    alive = np.ones(n, dtype=bool)
    lossy = Channel(n, CommsCfg(loss=0.3), np.random.default_rng(0))
    box = lossy.broadcast(alive, pos, uv=np.arange(n, dtype=float))
    assert box.valid.diagonal().sum() == 0
    assert 0.25 < 1 - box.valid.sum() / (n * (n - 1)) < 0.35
    ranged = Channel(n, CommsCfg(range=3.0), np.random.default_rng(0)).broadcast(alive, pos, uv=np.zeros(n))
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    assert (d[ranged.valid] <= 3.0).all() and ranged.valid.sum() > 0
    late = Channel(n, CommsCfg(latency=2), np.random.default_rng(0))
    got = [late.broadcast(alive, pos, uv=np.full(n, float(k))) for k in range(4)]
    assert not got[0].valid.any() and not got[1].valid.any()
    assert got[2]["uv"][0, 0] == 0.0 and got[3]["uv"][0, 0] == 1.0  # two rounds late
    dead = alive.copy()
    dead[7] = False
    box = Channel(n, CommsCfg(), np.random.default_rng(0)).broadcast(dead, pos, uv=np.zeros(n))
    assert not box.valid[:, 7].any()  # a stopped robot sends nothing


def _point_mission(**extra):
    from bmo3d.mission.load import mission_from_dict

    data = {
        "name": "edge",
        "iterations": 4,
        "vehicles": {"type": "point", "count": 3},
        "arena": {"size": [10, 10]},
        "bmo": {"step_size": 0.5},
        "field": {"type": "gaussian", "sources": [{"position": [5.0, 5.0], "width": 3.0}]},
    }
    data.update(extra)
    return mission_from_dict(data)


def test_latency_delays_both_broadcast_rounds_by_whole_iterations():
    from bmo3d.mission.run import run_mission

    for latency in (1, 2):
        sim = run_mission(_point_mission(comms={"latency": latency}), seed=0)
        followed = [int((r.lmates != np.arange(3)).sum()) for r in sim.records]
        assert followed[:latency] == [0] * latency  # nothing has arrived yet
        assert all(f > 0 for f in followed[latency:])


def test_channel_faults_hold_between_their_times_and_compound():
    from bmo3d.mission.run import MissionRun

    faults = [{"type": "comms", "at_s": 2.0, "until_s": 4.0, "loss": 1.0}, {"type": "comms", "at_s": 6.0, "loss": 1.0}]
    sim = MissionRun(_point_mission(iterations=10, faults=faults), seed=0)
    delivered = []
    for _ in range(9):
        before = sim.channel.delivered
        sim.step_iteration()
        delivered.append(sim.channel.delivered - before)
    assert delivered == [12, 12, 0, 0, 12, 12, 0, 0, 0]


def test_a_swarm_with_no_working_robot_still_reports():
    from bmo3d.mission.run import run_mission

    faults = [{"type": "stop", "robot": k, "at_s": 1.0} for k in range(3)]
    s = run_mission(_point_mission(faults=faults), seed=0).summary()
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
