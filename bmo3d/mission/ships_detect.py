"""Ship detection: Bflies that co-locate on a ship outline it; a CFAR baseline; scoring against truth.

BMO detection (paper, section 4.1): after the swarm settles on the normalised image, Bflies whose
fitness is on a ship plateau are grouped by the connected plateau they sit on; each group's convex hull is the ship's
boundary and its minimum-area rectangle the detected rotated box.

Baseline: cell-averaging CFAR (constant false-alarm rate) on the raw grayscale, the classical
detector for ships on a sea background: a pixel is a detection when it exceeds the mean of a
background ring (a square window minus a guard square) by ``k`` ring standard deviations; the
detections are grouped into 8-connected components (scipy.ndimage.label), components smaller than
``min_area`` m^2 are dropped, and each component's pixels give a minimum-area rectangle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bmo3d.algorithm.planner import BMOCfg
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box
from bmo3d.fields._polygons import RotatedBox, match_boxes, min_area_rect
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.ships import SeaScene

#: The normalisation for ship search: the paper's sharpening plus a 60 m capture basin.
SHIP_NORMALISATION = SeaNormalisation(basin_m=60.0)


@dataclass(frozen=True)
class ShipSwarmCfg:
    """A point-swarm BMO run over an image: defaults suit ~2 m/pixel scenes of a few hundred metres.
    ``bmo`` is the planner's configuration (a step of 1 m per iteration; ``comm_range`` in m)."""

    count: int = 300
    iterations: int = 300
    bmo: BMOCfg = BMOCfg(step_size=1.0)


def run_swarm(field: ImageField, cfg: ShipSwarmCfg | None = None, seed: int = 0) -> np.ndarray:
    """Final Bfly positions (N, 2) after a BMO run (the one planner) from uniform random positions."""
    from bmo3d.algorithm.swarm import Swarm  # bmo3d.algorithm.swarm imports the fields package

    cfg = cfg or ShipSwarmCfg()
    if int(cfg.count) != cfg.count or cfg.count < 2:
        raise BmoInputError(f"ships.count: expected an integer >= 2, got {cfg.count!r}")
    assert field.bounds is not None  # an ImageField always has its image's extent
    lo, hi = field.bounds
    return Swarm(field, int(cfg.count), cfg.bmo, space=Box(lo, hi), seed=seed).run(cfg.iterations).positions


def _components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """(labels, count) of the 8-connected components of ``mask``."""
    result = ndimage.label(mask, structure=np.ones((3, 3)))
    assert isinstance(result, tuple)  # label() returns (labels, count) when given no output array
    return result[0], int(result[1])


def _plateaus(field: ImageField, min_fitness: float, min_area: float) -> np.ndarray:
    """Labels (H, W) of the connected plateaus (pixels >= ``min_fitness``) of at least ``min_area``
    m^2, each grown by one pixel so that Bflies on its edge count; 0 elsewhere."""
    labels, n = _components(field.image >= min_fitness)
    area = np.bincount(labels.ravel(), minlength=n + 1) * field.resolution**2
    labels[~(area >= min_area)[labels] | (labels == 0)] = 0
    return ndimage.grey_dilation(labels, size=(3, 3))


def ship_groups(
    field: ImageField, positions: np.ndarray, min_agents: int = 3, min_fitness: float = 0.5, min_area: float = 80.0
) -> list[tuple[int, np.ndarray]]:
    """The Bflies co-located on each ship: ``[(plateau label, Bfly indices), ...]``, largest first.

    Bflies whose fitness is >= ``min_fitness`` are grouped by the plateau they sit on (see
    :func:`_plateaus`); groups of at least ``min_agents`` are kept.
    """
    positions = np.asarray(positions, float)
    labels = _plateaus(field, min_fitness, min_area)
    row, col = field.to_pixels(positions)
    r = np.clip(np.round(row).astype(int), 0, labels.shape[0] - 1)
    c = np.clip(np.round(col).astype(int), 0, labels.shape[1] - 1)
    lab = np.where(field.value(positions) >= min_fitness, labels[r, c], 0)
    groups = [(int(k), np.flatnonzero(lab == k)) for k in np.unique(lab[lab > 0])]
    return sorted([g for g in groups if len(g[1]) >= min_agents], key=lambda g: (-len(g[1]), g[1][0]))


