"""``type = "fire"``: a spreading wildfire (Alexandridis et al. 2008) and its heat plume, for quadrotors."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from bmo3d.core.budget import check_budget
from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import check, num
from bmo3d.fields.fire import AlexandridisModel, Landscape, Wildfire
from bmo3d.fields.fire_heat import FireHeatField, Plume, coverage_over_time, false_detections, time_to_detection
from bmo3d.mission.field_types.common import FieldCfg, _frame, _need_box, _r


# --- fire ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FirebreakCfg:
    """A strip without fuel (a road, a river, a cleared line) from ``start`` to ``end``, ``width`` m wide."""

    start: list[float]
    end: list[float]
    width: float = num(20.0, gt=0)
    name: str = ""

    def __post_init__(self):
        check(len(self.start) == 2, "start", "[x, y]", self.start)
        check(len(self.end) == 2, "end", "[x, y]", self.end)


@dataclass(frozen=True)
class PlumeCfg:
    """:class:`~bmo3d.fields.fire_heat.Plume`: kernel ``sigma0`` (m), ``spread`` (m per m of height),
    ``updraft`` (m/s)."""

    sigma0: float = num(15.0, gt=0)
    spread: float = num(0.5, ge=0)
    updraft: float = num(3.0, gt=0)


@dataclass(frozen=True)
class FireCfg(FieldCfg):
    """``type = "fire"``: a wildfire CA over the arena (the forest) and the heat above it.

    ``ignitions`` [[x, y], ...] m; ``wind_speed`` m/s blowing toward ``wind_direction_deg``
    (counter-clockwise from east); terrain a plane rising at ``slope_deg`` toward ``uphill_deg``;
    ``p_veg``, ``p_den``, ``moisture`` the fuel; the fire was lit ``burning_for_s`` before launch;
    ``firebreaks`` strips without fuel; CA constants
    ``step_seconds``, ``burn_steps``, ``moisture_extinction``; ``seed`` of the fire (default the
    mission's). ``survey_altitude`` (default ``vehicles.altitude``) places the peaks (the centroids of
    the burning clusters, cells joined across ``cluster_gap`` m); metrics use
    ``success.detection_radius``, a ``series_every_s`` coverage series and groups of at least
    ``false_min_drones`` drones for false detections.
    """

    type: Literal["fire"]
    ignitions: list[list[float]]
    cell_size: float = num(10.0, gt=0)
    seed: int | None = num(None, ge=0)
    wind_speed: float = num(0.0, ge=0, le=100)
    wind_direction_deg: float = 0.0
    slope_deg: float = num(0.0, ge=0, lt=60)
    uphill_deg: float = 0.0
    p_veg: float = num(0.0, ge=-1, le=1)
    p_den: float = num(0.0, ge=-1, le=1)
    moisture: float = num(0.0, ge=0, le=1)
    firebreaks: list[FirebreakCfg] = field(default_factory=list)
    step_seconds: float = num(60.0, gt=0)
    burn_steps: int = num(1, ge=1)
    moisture_extinction: float = num(0.3, gt=0)
    burning_for_s: float = num(0.0, ge=0)
    survey_altitude: float | None = num(None, gt=0)
    cluster_gap: float = num(30.0, ge=0)
    plume: PlumeCfg = field(default_factory=PlumeCfg)
    series_every_s: float = num(30.0, gt=0)
    false_min_drones: int = num(3, ge=1)

    def __post_init__(self):
        check(
            len(self.ignitions) >= 1 and all(len(p) == 2 for p in self.ignitions),
            "ignitions",
            "a list of [x, y]",
            self.ignitions,
        )


class ReportedWildfire(Wildfire):
    """A :class:`Wildfire` already ``burning_for_s`` seconds old at mission time 0 (when the drones
    launch): every query at mission time ``t`` sees the fire at ``t + burning_for_s``."""

    def __init__(self, *args, burning_for_s: float = 0.0, **kw):
        super().__init__(*args, **kw)
        self.burning_for_s = float(burning_for_s)

    def step_index(self, t: float) -> int:
        return super().step_index(float(t) + self.burning_for_s)


class FireMissionField(FireHeatField):
    """A :class:`FireHeatField` with names for its ignitions, fixed markers and the fire metrics."""

    def __init__(self, fire: Wildfire, cfg: FireCfg, **kw):
        super().__init__(fire, **kw)
        self.cfg = cfg

    def centers(self, t: float = 0.0) -> np.ndarray:
        """One marker per ignition (K, 3) on the ground: the ignition points (the runner's markers
        must keep their count, while the burning clusters of :meth:`peaks` come and go)."""
        ign = self.fire.ignitions
        return np.column_stack([ign, np.zeros(len(ign))])

    def mission_metrics(self, records, positions, alive, detection_radius: float) -> dict:
        """The fire figures of a run: when each ignition was first seen, the burning clusters with a
        drone over them, false detections (series and final), the burnt area."""
        recs = records
        if not recs:
            return {}
        r = detection_radius
        times = np.array([rec.t for rec in recs])
        pos = np.array([rec.positions for rec in recs])  # (T, N, 3)
        alive = recs[-1].alive
        first = time_to_detection(self, times, pos, r)
        every = np.array(
            [0]
            + [
                k
                for k in range(1, len(times))
                if times[k] // self.cfg.series_every_s > times[k - 1] // self.cfg.series_every_s
            ]
            + [len(times) - 1]
        )
        every = np.unique(every)
        cov = coverage_over_time(self, times[every], pos[every], r)
        false = [
            false_detections(self, pos[k][recs[k].alive], float(times[k]), r, min_agents=self.cfg.false_min_drones)
            for k in every
        ]
        ignitions = [
            {"position": [_r(v, 1) for v in p], "first_detection_s": _r(f, 2)}
            for p, f in zip(self.fire.ignitions, first, strict=True)
        ]
        return {
            "fire": {
                "detection_radius_m": r,
                "ignitions": ignitions,
                "ignitions_detected": int(np.isfinite(first).sum()),
                "series": {
                    "t_s": [_r(t, 1) for t in times[every]],
                    "clusters": cov["clusters"].tolist(),
                    "clusters_with_drone": cov["covered"].tolist(),
                    "false_detections": false,
                },
                "clusters_final": int(cov["clusters"][-1]),
                "clusters_with_drone_final": int(cov["covered"][-1]),
                "false_detections_final": int(
                    false_detections(self, pos[-1][alive], times[-1], r, min_agents=self.cfg.false_min_drones)
                ),
                "burnt_area_ha": _r((self.fire.state(times[-1]) >= 2).sum() * self.fire.cell**2 / 1e4, 2),
            }
        }


#: Bytes per cell the fire holds (8 spread probabilities, the terrain, the set-up's temporaries) and
#: per cell and CA step (the kept states); seconds per cell and CA step.
FIRE_CELL_BYTES, FIRE_STATE_BYTES, FIRE_CELL_STEP_S = 200, 1, 40e-9


def mission_duration_s(mission) -> float:
    """An upper bound of a mission's simulated time (s): ``max_time_s``, or every iteration's longest
    physics (the sensing scan, the move's time-out, the quadrotors' 20 s take-off)."""
    b = mission.bmo
    longest = mission.iterations * (b.sense_time_s + b.move_timeout_s) + 20.0
    if mission.vehicles.type == "point":
        longest = float(mission.iterations)
    return longest if mission.max_time_s is None else min(longest, mission.max_time_s)


def _check_fire_size(cfg: FireCfg, mission, where: str, w: int, h: int) -> None:
    """Refuse a fire whose grid or CA history cannot fit, before anything is allocated."""
    cells = float(w) * float(h)
    steps = (cfg.burning_for_s + mission_duration_s(mission)) / cfg.step_seconds + 1
    key = f"{where}.burning_for_s" if cfg.burning_for_s > mission_duration_s(mission) else f"{where}.step_seconds"
    check_budget(f"{where}.cell_size", f"a fire of {w} x {h} cells", bytes_needed=FIRE_CELL_BYTES * cells)
    check_budget(
        key,
        f"{steps:.3g} fire steps of {w} x {h} cells",
        bytes_needed=FIRE_STATE_BYTES * cells * steps,
        total_s=FIRE_CELL_STEP_S * cells * steps,
    )


def _landscape(cfg: FireCfg, mission, where: str) -> Landscape:
    lo, hi = _frame(mission)
    w, h = (int(round(v / cfg.cell_size)) for v in hi - lo)
    if min(w, h) < 3:
        raise BmoInputError(f"{where}.cell_size: expected at most a third of the arena, got {cfg.cell_size!r}")
    _check_fire_size(cfg, mission, where, w, h)
    xs = lo[0] + (np.arange(w) + 0.5) * cfg.cell_size
    ys = lo[1] + (np.arange(h) + 0.5) * cfg.cell_size
    gx, gy = np.meshgrid(xs, ys)  # (H, W): row i along +y
    up = np.radians(cfg.uphill_deg)
    elevation = np.tan(np.radians(cfg.slope_deg)) * ((gx - lo[0]) * np.cos(up) + (gy - lo[1]) * np.sin(up))
    fuel = np.ones((h, w), bool)
    for b in cfg.firebreaks:
        a, e = np.asarray(b.start, float), np.asarray(b.end, float)
        seg = e - a
        u = np.clip(((gx - a[0]) * seg[0] + (gy - a[1]) * seg[1]) / max(seg @ seg, 1e-12), 0, 1)
        d = np.hypot(gx - a[0] - u * seg[0], gy - a[1] - u * seg[1])
        fuel &= d > b.width / 2
    return Landscape(
        elevation, cfg.cell_size, fuel=fuel, p_veg=cfg.p_veg, p_den=cfg.p_den, moisture=cfg.moisture, origin=tuple(lo)
    )


def build(cfg: FireCfg, mission, where: str):
    _need_box(mission, where, "fire")
    lo, hi = _frame(mission)
    for p in cfg.ignitions:
        if not (lo <= p).all() or not (np.asarray(p) < hi).all():
            raise BmoInputError(f"{where}.ignitions: {p} lies outside the arena {lo.tolist()}..{hi.tolist()}")
    model = AlexandridisModel(
        step_seconds=cfg.step_seconds, burn_steps=cfg.burn_steps, moisture_extinction=cfg.moisture_extinction
    )
    alt = mission.vehicles.altitude if cfg.survey_altitude is None else cfg.survey_altitude
    fire = ReportedWildfire(
        _landscape(cfg, mission, where),
        cfg.ignitions,
        wind_speed=cfg.wind_speed,
        wind_direction=np.radians(cfg.wind_direction_deg),
        model=model,
        seed=mission.seed if cfg.seed is None else cfg.seed,
        burning_for_s=cfg.burning_for_s,
    )
    plume = Plume(cfg.plume.sigma0, cfg.plume.spread, cfg.plume.updraft)
    return FireMissionField(fire, cfg, plume=plume, survey_altitude=alt, cluster_gap=cfg.cluster_gap)
