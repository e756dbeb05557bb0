"""``type = "ships"``: a sea image (generated with ground truth, or a file) for ship detection."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from bmo3d.core.budget import check_budget
from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import check, num
from bmo3d.fields._polygons import RotatedBox
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.ships import SeaScene, SeaSceneCfg, make_sea_scene
from bmo3d.mission.field_types.common import FieldCfg, _frame, _need_box, _r
from bmo3d.mission.ships_detect import SHIP_NORMALISATION, detect_ships_bmo, detect_ships_cfar, score_detections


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


_SCENE, _NORM = SeaSceneCfg, SHIP_NORMALISATION  # where the defaults are declared


@dataclass(frozen=True)
class SceneCfg:
    """The ``[field.scene]`` table: the :class:`~bmo3d.fields.ships.SeaSceneCfg` keys a mission sets
    (its defaults), each with its range; explicit ``ships`` are not a mission key."""

    size_px: tuple[int, int] = num(_SCENE.size_px, ge=16)
    resolution: float = num(_SCENE.resolution, gt=0)
    n_ships: int = num(_SCENE.n_ships, ge=0, le=1000)
    ship_length: tuple[float, float] = num(_SCENE.ship_length, gt=0)
    beam_ratio: tuple[float, float] = num(_SCENE.beam_ratio, gt=0, le=1)
    min_gap: float = num(_SCENE.min_gap, ge=0)
    close_pairs: int = num(_SCENE.close_pairs, ge=0)
    margin: float = num(_SCENE.margin, ge=0)
    sea_level: float = num(_SCENE.sea_level, ge=0, le=1)
    wave_amplitude: float = num(_SCENE.wave_amplitude, ge=0, le=1)
    noise: float = num(_SCENE.noise, ge=0, le=1)
    glint_density: float = num(_SCENE.glint_density, ge=0, le=1)
    cloud_cover: float = num(_SCENE.cloud_cover, ge=0, le=1)
    cloud_opacity: float = num(_SCENE.cloud_opacity, ge=0, le=1)
    cloud_scale: float = num(_SCENE.cloud_scale, gt=0)

    def __post_init__(self):
        lo, hi = self.ship_length
        check(lo <= hi, "ship_length", "[min, max] with min <= max", list(self.ship_length))
        check(
            2 * self.close_pairs <= self.n_ships,
            "close_pairs",
            f"0..n_ships/2 ({self.n_ships} ships)",
            self.close_pairs,
        )
        room = min(self.size_px) * self.resolution
        check(
            hi + 2 * self.margin < room, "margin", f"room for the longest ship in the scene's {room:g} m", self.margin
        )

    def scene_config(self) -> SeaSceneCfg:
        return SeaSceneCfg(**dataclasses.asdict(self))


@dataclass(frozen=True)
class NormalisationCfg:
    """The ``[field.normalisation]`` table: :class:`~bmo3d.fields.image.SeaNormalisation` keys
    (defaults the ship search's, :data:`~bmo3d.mission.ships_detect.SHIP_NORMALISATION`, a 60 m basin)."""

    background_m: float = num(_NORM.background_m, gt=0)
    smooth_px: float = num(_NORM.smooth_px, ge=0, le=100)
    plateau_sigmas: float = num(_NORM.plateau_sigmas, gt=0)
    power: float = num(_NORM.power, gt=0, le=100)
    basin_m: float = num(_NORM.basin_m, ge=0)
    basin_level: float = num(_NORM.basin_level, ge=0, le=1)
    min_area: float = num(_NORM.min_area, ge=0)


@dataclass(frozen=True)
class ShipsCfg(FieldCfg):
    """``type = "ships"``: a sea image on the arena floor. Either a generated scene (``seed`` and a
    ``[field.scene]`` table, :class:`SceneCfg`) or ``image``, a file path (relative to the mission
    file) at ``resolution`` m/pixel with optional ground truth ``truth``. ``[field.normalisation]``:
    :class:`NormalisationCfg`. Detection: ``outline``, ``min_agents``, ``iou_threshold``; the CFAR
    baseline runs on the same raw image."""

    type: Literal["ships"]
    seed: int | None = None
    scene: SceneCfg | None = None
    image: str | None = None
    resolution: float | None = num(None, gt=0)
    truth: list[ShipBoxCfg] | None = None
    normalisation: NormalisationCfg = field(default_factory=NormalisationCfg)
    outline: Literal["agents", "plateau"] = "agents"
    min_agents: int = num(3, ge=1)
    iou_threshold: float = num(0.3, gt=0, le=1)

    def __post_init__(self):
        check(self.image is None or self.scene is None, "scene", "no scene table with an image file", self.scene)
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


#: Bytes per pixel the generator and the normaliser hold at once (coordinates, masks, filters).
SCENE_PIXEL_BYTES = 200
#: Seconds per pixel to set a scene up and score it (the CFAR baseline too), measured at 1024 x 1024
#: on two cores when the scene was generated and normalised twice (on load and by the run; now once).
SCENE_PIXEL_S = 5e-6


def _check_scene_size(scfg: SeaSceneCfg, where: str) -> None:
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


def build(cfg: ShipsCfg, mission, where: str):
    _need_box(mission, where, "ships")
    lo, hi = _frame(mission)
    norm = SeaNormalisation(**dataclasses.asdict(cfg.normalisation))
    size = float(max(hi - lo))
    for key in ("background_m", "basin_m"):
        if getattr(norm, key) > size:
            raise BmoInputError(
                f"{where}.normalisation.{key}: expected at most the arena's {size:g} m, got {getattr(norm, key):g}"
            )
    if cfg.image is None:
        scfg = (cfg.scene or SceneCfg()).scene_config()
        _check_scene_size(scfg, f"{where}.scene")
        scene: SeaScene = make_sea_scene(scfg, mission.seed if cfg.seed is None else cfg.seed)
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
        assert cfg.resolution is not None  # ShipsCfg requires it with an image
        raw, res = load_grayscale(path), cfg.resolution
        truth = (
            None
            if cfg.truth is None
            else [RotatedBox(b.center[0], b.center[1], b.length, b.width, np.radians(b.heading_deg)) for b in cfg.truth]
        )
    f = ShipMissionField(raw, res, lo, cfg, norm, truth)
    top = lo + np.array(raw.shape[1::-1], float) * res  # the image's far corner, as ImageField's bounds
    if np.any(top > hi + 1e-6):
        raise BmoInputError(
            f"arena.size: expected at least the image's {(top - lo).tolist()} m, got {mission.arena.size}"
        )
    return f
