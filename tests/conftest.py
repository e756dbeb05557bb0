"""Shared fixtures, and the ``integration`` marker on everything under tests/integration/.

The markers (registered in pyproject.toml): ``slow`` (a whole mission, a study, a long fuzz: ``pytest -m "not
slow"`` is the quick run), ``browser`` (headless Chromium), ``mavsdk`` (the MAVSDK library's own server),
``ray`` (a local Ray cluster) and ``integration`` (set here from the folder, not by hand).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers import ROOT, builtin_mission_names, free_udp_base, small_mission_table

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
