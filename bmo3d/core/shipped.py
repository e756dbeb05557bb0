"""Folders that ship with bmo3d: ``models/``, ``missions/`` and ``web/``.

In a source checkout they are the repository's top-level folders; in an installed wheel they are
the packages ``bmo3d.models``, ``bmo3d.missions`` and ``bmo3d.web``.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path


def shipped_dir(name: str) -> Path:
    """The folder ``name`` (``"models"``, ``"missions"`` or ``"web"``)."""
    repo = Path(__file__).resolve().parents[2] / name  # bmo3d/core/shipped.py -> the repository
    if repo.is_dir():
        return repo
    return Path(str(importlib.resources.files(f"bmo3d.{name}")))
