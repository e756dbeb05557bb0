"""What the sweep tests share: a fast sweep of the optimiser, and result rows without their wall times."""

from __future__ import annotations

from bmo3d.sweep import SweepSpec
from bmo3d.sweep.report import load_rows

FAST = SweepSpec("optimize:three-peaks", {"agents": ["6", "12"], "algorithm": ["bmo", "gso"]}, seeds=2, iterations=30)


def comparable_rows(folder) -> list[dict]:
    """Rows without the wall times, which are the only things that may differ between engines."""
    _, _, rows = load_rows(folder)
    return [{k: v for k, v in r.items() if not k.endswith("wall_s")} for r in rows]
