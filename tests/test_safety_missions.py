"""The built-in physical missions with the safety layer: no robot touches another, no robot comes
closer than the mission's min_separation by more than the controllers' tracking error, and the
sources are still found. One seed each here; ``python -m bmo3d.studies.safety_check --seeds 5``
runs them all (the README's figures)."""

import pytest

from bmo3d.mission import load_mission
from bmo3d.sim.runner import run_mission
from bmo3d.sim.world import MIN_SEPARATION

CASES = [
    ("bflybot_one_lamp", 0, None),
    ("bflybot_two_lamps", 0, 30),
    ("waterbot_sources", 0, 20),
    ("quadrotor_sources", 0, None),
    ("quadrotor_forest_fire", 1, None),
]


@pytest.mark.slow
@pytest.mark.parametrize("name, seed, iterations", CASES)
def test_built_in_missions_have_no_contacts_and_still_find_their_sources(name, seed, iterations):
    mission = load_mission(name)
    s = run_mission(mission, seed=seed, iterations=iterations).summary()
    v = mission.vehicles
    required = v.min_separation if v.min_separation is not None else MIN_SEPARATION[v.type]
    assert s["collisions"] == 0
    assert s["min_separation_m"] >= 0.9 * required
    assert s["sources_detected"] == len(s["sources"]) >= 1
    if iterations is None:
        assert s["success"]
