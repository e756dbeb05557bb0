"""Every built-in planner (and a plugin's) flies ``bmo3d bridge`` against the simulated PX4 fleet."""

import threading
from dataclasses import replace

import numpy as np
import pytest
from helpers import free_udp_base
from mavlink_kit import MISSION
from test_planners import plugin  # noqa: F401 (the fixture)

from bmo3d.mavlink import Emulator, EmulatorCfg, Endpoint, WorldBackend
from bmo3d.mavlink.bridge import BridgeCfg
from bmo3d.mavlink.flight import fly, make_bridge, mission_field, mission_world
from bmo3d.mission.load import load_mission
from bmo3d.mission.schema import PlannerCfg

_PORT = [19400]


def _fly(mission, iterations=3):
    world = mission_world(mission)
    port = free_udp_base(_PORT, world.n, 10)
    em = Emulator(WorldBackend(world), EmulatorCfg(base_port=port), field=mission_field(mission))
    stop = threading.Event()
    th = threading.Thread(target=em.run, kwargs={"stop": stop, "duration": 120.0}, daemon=True)
    th.start()
    try:
        eps = [Endpoint("udpin", "127.0.0.1", port + i) for i in range(world.n)]
        b = make_bridge(mission, eps, BridgeCfg(arm=True), field=mission_field(mission))
        inside = []
        out = fly(b, iterations, lambda it, br: inside.append(bool(b.fence.contains(br.targets_w).all())))
        return out, inside, world
    finally:
        stop.set()
        th.join(5.0)
        em.close()


@pytest.fixture
def quad3(tmp_path):
    path = tmp_path / "quad3.toml"
    path.write_text(MISSION)
    return load_mission(path)


@pytest.mark.parametrize("name", ["bmo", "niching", "gso", "pso"])  # BMO also in tests/unit/mavlink/test_bridge.py
def test_a_builtin_planner_flies_the_bridge(quad3, name):
    mission = load_mission(quad3.source, [f"planner.name={name}"])
    out, inside, world = _fly(mission)
    assert out["status"] == "ok" and out["iterations"] == 3, out
    assert all(inside) and world.collision_events == 0
    assert (world.positions()[:, 2] > 1.5).all()


def test_a_plugin_planner_flies_the_bridge(quad3, plugin):  # noqa: F811
    from bmo3d.algorithm.registry import planner_class

    mission = replace(quad3, planner=PlannerCfg("greedy", planner_class("greedy").Config()))  # by its entry point
    out, inside, world = _fly(mission)
    assert out["status"] == "ok" and all(inside) and world.collision_events == 0
    assert np.isfinite(world.positions()).all()
