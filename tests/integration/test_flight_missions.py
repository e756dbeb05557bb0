"""The drone missions with every [physics] effect on: no contact, and no drone inside another's
downwash ellipsoid, over seeds 0-4 (a short version of ``python -m bmo3d.studies.safety_check
--all-effects``; docs/crazyflie.md has the full runs' figures)."""

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from bmo3d.mission.load import load_mission
from bmo3d.mission.run import run_mission
from bmo3d.mission.world import safety_radius
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.physics_cfg import all_effects_overrides


def _run(args):
    name, seed, iterations = args
    mission = load_mission(name, all_effects_overrides(load_mission(name).vehicles.type))
    sim = run_mission(mission, seed=seed, iterations=iterations)
    return sim.summary(), np.array([r.positions for r in sim.records])


@pytest.mark.parametrize("name, iterations", [("crazyflie_lights", 4), ("quadrotor_sources", 6)])
def test_drone_missions_with_every_effect_keep_out_of_each_others_downwash(name, iterations):
    mission = load_mission(name)
    spec = kind_spec(mission.vehicles.type).safety
    assert spec is not None and spec.vertical_separation is not None
    radius = safety_radius(mission)
    aspect = spec.min_separation / spec.vertical_separation  # the ellipsoid's horizontal over vertical radius
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(_run, [(name, seed, iterations) for seed in range(5)]))
    for seed, (summary, positions) in enumerate(runs):
        assert summary["collisions"] == 0, seed
        assert "battery_charge" in summary and 0.0 < summary["battery_charge"]["min"] < 1.0
        # the safety layer's own record (every filter update) is in the ellipsoid's metric ...
        assert summary["min_separation_m"] >= spec.keep_out * radius, (seed, summary["min_separation_m"])
        # ... and so is every iteration's end, recomputed here
        d = positions[:, :, None, :] - positions[:, None, :, :]  # (T, N, N, 3)
        ell = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (aspect * d[..., 2]) ** 2)
        n = positions.shape[1]
        ell[:, np.arange(n), np.arange(n)] = np.inf
        assert ell.min() >= spec.keep_out * radius, (seed, ell.min())


def test_the_safety_layer_keeps_a_crazyflie_from_parking_0_3_m_under_another():
    from bmo3d.sim import build_world
    from bmo3d.sim.physics_cfg import PhysicsCfg

    start = np.array([[0.0, 0.0, 1.6], [1.0, 0.0, 1.0]])
    w = build_world("crazyflie", 2, start, physics=PhysicsCfg(downwash=True))
    w.set_targets([[0.0, 0.0, 1.6], [0.0, 0.0, 1.3]])  # asked to park 0.3 m under the other
    w.step(int(8.0 / w.dt))
    d = w.positions()[1] - w.positions()[0]
    spec = kind_spec("crazyflie").safety
    assert spec is not None and spec.vertical_separation is not None
    ell = np.hypot(np.hypot(d[0], d[1]), d[2] * spec.min_separation / spec.vertical_separation)
    assert ell >= spec.keep_out * spec.min_separation
    assert w.count_collisions() == 0
