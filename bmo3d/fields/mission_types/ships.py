"""``type = "ships"``: a sea image (generated with ground truth, or a file) for ship detection."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from bmo3d.config import Range, build, check, check_budget, num
from bmo3d.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox
from bmo3d.fields.factory import register_field_type
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.mission_types._common import _dataclass_from, _frame, _need_box, _r, _renamed
from bmo3d.fields.ships import SceneConfig, SeaScene, make_sea_scene
from bmo3d.fields.ships_detect import SHIP_NORMALISATION, detect_ships_bmo, detect_ships_cfar, score_detections


# --- ships ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShipBoxCfg:
    """A ground-truth ship for an image file: centre (m, mission frame), length, beam, heading (deg)."""

    center: list[float]
    length: float = num(gt=0)
    width: float = num(gt=0)
    heading_deg: float = 0.0

    def __post_init__(self):
        check(len(self.center) == 2, "center", "[x, y]", self.center)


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
    resolution: float | None = num(None, gt=0)
    truth: list[ShipBoxCfg] | None = None
    normalisation: dict = field(default_factory=dict)
    outline: str = "agents"
    min_agents: int = num(3, ge=1)
    iou_threshold: float = num(0.3, gt=0, le=1)

    def __post_init__(self):
        check(self.outline in ("agents", "plateau"), "outline", "'agents' or 'plateau'", self.outline)
        check(self.image is None or not self.scene, "scene", "no scene table with an image file", self.scene)
        check(
            self.image is None or self.resolution is not None,
            "resolution",
            "metres per pixel with an image file",
            self.resolution,
        )
        check(self.image is not None or self.truth is None, "truth", "ground truth only with an image file", self.truth)


class ShipMissionField(ImageField):
    """An :class:`ImageField` with the scene's ground truth (peaks: ship centres) and detection metrics."""

    def __init__(
        self,
        raw: np.ndarray,
        resolution: float,
        origin,
        cfg: ShipsCfg,
        norm: SeaNormalisation,
        truth: list[RotatedBox] | None,
    ):
        super().__init__(raw, resolution, origin, normalisation=norm)
        self.cfg = cfg
        self.truth = truth  # boxes in the mission frame, or None when unknown

    def peaks(self, t: float = 0.0):
        if not self.truth:
            return None
        return np.array([[b.cx, b.cy] for b in self.truth])

    def mission_metrics(self, records, positions, alive, detection_radius: float) -> dict:
        """The ships the working robots outline (and the CA-CFAR baseline's), scored against the truth."""
        cfg = self.cfg
        xy = positions[alive][:, :2]
        bmo = detect_ships_bmo(self, xy, cfg.outline, cfg.min_agents)
        base = [
            replace(b, cx=b.cx + self.origin[0], cy=b.cy + self.origin[1])
            for b in detect_ships_cfar(self.raw, self.resolution)
        ]
        out = {"ships": len(self.truth) if self.truth is not None else None, "detections": [_box(b) for b in bmo]}
        if self.truth is not None:
            out |= score_detections(bmo, self.truth, cfg.iou_threshold)
            out["baseline"] = score_detections(base, self.truth, cfg.iou_threshold) | {
                "detector": "CA-CFAR",
                "detections": len(base),
            }
        else:
            out["baseline"] = {"detector": "CA-CFAR", "detections": len(base)}
        for k in ("precision", "recall", "mean_iou"):
            if k in out:
                out[k] = _r(out[k], 4)
                out["baseline"][k] = _r(out["baseline"][k], 4)
        return out


def _box(b: RotatedBox) -> dict:
    return {
        "center": [_r(b.cx, 1), _r(b.cy, 1)],
        "length": _r(b.length, 1),
        "width": _r(b.width, 1),
        "heading_deg": _r(np.degrees(b.heading) % 180, 1),
    }


