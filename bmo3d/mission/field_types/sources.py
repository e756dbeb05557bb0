"""``type = "lamps"`` and ``type = "gaussian"``: point sources, static or moving."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import check
from bmo3d.fields.base import Field
from bmo3d.fields.sources import GaussianSources, Lamps
from bmo3d.mission.field_types.common import FieldCfg, SourceCfg, _motion, check_inside_arena, motion_extent


@dataclass(frozen=True)
class LampsCfg(FieldCfg):
    """``type = "lamps"``: lamps hung above the floor (``[[field.sources]]``, position [x, y, height])."""

    type: Literal["lamps"]
    sources: list[SourceCfg]

    def __post_init__(self):
        check(len(self.sources) >= 1, "sources", "a list of [[field.sources]] tables", self.sources)
        for i, s in enumerate(self.sources):
            check(len(s.position) == 3, f"sources[{i}].position", "[x, y, height]", s.position)


@dataclass(frozen=True)
class GaussianCfg(FieldCfg):
    """``type = "gaussian"``: Gaussian bumps (``[[field.sources]]``, positions all of one length)."""

    type: Literal["gaussian"]
    sources: list[SourceCfg]

    def __post_init__(self):
        check(len(self.sources) >= 1, "sources", "a list of [[field.sources]] tables", self.sources)
        dims = sorted({len(s.position) for s in self.sources})
        check(len(dims) == 1, "sources", "every position of the same length", dims)


def lamps(cfg: LampsCfg, mission, where: str) -> Field:
    for i, s in enumerate(cfg.sources):
        reach = motion_extent(s, f"{where}.sources[{i}]")
        check_inside_arena(reach, mission, "a lamp")
        for key, p in reach:
            if not 0 <= p[2] <= mission.arena.ceiling:
                raise BmoInputError(
                    f"{key}: expected a lamp height in [0, arena.ceiling ({mission.arena.ceiling:g})], "
                    f"got {np.round(p, 6).tolist()}"
                )
    motions = [_motion(s, f"{where}.sources[{i}]") for i, s in enumerate(cfg.sources)]
    f = Lamps(motions, [s.intensity * s.sensor_response for s in cfg.sources])
    f.source_cfgs = cfg.sources
    return f


def gaussian(cfg: GaussianCfg, mission, where: str) -> Field:
    for i, s in enumerate(cfg.sources):
        check_inside_arena(motion_extent(s, f"{where}.sources[{i}]"), mission, "a source")
    motions = [_motion(s, f"{where}.sources[{i}]") for i, s in enumerate(cfg.sources)]
    f = GaussianSources(
        motions=motions, amplitudes=[s.intensity for s in cfg.sources], widths=[s.width for s in cfg.sources]
    )
    f.source_cfgs = cfg.sources
    return f
