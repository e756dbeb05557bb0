"""Every built-in mission (``missions/*.toml``) loads, steps a few iterations and reports finite JSON.

Each runs in-process through the CLI (``bmo3d run NAME --iterations 2 --json``): two iterations keep
every mission to a few seconds (the Bflybot missions, the slowest, 2-6 s on two busy cores). Like
playground's step-every-environment check: a mission that no longer loads, or whose summary holds
NaN or inf, fails here by name.
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import pytest

from bmo3d.cli.app import main
from bmo3d.mission.load import builtin_missions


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


@pytest.mark.parametrize("name", sorted(builtin_missions()))
def test_every_builtin_mission_steps_and_reports_finite_json(name):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["run", name, "--iterations", "2", "--json"])
    assert code == 0, err.getvalue()
    summary = json.loads(out.getvalue(), parse_constant=_no_constants)
    assert summary["iterations"] == 2 and summary["robots"] >= 2
    bad = [(p, v) for p, v in _numbers(summary) if not math.isfinite(v)]
    assert not bad, bad