#: Ranges of the ``[field.scene]`` keys (the generator checks the rest: margins, cloud fractions).
SCENE_RANGES = {
    "size_px": Range(ge=16),
    "resolution": Range(gt=0),
    "n_ships": Range(ge=0, le=1000),
    "beam_ratio": Range(gt=0, le=1),
    "min_gap": Range(ge=0),
    "close_pairs": Range(ge=0),
    "sea_level": Range(ge=0, le=1),
    "wave_amplitude": Range(ge=0, le=1),
    "noise": Range(ge=0, le=1),
}
#: Ranges of the ``[field.normalisation]`` keys.
NORMALISATION_RANGES = {
    "background_m": Range(gt=0),
    "smooth_px": Range(ge=0, le=100),
    "plateau_sigmas": Range(gt=0),
    "power": Range(gt=0, le=100),
    "basin_m": Range(ge=0),
    "basin_level": Range(ge=0, le=1),
    "min_area": Range(ge=0),
}
#: Bytes per pixel the generator and the normaliser hold at once (coordinates, masks, filters).
SCENE_PIXEL_BYTES = 200
#: Seconds per pixel to set a scene up and score it (generated and normalised twice: on load and
#: by the run; the CFAR baseline), measured at 1024 x 1024 on two cores.
SCENE_PIXEL_S = 5e-6


def _check_scene_size(scfg: SceneConfig, where: str) -> None:
    """Refuse a scene that cannot fit (memory per pixel) or whose filters span more than the image."""
    h, w = scfg.size_px
    check_budget(
        f"{where}.size_px",
        f"a {h} x {w} pixel scene",
        bytes_needed=SCENE_PIXEL_BYTES * h * w,
        iteration_s=SCENE_PIXEL_S * h * w * (1 + scfg.n_ships / 10),
    )
    extent = max(h, w) * scfg.resolution
    if scfg.cloud_scale > extent:
        raise BmoInputError(f"{where}.cloud_scale: expected at most the scene's {extent:g} m, got {scfg.cloud_scale:g}")


def _check_image_size(path: Path, where: str) -> None:
    """Read only the image's header and refuse one too large to load (or not an image)."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            w, h = im.size
    except (OSError, Image.DecompressionBombError, ValueError) as exc:
        raise BmoInputError(f"{where}: cannot read {str(path)!r} as an image: {exc}") from None
    check_budget(where, f"a {h} x {w} pixel image", bytes_needed=SCENE_PIXEL_BYTES * h * w)


def _ships(table, mission, where):
    _need_box(mission, where, "ships")
    cfg = build(ShipsCfg, table, where)
    lo, hi = _frame(mission)
    norm = _dataclass_from(
        SeaNormalisation, cfg.normalisation, f"{where}.normalisation", SHIP_NORMALISATION, NORMALISATION_RANGES
    )
    size = float(max(hi - lo))
    for key in ("background_m", "basin_m"):
        if getattr(norm, key) > size:
            raise BmoInputError(
                f"{where}.normalisation.{key}: expected at most the arena's {size:g} m, got {getattr(norm, key):g}"
            )
    try:
        if cfg.image is None:
            scfg = _dataclass_from(SceneConfig, cfg.scene, f"{where}.scene", ranges=SCENE_RANGES)
            _check_scene_size(scfg, f"{where}.scene")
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

            _check_image_size(path, f"{where}.image")
            raw, res = load_grayscale(path), cfg.resolution
            truth = (
                None
                if cfg.truth is None
                else [
                    RotatedBox(b.center[0], b.center[1], b.length, b.width, np.radians(b.heading_deg))
                    for b in cfg.truth
                ]
            )
        f = ShipMissionField(raw, res, lo, cfg, norm, truth)
    except BmoInputError as exc:
        raise _renamed(exc, where, ("image.", "ships.")) from None
    if np.any(f.bounds[1] > hi + 1e-6):
        raise BmoInputError(
            f"arena.size: expected at least the image's {(f.bounds[1] - lo).tolist()} m, got {mission.arena.size}"
        )
    return f


# --- drift ---------------------------------------------------------------------------------------


register_field_type("ships", _ships)
