"""Every script in examples/ runs, short, and gives what its docstring says."""

import runpy

import numpy as np
import pytest
from helpers import ROOT

EXAMPLES = ROOT / "examples"

#: example -> the arguments of a short run
SHORT = {
    "custom_field.py": ["--iterations", "3"],
    "swarm_on_a_field.py": ["--iterations", "200"],
    "mission_step_by_step.py": ["--iterations", "2"],
    "scripted_policy.py": ["--robots", "3", "--iterations", "3"],
}


def test_every_example_has_a_short_run():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(SHORT)


@pytest.mark.parametrize("name", sorted(SHORT))
def test_the_example_runs(name, capsys):
    out = runpy.run_path(str(EXAMPLES / name))["main"](SHORT[name])
    assert capsys.readouterr().out.strip()
    if name == "custom_field.py":  # a Python field of its own: two blinking lamps
        assert out["mission"] == "custom_blinking_lamps" and out["iterations"] == 3 and len(out["sources"]) == 2
    elif name == "scripted_policy.py":  # through the ParallelEnv and a SyncVectorEnv of two
        assert np.isfinite(out["parallel_reward"]) and out["vector_rewards"].shape == (2,)
    elif name == "swarm_on_a_field.py":
        assert len(out["per_peak"]) == 3 and sum(out["per_peak"]) > 0
    else:
        assert out["iterations"] == 2 and out["collisions"] == 0
