"""Mission-file types for the application fields: ``fire``, ``seismic`` (and ``north_pole``), ``ships``, ``drift``.

Importing this module registers the types with :mod:`bmo3d.fields.factory`. Each ``[field]`` table
maps onto a typed ``*Cfg`` dataclass (unknown keys and wrong types are one error naming the key),
the field's own validators check the values (their ``fire.`` / ``ships.`` / ``image.`` / ``drift.``
prefixes are rewritten to the mission key, e.g. ``field.wind_speed``), and the field returned
carries a ``mission_metrics(sim)`` method whose figures the runner adds to ``bmo3d run --json``.

Coordinates are the mission frame: the arena's lower-left corner is ``arena.origin``, and every
position in a field table (ignitions, patches) is in that frame. On a sphere arena the field lives
on the sphere of ``arena.radius`` (any unit; the km figures always use the earth's radius).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from bmo3d.config import build, check
from bmo3d.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox
from bmo3d.fields.drift import DriftingPatches
from bmo3d.fields.factory import register_field_type
from bmo3d.fields.fire import AlexandridisModel, Landscape, Wildfire
from bmo3d.fields.fire_heat import FireHeatField, Plume, coverage_over_time, false_detections, time_to_detection
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.seismic import (
    EARTH_RADIUS_KM,
    NorthPoleField,
    SeismicField,
    capture_errors_km,
    central_angle,
    load_earthquakes,
)
from bmo3d.fields.ships import SceneConfig, SeaScene, make_sea_scene
from bmo3d.fields.ships_detect import SHIP_NORMALISATION, detect_ships_bmo, detect_ships_cfar, score_detections


def _renamed(exc: BmoInputError, where: str, prefixes: tuple[str, ...]) -> BmoInputError:
    """The field module's error with its own key prefix (``fire.``) replaced by the mission's (``field.``)."""
    msg = str(exc)
    for p in prefixes:
        if msg.startswith(p):
            return BmoInputError(f"{where}.{msg[len(p):]}")
    return BmoInputError(f"{where}: {msg}")


def _need_box(mission, where: str, kind: str) -> None:
    if mission.arena.shape != "box":
        raise BmoInputError(f"arena.shape: expected 'box' for field type {kind!r}, got {mission.arena.shape!r}")


def _frame(mission) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(mission.arena.origin, float)
    return lo, lo + np.asarray(mission.arena.size, float)


def _r(x, nd: int = 3):
    """A JSON-ready float (``None`` for NaN / inf)."""
    x = float(x)
    return round(x, nd) if np.isfinite(x) else None


# --- fire ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FirebreakCfg:
    """A strip without fuel (a road, a river, a cleared line) from ``start`` to ``end``, ``width`` m wide."""

    start: list[float]
    end: list[float]
    width: float = 20.0
    name: str = ""

    def __post_init__(self):
        check(len(self.start) == 2 and len(self.end) == 2, "start/end", "[x, y] each", (self.start, self.end))
        check(self.width > 0, "width", "a number > 0", self.width)


@dataclass(frozen=True)
class PlumeCfg:
    """:class:`~bmo3d.fields.fire_heat.Plume`: kernel ``sigma0`` (m), ``spread`` (m per m of height), ``updraft`` (m/s)."""

    sigma0: float = 15.0
    spread: float = 0.5
    updraft: float = 3.0


@dataclass(frozen=True)
class FireCfg:
    """``type = "fire"``: a wildfire CA over the arena (the forest) and the heat above it.

    ``ignitions`` [[x, y], ...] m; ``wind_speed`` m/s blowing toward ``wind_direction_deg``
    (counter-clockwise from east); terrain a plane rising at ``slope_deg`` toward ``uphill_deg``;
    ``p_veg``, ``p_den``, ``moisture`` the fuel; the fire was lit ``burning_for_s`` before launch; ``firebreaks`` strips without fuel; CA constants
    ``step_seconds``, ``burn_steps``, ``moisture_extinction``; ``seed`` of the fire (default the
    mission's). ``survey_altitude`` (default ``vehicles.altitude``) places the peaks (the centroids of
    the burning clusters, cells joined across ``cluster_gap`` m); metrics use
    ``success.detection_radius``, a ``series_every_s`` coverage series and groups of at least
    ``false_min_drones`` drones for false detections.
    """

    type: str
    ignitions: list[list[float]]
    cell_size: float = 10.0
    seed: int | None = None
    wind_speed: float = 0.0
    wind_direction_deg: float = 0.0
    slope_deg: float = 0.0
    uphill_deg: float = 0.0
    p_veg: float = 0.0
    p_den: float = 0.0
    moisture: float = 0.0
    firebreaks: list[FirebreakCfg] = field(default_factory=list)
    step_seconds: float = 60.0
    burn_steps: int = 1
    moisture_extinction: float = 0.3
    burning_for_s: float = 0.0
    survey_altitude: float | None = None
    cluster_gap: float = 30.0
    plume: PlumeCfg = field(default_factory=PlumeCfg)
    series_every_s: float = 30.0
    false_min_drones: int = 3

    def __post_init__(self):
        check(len(self.ignitions) >= 1 and all(len(p) == 2 for p in self.ignitions), "ignitions",
              "a list of [x, y]", self.ignitions)
        check(0 <= self.slope_deg < 60, "slope_deg", "a number in [0, 60)", self.slope_deg)
        check(self.burning_for_s >= 0, "burning_for_s", "a number >= 0", self.burning_for_s)
        check(self.series_every_s > 0, "series_every_s", "a number > 0", self.series_every_s)
        check(self.false_min_drones >= 1, "false_min_drones", "an integer >= 1", self.false_min_drones)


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

    def centres(self, t: float = 0.0) -> np.ndarray:
        """One marker per ignition (K, 3) on the ground: the ignition points (the runner's markers
        must keep their count, while the burning clusters of :meth:`peaks` come and go)."""
        ign = self.fire.ignitions
        return np.column_stack([ign, np.zeros(len(ign))])

    def mission_metrics(self, sim) -> dict:
        recs = sim.records
        if not recs:
            return {}
        r = sim.mission.success.detection_radius
        times = np.array([rec.t for rec in recs])
        pos = np.array([rec.positions for rec in recs])  # (T, N, 3)
        alive = recs[-1].alive
        first = time_to_detection(self, times, pos, r)
        every = np.array([0] + [k for k in range(1, len(times))
                                if times[k] // self.cfg.series_every_s > times[k - 1] // self.cfg.series_every_s]
                         + [len(times) - 1])
        every = np.unique(every)
        cov = coverage_over_time(self, times[every], pos[every], r)
        false = [false_detections(self, pos[k][recs[k].alive], times[k], r, min_agents=self.cfg.false_min_drones)
                 for k in every]
        ignitions = [{"position": [_r(v, 1) for v in p], "first_detection_s": _r(f, 2)}
                     for p, f in zip(self.fire.ignitions, first)]
        return {"fire": {
            "detection_radius_m": r,
            "ignitions": ignitions,
            "ignitions_detected": int(np.isfinite(first).sum()),
            "series": {"t_s": [_r(t, 1) for t in times[every]], "clusters": cov["clusters"].tolist(),
                       "clusters_with_drone": cov["covered"].tolist(), "false_detections": false},
            "clusters_final": int(cov["clusters"][-1]),
            "clusters_with_drone_final": int(cov["covered"][-1]),
            "false_detections_final": int(false_detections(self, pos[-1][alive], times[-1], r,
                                                           min_agents=self.cfg.false_min_drones)),
            "burnt_area_ha": _r((self.fire.state(times[-1]) >= 2).sum() * self.fire.cell**2 / 1e4, 2),
        }}


def _landscape(cfg: FireCfg, mission, where: str) -> Landscape:
    lo, hi = _frame(mission)
    if cfg.cell_size <= 0:
        raise BmoInputError(f"{where}.cell_size: expected a number > 0, got {cfg.cell_size!r}")
    w, h = (int(round(v / cfg.cell_size)) for v in hi - lo)
    if min(w, h) < 3:
        raise BmoInputError(f"{where}.cell_size: expected at most a third of the arena, got {cfg.cell_size!r}")
    xs = lo[0] + (np.arange(w) + 0.5) * cfg.cell_size
    ys = lo[1] + (np.arange(h) + 0.5) * cfg.cell_size
    gx, gy = np.meshgrid(xs, ys)  # (H, W): row i along +y
    up = np.radians(cfg.uphill_deg)
    elevation = np.tan(np.radians(cfg.slope_deg)) * ((gx - lo[0]) * np.cos(up) + (gy - lo[1]) * np.sin(up))
    fuel = np.ones((h, w), bool)
    for k, b in enumerate(cfg.firebreaks):
        a, e = np.asarray(b.start, float), np.asarray(b.end, float)
        seg = e - a
        u = np.clip(((gx - a[0]) * seg[0] + (gy - a[1]) * seg[1]) / max(seg @ seg, 1e-12), 0, 1)
        d = np.hypot(gx - a[0] - u * seg[0], gy - a[1] - u * seg[1])
        fuel &= d > b.width / 2
    return Landscape(elevation, cfg.cell_size, fuel=fuel, p_veg=cfg.p_veg, p_den=cfg.p_den,
                     moisture=cfg.moisture, origin=tuple(lo))


def _fire(table, mission, where):
    _need_box(mission, where, "fire")
    cfg = build(FireCfg, table, where)
    lo, hi = _frame(mission)
    for p in cfg.ignitions:
        if not (lo <= p).all() or not (np.asarray(p) < hi).all():
            raise BmoInputError(f"{where}.ignitions: {p} lies outside the arena {lo.tolist()}..{hi.tolist()}")
    model = AlexandridisModel(step_seconds=cfg.step_seconds, burn_steps=cfg.burn_steps,
                              moisture_extinction=cfg.moisture_extinction)
    alt = mission.vehicles.altitude if cfg.survey_altitude is None else cfg.survey_altitude
    try:
        fire = ReportedWildfire(_landscape(cfg, mission, where), cfg.ignitions, wind_speed=cfg.wind_speed,
                        wind_direction=np.radians(cfg.wind_direction_deg), model=model,
                        seed=mission.seed if cfg.seed is None else cfg.seed, burning_for_s=cfg.burning_for_s)
        plume = Plume(cfg.plume.sigma0, cfg.plume.spread, cfg.plume.updraft)
        return FireMissionField(fire, cfg, plume=plume, survey_altitude=alt, cluster_gap=cfg.cluster_gap)
    except BmoInputError as exc:
        raise _renamed(exc, where, ("fire.",)) from None


# --- seismic and the north pole ------------------------------------------------------------------
@dataclass(frozen=True)
class SeismicCfg:
    """``type = "seismic"``: ``mode = "hotspots"`` (vMF kernels of ``width_deg`` at the epicentres of
    ``events``, name prefixes in ``catalog``, default all of bmo3d's USGS table) or
    ``"north_pole"`` (the paper's case: fitness is the height on the sphere). ``capture_km``: a
    hotspot is captured with a satellite that close (great circle on the earth of ``earth_radius_km``)."""

    type: str
    mode: str = "hotspots"
    events: list[str] | None = None
    catalog: str | None = None
    width_deg: float = 15.0
    capture_km: float = 150.0
    earth_radius_km: float = EARTH_RADIUS_KM

    def __post_init__(self):
        check(self.mode in ("hotspots", "north_pole"), "mode", "'hotspots' or 'north_pole'", self.mode)
        check(self.capture_km > 0, "capture_km", "a number > 0", self.capture_km)
        check(self.earth_radius_km > 0, "earth_radius_km", "a number > 0", self.earth_radius_km)


def _sphere_metrics(sim) -> dict:
    """Largest relative departure of any agent from the sphere over the whole run."""
    rad = sim.mission.arena.radius
    err = max((float(np.abs(np.linalg.norm(r.positions, axis=1) / rad - 1).max()) for r in sim.records), default=0.0)
    return {"sphere_radius_error_rel": err}


class HotspotMissionField(SeismicField):
    """Seismic hotspots with event names; metrics: great-circle capture errors in km."""

    def __init__(self, names, cfg: SeismicCfg, **kw):
        super().__init__(**kw)
        self.names = list(names)
        self.cfg = cfg

    def mission_metrics(self, sim) -> dict:
        pos = sim.positions()[sim.alive]
        err = capture_errors_km(pos, self.peaks(), self.cfg.earth_radius_km)
        hot = [{"name": n, "lat": float(la), "lon": float(lo), "great_circle_error_km": _r(e, 1),
                "captured": bool(e <= self.cfg.capture_km)}
               for n, la, lo, e in zip(self.names, self.lat, self.lon, err)]
        return {"seismic": {"capture_km": self.cfg.capture_km, "hotspots": hot,
                            "hotspots_captured": int((err <= self.cfg.capture_km).sum()),
                            "mean_error_captured_km": _r(err[err <= self.cfg.capture_km].mean(), 1)
                            if (err <= self.cfg.capture_km).any() else None,
                            **_sphere_metrics(sim)}}


class PoleMissionField(NorthPoleField):
    """The paper's north-pole case; metrics: how far the agents are from the pole."""

    def __init__(self, cfg: SeismicCfg, **kw):
        super().__init__(**kw)
        self.cfg = cfg

    def mission_metrics(self, sim) -> dict:
        deg = np.degrees(central_angle(sim.positions()[sim.alive], self.peaks())).ravel()
        return {"north_pole": {"max_angle_deg": _r(deg.max(), 4), "mean_angle_deg": _r(deg.mean(), 4),
                               "max_error_km": _r(np.radians(deg.max()) * self.cfg.earth_radius_km, 1),
                               **_sphere_metrics(sim)}}


def _seismic(table, mission, where, mode=None):
    if mission.arena.shape != "sphere":
        raise BmoInputError(f"arena.shape: expected 'sphere' for field type {table.get('type')!r}, "
                            f"got {mission.arena.shape!r}")
    cfg = build(SeismicCfg, table, where)
    if mode is not None:
        if "mode" in table and table["mode"] != mode:
            raise BmoInputError(f"{where}.mode: expected {mode!r} for type {cfg.type!r}, got {table['mode']!r}")
        cfg = replace(cfg, mode=mode)
    radius = mission.arena.radius
    if cfg.mode == "north_pole":
        return PoleMissionField(cfg, radius=radius)
    try:
        quakes = load_earthquakes(cfg.catalog)
        if cfg.events is not None:
            try:
                quakes = quakes.select(cfg.events)
            except BmoInputError as exc:
                raise BmoInputError(f"{where}.events: {str(exc).removeprefix('earthquakes: ')}") from None
        return HotspotMissionField(quakes.name, cfg, lat=quakes.latitude, lon=quakes.longitude,
                                   magnitudes=quakes.magnitude, radius=radius, width_deg=cfg.width_deg)
    except BmoInputError as exc:
        raise _renamed(exc, where, ("seismic.",)) if not str(exc).startswith(where) else exc from None


# --- ships ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShipBoxCfg:
    """A ground-truth ship for an image file: centre (m, mission frame), length, beam, heading (deg)."""

    center: list[float]
    length: float
    width: float
    heading_deg: float = 0.0

    def __post_init__(self):
        check(len(self.center) == 2, "center", "[x, y]", self.center)
        check(self.length > 0 and self.width > 0, "length/width", "numbers > 0", (self.length, self.width))


@dataclass(frozen=True)
class ShipsCfg:
    """``type = "ships"``: a sea image on the arena floor. Either a generated scene (``seed`` and a
    ``[field.scene]`` table of :class:`~bmo3d.fields.ships.SceneConfig` keys) or ``image``, a file
    path (relative to the mission file) at ``resolution`` m/pixel with optional ground truth
    ``truth``. ``[field.normalisation]``: :class:`~bmo3d.fields.image.SeaNormalisation` keys (default
    the ship search's, with a 60 m basin). Detection: ``outline``, ``min_agents``,
    ``iou_threshold``; the CFAR baseline runs on the same raw image."""

    type: str
    seed: int | None = None
    scene: dict = field(default_factory=dict)
    image: str | None = None
    resolution: float | None = None
    truth: list[ShipBoxCfg] | None = None
    normalisation: dict = field(default_factory=dict)
    outline: str = "agents"
    min_agents: int = 3
    iou_threshold: float = 0.3

    def __post_init__(self):
        check(self.outline in ("agents", "plateau"), "outline", "'agents' or 'plateau'", self.outline)
        check(self.min_agents >= 1, "min_agents", "an integer >= 1", self.min_agents)
        check(0 < self.iou_threshold <= 1, "iou_threshold", "a number in (0, 1]", self.iou_threshold)
        check(self.image is None or not self.scene, "scene", "no scene table with an image file", self.scene)
        check(self.image is None or self.resolution is not None, "resolution",
              "metres per pixel with an image file", self.resolution)
        check(self.image is not None or self.truth is None, "truth", "ground truth only with an image file",
              self.truth)


class ShipMissionField(ImageField):
    """An :class:`ImageField` with the scene's ground truth (peaks: ship centres) and detection metrics."""

    def __init__(self, raw: np.ndarray, resolution: float, origin, cfg: ShipsCfg, norm: SeaNormalisation,
                 truth: list[RotatedBox] | None):
        super().__init__(raw, resolution, origin, normalisation=norm)
        self.cfg = cfg
        self.truth = truth  # boxes in the mission frame, or None when unknown

    def peaks(self, t: float = 0.0):
        if not self.truth:
            return None
        return np.array([[b.cx, b.cy] for b in self.truth])

    def mission_metrics(self, sim) -> dict:
        cfg = self.cfg
        xy = sim.positions()[sim.alive][:, :2]
        bmo = detect_ships_bmo(self, xy, cfg.outline, cfg.min_agents)
        base = [replace(b, cx=b.cx + self.origin[0], cy=b.cy + self.origin[1])
                for b in detect_ships_cfar(self.raw, self.resolution)]
        out = {"ships": len(self.truth) if self.truth is not None else None,
               "detections": [_box(b) for b in bmo]}
        if self.truth is not None:
            out |= score_detections(bmo, self.truth, cfg.iou_threshold)
            out["baseline"] = score_detections(base, self.truth, cfg.iou_threshold) | {"detector": "CA-CFAR",
                                                                                      "detections": len(base)}
        else:
            out["baseline"] = {"detector": "CA-CFAR", "detections": len(base)}
        for k in ("precision", "recall", "mean_iou"):
            if k in out:
                out[k] = _r(out[k], 4)
                out["baseline"][k] = _r(out["baseline"][k], 4)
        return out


def _box(b: RotatedBox) -> dict:
    return {"center": [_r(b.cx, 1), _r(b.cy, 1)], "length": _r(b.length, 1), "width": _r(b.width, 1),
            "heading_deg": _r(np.degrees(b.heading) % 180, 1)}


def _dataclass_from(cls, table: dict, where: str, base=None):
    """``cls`` (or ``replace(base)``) with the keys of ``table``; tuples checked for their length."""
    names = {f.name for f in fields(cls)} - {"ships"}
    unknown = sorted(set(table) - names)
    if unknown:
        raise BmoInputError(f"{where}.{unknown[0]}: unknown key; expected one of {', '.join(sorted(names))}")
    base = base if base is not None else cls()
    kw = {}
    for k, v in table.items():
        old = getattr(base, k)
        if isinstance(old, tuple):
            if not isinstance(v, list) or len(v) != len(old):
                raise BmoInputError(f"{where}.{k}: expected a list of {len(old)} numbers, got {v!r}")
            v = tuple(v)
        elif isinstance(old, (int, float)) and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise BmoInputError(f"{where}.{k}: expected a number, got {v!r}")
        elif isinstance(old, int) and not isinstance(old, bool) and not isinstance(v, int):
            raise BmoInputError(f"{where}.{k}: expected an integer, got {v!r}")
        kw[k] = v
    return replace(base, **kw)


def _ships(table, mission, where):
    _need_box(mission, where, "ships")
    cfg = build(ShipsCfg, table, where)
    lo, hi = _frame(mission)
    norm = _dataclass_from(SeaNormalisation, cfg.normalisation, f"{where}.normalisation", SHIP_NORMALISATION)
    try:
        if cfg.image is None:
            scfg = _dataclass_from(SceneConfig, cfg.scene, f"{where}.scene")
            try:
                scene: SeaScene = make_sea_scene(scfg, mission.seed if cfg.seed is None else cfg.seed)
            except BmoInputError as exc:
                raise _renamed(exc, f"{where}.scene", ("ships.",)) from None
            raw, res = scene.image, scene.resolution
            truth = [replace(b, cx=b.cx + lo[0], cy=b.cy + lo[1]) for b in scene.ships]
        else:
            path = Path(cfg.image)
            if not path.is_absolute() and mission.source and Path(mission.source).exists():
                path = Path(mission.source).parent / path
            if not path.exists():
                raise BmoInputError(f"{where}.image: no such file {str(path)!r}")
            from bmo3d.fields.image import load_grayscale

            raw, res = load_grayscale(path), cfg.resolution
            truth = None if cfg.truth is None else [
                RotatedBox(b.center[0], b.center[1], b.length, b.width, np.radians(b.heading_deg)) for b in cfg.truth]
        f = ShipMissionField(raw, res, lo, cfg, norm, truth)
    except BmoInputError as exc:
        raise _renamed(exc, where, ("image.", "ships.")) from None
    if np.any(f.bounds[1] > hi + 1e-6):
        raise BmoInputError(f"arena.size: expected at least the image's {(f.bounds[1] - lo).tolist()} m, "
                            f"got {mission.arena.size}")
    return f


# --- drift ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PatchCfg:
    """One floating patch: ``position`` [x, y] m at t = 0, ``mass``, ``sigma0`` m, a ``name``."""

    position: list[float]
    mass: float = 1.0
    sigma0: float = 3.0
    name: str = ""

    def __post_init__(self):
        check(len(self.position) == 2, "position", "[x, y]", self.position)
        check(self.mass > 0, "mass", "a number > 0", self.mass)
        check(self.sigma0 > 0, "sigma0", "a number > 0", self.sigma0)


@dataclass(frozen=True)
class DriftCfg:
    """``type = "drift"``: ``[[field.patches]]`` carried by a uniform ``current`` [u, v] m/s and spreading
    with ``diffusivity`` m^2/s (exact advection-diffusion of Gaussian patches)."""

    type: str
    patches: list[PatchCfg]
    current: list[float] = field(default_factory=lambda: [0.0, 0.0])
    diffusivity: float = 0.01

    def __post_init__(self):
        check(len(self.patches) >= 1, "patches", "at least one [[field.patches]] table", self.patches)
        check(len(self.current) == 2, "current", "[u, v] in m/s", self.current)
        check(self.diffusivity >= 0, "diffusivity", "a number >= 0", self.diffusivity)


@dataclass(frozen=True)
class _Named:
    name: str
    rgba: tuple = (0.1, 0.8, 0.3, 1.0)


def _drift(table, mission, where):
    _need_box(mission, where, "drift")
    cfg = build(DriftCfg, table, where)
    lo, hi = _frame(mission)
    try:
        f = DriftingPatches([p.position for p in cfg.patches], masses=[p.mass for p in cfg.patches],
                            sigma0=[p.sigma0 for p in cfg.patches], current=cfg.current,
                            diffusivity=cfg.diffusivity, bounds=(lo, hi))
    except BmoInputError as exc:
        raise _renamed(exc, where, ("drift.",)) from None
    f.source_cfgs = [_Named(p.name or f"patch {k}") for k, p in enumerate(cfg.patches)]
    return f


register_field_type("fire", _fire)
register_field_type("seismic", _seismic)
register_field_type("north_pole", lambda table, mission, where: _seismic(table, mission, where, "north_pole"))
register_field_type("ships", _ships)
register_field_type("drift", _drift)
