"""What the tests share: the repository's folders, free loopback ports, the built-in missions and a small
mission to run in a second. tests/conftest.py puts this folder on ``sys.path`` and serves these as fixtures
too; a module that needs one at import time (a parametrize list, a helper called outside a test) imports it.
"""

from __future__ import annotations

import socket
from pathlib import Path

#: The repository's root (README.md, missions/, web/, .ci/).
ROOT = Path(__file__).resolve().parents[1]
MISSIONS_DIR = ROOT / "missions"


def free_udp_base(counter: list, n: int = 1, stride: int = 10) -> int:
    """A base port with ``n`` consecutive free UDP ports on 127.0.0.1, advancing ``counter[0]`` by ``stride``.

    Binds are exclusive and other runs share the machine, so each module keeps its own counter."""
    while True:
        counter[0] += stride
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", counter[0] + k))
            return counter[0]
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()


def builtin_mission_names() -> list[str]:
    """The built-in missions (``missions/*.toml``), sorted by name."""
    from bmo3d.mission.load import builtin_missions

    return sorted(builtin_missions())


def small_mission_table(vehicle: str = "point", count: int = 3, iterations: int = 4, **tables) -> dict:
    """A mission table that runs in well under a second: ``count`` robots of ``vehicle`` placed at random in
    a 10 m square around one Gaussian source; keyword tables (``comms={...}``, ``faults=[...]``) replace or
    add top-level keys."""
    data = {
        "name": "small",
        "iterations": iterations,
        "vehicles": {"type": vehicle, "count": count},
        "arena": {"size": [10, 10]},
        "bmo": {"step_size": 0.5},
        "field": {"type": "gaussian", "sources": [{"position": [5.0, 5.0], "width": 3.0}]},
    }
    data.update(tables)
    return data
