"""``type = "seismic"`` and ``"north_pole"``: fields on a sphere arena (satellites)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import central_angle
from bmo3d.core.validate import check, num
from bmo3d.fields.seismic import (
    EARTH_RADIUS_KM,
    NorthPoleField,
    SeismicField,
    capture_errors_km,
    load_earthquakes,
)
from bmo3d.mission.field_types.common import FieldCfg, _r


@dataclass(frozen=True)
class SeismicCfg(FieldCfg):
    """``type = "seismic"``: ``mode = "hotspots"`` (the default: vMF kernels of ``width_deg`` at the
    epicentres of ``events``, name prefixes in ``catalog``, default all of bmo3d's USGS table) or
    ``"north_pole"`` (the paper's case: fitness is the height on the sphere), which ``type =
    "north_pole"`` is too. ``capture_km``: a hotspot is captured with a satellite that close (great
    circle on the earth of ``earth_radius_km``)."""

    type: Literal["seismic", "north_pole"]
    mode: Literal["hotspots", "north_pole"] | None = None
    events: list[str] | None = None
    catalog: str | None = None
    width_deg: float = num(15.0, gt=0, le=180)
    capture_km: float = num(150.0, gt=0)
    earth_radius_km: float = num(EARTH_RADIUS_KM, gt=0)

    def __post_init__(self):
        if self.type == "north_pole":
            check(self.mode in (None, "north_pole"), "mode", "'north_pole' for type 'north_pole'", self.mode)
        object.__setattr__(self, "mode", self.mode or ("north_pole" if self.type == "north_pole" else "hotspots"))


def _sphere_metrics(records, rad: float) -> dict:
    """Largest relative departure of any agent from the sphere of radius ``rad`` over the whole run."""
    err = max((float(np.abs(np.linalg.norm(r.positions, axis=1) / rad - 1).max()) for r in records), default=0.0)
    return {"sphere_radius_error_rel": err}


class HotspotMissionField(SeismicField):
    """Seismic hotspots with event names; metrics: great-circle capture errors in km."""

    def __init__(self, names, cfg: SeismicCfg, **kw):
        super().__init__(**kw)
        self.names = list(names)
        self.cfg = cfg

    def mission_metrics(self, records, positions, alive, detection_radius: float) -> dict:
        """Each hotspot's great-circle error (km) from the nearest working satellite, and captured or not."""
        pos = positions[alive]
        err = capture_errors_km(pos, self.peaks(), self.cfg.earth_radius_km)
        hot = [
            {
                "name": n,
                "lat": float(la),
                "lon": float(lo),
                "great_circle_error_km": _r(e, 1),
                "captured": bool(e <= self.cfg.capture_km),
            }
            for n, la, lo, e in zip(self.names, self.lat, self.lon, err, strict=True)
        ]
        return {
            "seismic": {
                "capture_km": self.cfg.capture_km,
                "hotspots": hot,
                "hotspots_captured": int((err <= self.cfg.capture_km).sum()),
                "mean_error_captured_km": _r(err[err <= self.cfg.capture_km].mean(), 1)
                if (err <= self.cfg.capture_km).any()
                else None,
                **_sphere_metrics(records, self.radius),
            }
        }


class PoleMissionField(NorthPoleField):
    """The paper's north-pole case; metrics: how far the agents are from the pole."""

    def __init__(self, cfg: SeismicCfg, **kw):
        super().__init__(**kw)
        self.cfg = cfg

    def mission_metrics(self, records, positions, alive, detection_radius: float) -> dict:
        """How far the working agents are from the pole (degrees and km)."""
        deg = np.degrees(central_angle(positions[alive][:, None], self.peaks()[None])).ravel()
        return {
            "north_pole": {
                "max_angle_deg": _r(deg.max(), 4),
                "mean_angle_deg": _r(deg.mean(), 4),
                "max_error_km": _r(np.radians(deg.max()) * self.cfg.earth_radius_km, 1),
                **_sphere_metrics(records, self.radius),
            }
        }


def build(cfg: SeismicCfg, mission, where: str):
    if mission.arena.shape != "sphere":
        raise BmoInputError(f"arena.shape: expected 'sphere' for field type {cfg.type!r}, got {mission.arena.shape!r}")
    radius = mission.arena.radius
    if cfg.mode == "north_pole":
        return PoleMissionField(cfg, radius=radius)
    quakes = load_earthquakes(cfg.catalog)
    if cfg.events is not None:
        try:
            quakes = quakes.select(cfg.events)
        except BmoInputError as exc:
            raise BmoInputError(f"{where}.events: {str(exc).removeprefix('earthquakes: ')}") from None
    return HotspotMissionField(
        quakes.name,
        cfg,
        lat=quakes.latitude,
        lon=quakes.longitude,
        magnitudes=quakes.magnitude,
        radius=radius,
        width_deg=cfg.width_deg,
    )
