"""Shared fixtures, and the ``integration`` marker on everything under tests/integration/.

The markers (registered in pyproject.toml): ``slow`` (a whole mission, a study, a long fuzz: ``pytest -m "not
slow"`` is the quick run), ``browser`` (headless Chromium), ``mavsdk`` (the MAVSDK library's own server),
``ray`` (a local Ray cluster) and ``integration`` (set here from the folder, not by hand).
"""

from __future__ import annotations

import ctypes.util
import os
from collections.abc import Callable
from pathlib import Path

# MuJoCo's offscreen renderer needs a GL: without a display, EGL where the system has it (Debian's libegl1,
# which the headless Chromium of .ci/run brings). Set before anything imports mujoco; a test that renders
# skips only where no GL is found.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and ctypes.util.find_library("EGL"):
    os.environ["MUJOCO_GL"] = "egl"

import pytest  # noqa: E402
from helpers import ROOT, builtin_mission_names, free_udp_base, small_mission_table  # noqa: E402

INTEGRATION = Path(__file__).resolve().parent / "integration"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if INTEGRATION in item.path.parents:
            item.add_marker(pytest.mark.integration)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository's root: README.md, missions/, web/ and .ci/ sit there."""
    return ROOT


@pytest.fixture(scope="session")
def mission_names() -> list[str]:
    """The names of the built-in missions, sorted."""
    return builtin_mission_names()


@pytest.fixture
def small_mission() -> Callable[..., object]:
    """A factory of small loaded missions: ``small_mission(vehicle="point", count=3, iterations=4, **tables)``
    (helpers.small_mission_table)."""
    from bmo3d.mission.load import mission_from_dict

    def make(**kw):
        return mission_from_dict(small_mission_table(**kw), "small")

    return make


@pytest.fixture(scope="module")
def udp_ports() -> Callable[..., int]:
    """``udp_ports(n)``: a base port with ``n`` consecutive free loopback UDP ports, new on each call."""
    counter = [30000 + (os.getpid() % 50) * 100]
    return lambda n=1: free_udp_base(counter, n)
