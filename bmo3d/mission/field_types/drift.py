"""``type = "drift"``: floating patches that drift with a current and spread."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from bmo3d.core.validate import check, num
from bmo3d.fields.drift import DriftingPatches
from bmo3d.mission.field_types.common import FieldCfg, _frame, _need_box, check_inside_arena


@dataclass(frozen=True)
class PatchCfg:
    """One floating patch: ``position`` [x, y] m at t = 0, ``mass``, ``sigma0`` m, a ``name``."""

    position: list[float]
    mass: float = num(1.0, gt=0)
    sigma0: float = num(3.0, gt=0)
    name: str = ""

    def __post_init__(self):
        check(len(self.position) == 2, "position", "[x, y]", self.position)


@dataclass(frozen=True)
class DriftCfg(FieldCfg):
    """``type = "drift"``: ``[[field.patches]]`` carried by a uniform ``current`` [u, v] m/s and spreading
    with ``diffusivity`` m^2/s (exact advection-diffusion of Gaussian patches)."""

    type: Literal["drift"]
    patches: list[PatchCfg]
    current: list[float] = field(default_factory=lambda: [0.0, 0.0])
    diffusivity: float = num(0.01, ge=0)

    def __post_init__(self):
        check(len(self.patches) >= 1, "patches", "at least one [[field.patches]] table", self.patches)
        check(len(self.current) == 2, "current", "[u, v] in m/s", self.current)


@dataclass(frozen=True)
class _Named:
    name: str
    rgba: tuple = (0.1, 0.8, 0.3, 1.0)


def build(cfg: DriftCfg, mission, where: str):
    _need_box(mission, where, "drift")
    check_inside_arena(
        [(f"{where}.patches[{k}].position", p.position) for k, p in enumerate(cfg.patches)], mission, "a patch"
    )
    lo, hi = _frame(mission)
    f = DriftingPatches(
        [p.position for p in cfg.patches],
        masses=[p.mass for p in cfg.patches],
        sigma0=[p.sigma0 for p in cfg.patches],
        current=cfg.current,
        diffusivity=cfg.diffusivity,
        bounds=(lo, hi),
    )
    f.source_cfgs = [_Named(p.name or f"patch {k}") for k, p in enumerate(cfg.patches)]
    return f
