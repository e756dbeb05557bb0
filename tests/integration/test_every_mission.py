"""Every built-in mission (``missions/*.toml``) loads, builds its world, steps and reports finite JSON.

Two iterations keep every mission to a few seconds (the Bflybot missions, the slowest, 2-6 s on two busy
cores). Like playground's step-every-environment check: a mission that no longer loads, whose world does
not build, whose state or summary holds NaN or inf, fails here by name. The one place that checks it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import builtin_mission_names

from bmo3d.mission.load import builtin_missions, load_mission
from bmo3d.mission.run import MissionRun

#: The paper's missions and the first of each vehicle kind: they must stay built in.
REQUIRED = {
    "bflybot_one_lamp",
    "bflybot_two_lamps",
    "bflybot_red_blue",
    "bflybot_lamps_linear",
    "bflybot_lamp_circle",
    "bflybot_lamps_updown",
    "waterbot_sources",
    "quadrotor_sources",
}
#: The summary key an application field adds (its mission_metrics), by field type.
APPLICATION_KEY = {
    "fire": "fire",
    "seismic": "seismic",
    "north_pole": "north_pole",
    "ships": "recall",
    "drift": "tracking_error_m",
}


def _no_constants(token):
    raise ValueError(f"non-standard JSON constant {token}")


def _numbers(node, path="summary"):
    """Every number in a JSON tree, with its path."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, node


@pytest.mark.parametrize("name", builtin_mission_names())
def test_every_builtin_mission_loads_and_steps(name, mission_names):
    assert REQUIRED <= set(mission_names)
    mission = load_mission(builtin_missions()[name], ["iterations=2"])
    assert mission.name == name and mission.vehicles.count >= 2

    run = MissionRun(mission)  # its world: MuJoCo robots, or points on a plane or a sphere
    assert np.isfinite(run.positions()).all()
    while not run.done:
        run.step_iteration()
    assert run.iteration == 2 and len(run.records) == 2 and run.time > 0
    for rec in run.records:
        for key in ("positions", "estimates", "uv", "fitness"):
            assert np.isfinite(getattr(rec, key)).all(), (rec.iteration, key)

    # the summary as `bmo3d run NAME --json` prints it: standard JSON, every number finite
    summary = json.loads(json.dumps(run.summary()), parse_constant=_no_constants)
    assert summary["iterations"] == 2 and summary["robots"] == mission.vehicles.count
    bad = [(p, v) for p, v in _numbers(summary) if not math.isfinite(v)]
    assert not bad, bad
    key = APPLICATION_KEY.get(mission.field.type)
    assert key is None or key in summary, (mission.field.type, sorted(summary))