def detect_ships_bmo(
    field: ImageField,
    positions: np.ndarray,
    outline: str = "agents",
    min_agents: int = 3,
    min_fitness: float = 0.5,
    min_area: float = 80.0,
) -> list[RotatedBox]:
    """Rotated boxes (minimum-area rectangles) of the ships the Bflies found.

    ``outline="agents"``: the box around the Bflies of each group (the paper: their positions on
    the ship's edge draw its boundary). ``"plateau"``: the Bflies only say which ship; the box is
    around the pixels of the plateau they sit on (the whole ship, even where no Bfly reached).
    """
    if outline not in ("agents", "plateau"):
        raise BmoInputError(f"ships.outline: expected 'agents' or 'plateau', got {outline!r}")
    pad = field.resolution / 2  # Bflies stop on the plateau's edge; pixel centres are half a pixel in
    groups = ship_groups(field, positions, min_agents, min_fitness, min_area)
    if outline == "agents":
        positions = np.asarray(positions, float)
        return [min_area_rect(positions[g], pad) for _, g in groups]
    labels, _ = _components(field.image >= min_fitness)
    grown = _plateaus(field, min_fitness, min_area)
    boxes = []
    for k, _ in groups:
        rows, cols = np.nonzero((grown == k) & (labels > 0))
        boxes.append(min_area_rect(field.to_ground(rows, cols), pad))
    return boxes


def detect_ships_cfar(
    image: np.ndarray,
    resolution: float,
    k: float = 5.0,
    window_m: float = 240.0,
    guard_m: float = 130.0,
    min_area: float = 50.0,
) -> list[RotatedBox]:
    """CA-CFAR + connected components on a raw grayscale image (H, W) at ``resolution`` m/pixel."""
    if not guard_m < window_m:
        raise BmoInputError(f"ships.guard_m: expected less than window_m = {window_m}, got {guard_m!r}")
    img = np.asarray(image, float)
    h = img.shape[0]
    win = max(3, int(round(window_m / resolution)) | 1)
    guard = max(1, int(round(guard_m / resolution)) | 1)
    s_w, s_g = ndimage.uniform_filter(img, win, mode="reflect"), ndimage.uniform_filter(img, guard, mode="reflect")
    q_w, q_g = (
        ndimage.uniform_filter(img**2, win, mode="reflect"),
        ndimage.uniform_filter(img**2, guard, mode="reflect"),
    )
    n_ring = win**2 - guard**2
    mean = (s_w * win**2 - s_g * guard**2) / n_ring
    var = np.maximum((q_w * win**2 - q_g * guard**2) / n_ring - mean**2, 1e-12)
    hits = img > mean + k * np.sqrt(var)
    labels, n = _components(hits)
    boxes = []
    for idx, sl in enumerate(ndimage.find_objects(labels), start=1):  # per component, not per pixel
        rr, cc = np.nonzero(labels[sl] == idx)
        if len(rr) * resolution**2 < min_area:
            continue
        rows, cols = rr + sl[0].start, cc + sl[1].start
        xy = resolution * np.column_stack([cols + 0.5, h - rows - 0.5])
        boxes.append(min_area_rect(xy, resolution / 2))
    return boxes


def score_detections(pred: list[RotatedBox], truth: list[RotatedBox], iou_threshold: float = 0.3) -> dict:
    """``{"precision", "recall", "mean_iou"}`` with one-to-one matches at IoU >= ``iou_threshold``."""
    m = match_boxes(pred, truth, iou_threshold)
    return {key: m[key] for key in ("precision", "recall", "mean_iou")}


def evaluate_ship_detection(
    scene: SeaScene,
    *,
    swarm: ShipSwarmCfg | None = None,
    seed: int = 0,
    positions: np.ndarray | None = None,
    iou_threshold: float = 0.3,
    outline: str = "agents",
    normalisation: SeaNormalisation = SHIP_NORMALISATION,
) -> dict:
    """BMO detection and the CFAR baseline on one scene, scored against its ground truth.

    Runs a BMO point swarm (``swarm``, ``seed``) on the normalised image, unless the final
    ``positions`` (N, 2) of a swarm run elsewhere are given. Returns ``{"precision", "recall",
    "mean_iou", "detections": [RotatedBox], "positions", "baseline": {"precision", "recall",
    "mean_iou", "detections"}}``; matches are one-to-one at IoU >= ``iou_threshold``.
    """
    field = ImageField(scene.image, scene.resolution, normalisation=normalisation)
    if positions is None:
        positions = run_swarm(field, swarm, seed)
    bmo = detect_ships_bmo(field, positions, outline)
    base = detect_ships_cfar(scene.image, scene.resolution)
    out = score_detections(bmo, scene.ships, iou_threshold) | {"detections": bmo, "positions": positions}
    out["baseline"] = score_detections(base, scene.ships, iou_threshold) | {"detections": base}
    return out
