"""The one table of planners: a name (a mission's ``[planner] name``, ``bmo3d optimize --algorithm``)
to a :class:`~bmo3d.algorithm.protocol.Planner` class.

Names are looked up in this order: the built-ins (:data:`BUILTIN`), the installed packages' entry
points in the group ``bmo3d.planners`` (``mine = "mypackage.planners:Mine"`` in their
``pyproject.toml``'s ``[project.entry-points."bmo3d.planners"]``), then ``"package.module:Class"``.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from bmo3d.algorithm.gso import GSOPlanner
from bmo3d.algorithm.planner import BMOPlanner, NichingPlanner
from bmo3d.algorithm.pso import PSOPlanner
from bmo3d.core.errors import BmoInputError

#: The built-in planners: the paper's BMO (the default; ``[bmo] variant`` applies), BMO's niching
#: variant, GSO (Krishnanand and Ghose) and the constriction PSO on a ring.
BUILTIN: dict[str, type] = {"bmo": BMOPlanner, "niching": NichingPlanner, "gso": GSOPlanner, "pso": PSOPlanner}

#: The entry point group installed planners register under.
GROUP = "bmo3d.planners"


def installed() -> dict[str, object]:
    """The planners installed packages offer: name -> entry point (not yet loaded)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def names() -> list[str]:
    """Every planner name known without importing a module: the built-ins, then installed ones."""
    return [*BUILTIN, *(k for k in installed() if k not in BUILTIN)]


def planner_class(name: str) -> type:
    """The planner class ``name`` stands for (see the module docstring); one clear error otherwise."""
    if not isinstance(name, str) or not name:
        raise BmoInputError(f"name: expected a planner name, got {name!r}")
    if name in BUILTIN:
        return BUILTIN[name]
    eps = installed()
    try:
        if name in eps:
            cls = eps[name].load()  # type: ignore[attr-defined]
        elif ":" in name:
            module, _, attr = name.partition(":")
            cls = getattr(importlib.import_module(module), attr)
        else:
            raise BmoInputError(
                f"name: expected one of {', '.join(map(repr, names()))} or 'package.module:Class', got {name!r}"
            )
    except BmoInputError:
        raise
    except (ImportError, AttributeError, ValueError) as exc:
        raise BmoInputError(f"name: cannot load the planner {name!r}: {exc}") from None
    if not (isinstance(cls, type) and callable(getattr(cls, "plan", None))):
        raise BmoInputError(f"name: {name!r} is not a planner class (one with a plan method), got {cls!r}")
    return cls


def config_class(cls: type) -> type | None:
    """The dataclass a planner's ``[planner]`` table fills, or None (no keys; BMO's live in ``[bmo]``)."""
    return None if getattr(cls, "uses_bmo_table", False) else getattr(cls, "Config", None)


def make_planner(name: str, config, *, space, dim: int, n: int, rng, step_size: float | None, bmo=None):
    """The planner ``name`` for ``n`` robots: ``config`` its own table (built), ``bmo`` the BMO
    parameters the BMO planners take instead."""
    cls = planner_class(name)
    if getattr(cls, "uses_bmo_table", False):
        config = bmo
    return cls(config, space=space, dim=dim, n=n, rng=rng, step_size=step_size)
