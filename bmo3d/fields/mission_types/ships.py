"""``type = "ships"``: a sea image (generated with ground truth, or a file) for ship detection."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from bmo3d.config import build, check
from bmo3d.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox
from bmo3d.fields.factory import register_field_type
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.ships import SceneConfig, SeaScene, make_sea_scene
from bmo3d.fields.ships_detect import SHIP_NORMALISATION, detect_ships_bmo, detect_ships_cfar, score_detections
from bmo3d.fields.mission_types._common import _dataclass_from, _frame, _need_box, _r, _renamed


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


register_field_type("ships", _ships)
