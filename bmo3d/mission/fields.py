"""Fields from mission files: the ``[field]`` table, a typed :class:`FieldCfg` chosen by ``type``.

The mission loader builds the table into its config dataclass (unknown keys, wrong types, ranges:
one error naming the key) and :func:`validate_field` builds the field from it once, checking what
needs the arena; a run builds its own (:func:`build_field`). Every type is one row of
:data:`FIELD_TYPES`: its config dataclass and its builder ``(cfg, mission, where) -> Field``. To add
a type, write both in a module of :mod:`bmo3d.mission.field_types` and add the row.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.fields.base import Field
from bmo3d.mission.field_types import drift, fire, seismic, ships, sources
from bmo3d.mission.field_types.common import FieldCfg, MotionCfg, SourceCfg

__all__ = ["FIELD_TYPES", "FieldCfg", "MotionCfg", "SourceCfg", "build_field", "source_count", "validate_field"]

#: The one table of field types: config dataclass -> builder(cfg, mission, where) -> Field.
FIELD_TYPES: dict[type, Callable[[Any, Any, str], Field]] = {
    sources.LampsCfg: sources.lamps,
    sources.GaussianCfg: sources.gaussian,
    fire.FireCfg: fire.build,
    seismic.SeismicCfg: seismic.build,
    ships.ShipsCfg: ships.build,
    drift.DriftCfg: drift.build,
}
for _cfg in FIELD_TYPES:
    FieldCfg.variant(_cfg)


def build_field(mission) -> Field:
    """The field of a mission's ``[field]`` table, new (a run's field has state of its own: a fire burns)."""
    cfg = mission.field
    try:
        return FIELD_TYPES[type(cfg)](cfg, mission, "field")
    except BmoInputError as exc:
        msg = str(exc)
        table = msg.split(":", 1)[0].split(".", 1)[0].split("[", 1)[0]
        if table in {f.name for f in dataclasses.fields(mission)}:
            raise
        raise BmoInputError(f"field: {msg}") from None  # a field module's own check
    except (ValueError, TypeError) as exc:
        raise BmoInputError(f"field: {exc}") from None


def validate_field(mission) -> Field:
    """The mission's field, built once on load: raises :class:`BmoInputError` unless it builds and
    suits the arena and the success criteria."""
    field = build_field(mission)
    if mission.arena.shape == "sphere" and field.dim != 3:
        raise BmoInputError(
            f"field.type: a sphere arena needs a field on the sphere (seismic, north_pole), "
            f"got the {field.dim}-D {mission.field.type!r}"
        )
    need = mission.success.sources_detected
    if need != "all":
        have = source_count(field)
        if have is not None and need > have:
            raise BmoInputError(
                f"success.sources_detected: expected at most the field's {have} sources (or 'all'), got {need}"
            )
    return field


def source_count(field) -> int | None:
    """How many sources a field has to find (its markers), or ``None`` when it does not know."""
    centers = field.centers(0.0) if hasattr(field, "centers") else field.peaks(0.0)
    return None if centers is None else len(np.atleast_2d(centers)) if np.size(centers) else 0
