"""Synthetic optical sea scenes with ships, for ship detection with ground truth.

A scene is a grayscale image (H, W) in [0, 1] at ``resolution`` m/pixel (row 0 at the top, see
:class:`bmo3d.fields.image.ImageField`) made of:

* sea: a dark level plus a few wind waves (sinusoids around one direction) and pixel noise;
* sun glint: sparse, bright, one-pixel speckles;
* ships: bright anti-aliased rectangles of given length, beam and heading with a brighter
  superstructure block aft, some of them moored close beside another ship;
* clouds: smooth noise (Gaussian-filtered white noise) thresholded to a cover fraction, blended
  over everything with an opacity (a thin cloud dims a ship's contrast, a thick one hides it).

The ground truth is the list of ships' rotated boxes (:class:`RotatedBox`, metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox


@dataclass(frozen=True)
class SeaSceneCfg:
    """What a generated scene contains. Lengths in metres."""

    size_px: tuple[int, int] = (256, 256)  # (H, W)
    resolution: float = 2.0  # m / pixel
    n_ships: int = 4
    ship_length: tuple[float, float] = (40.0, 110.0)  # uniform range
    beam_ratio: tuple[float, float] = (0.14, 0.2)  # beam / length
    min_gap: float = 60.0  # between well-separated ships (box to box, roughly)
    close_pairs: int = 0  # ships placed beside another one, 5-15 m apart
    margin: float = 30.0  # m between the image border and a random ship's bounding circle
    sea_level: float = 0.22
    wave_amplitude: float = 0.03
    noise: float = 0.01
    glint_density: float = 0.001  # fraction of pixels with a glint speckle
    cloud_cover: float = 0.15  # fraction of the scene under cloud
    cloud_opacity: float = 0.4
    cloud_scale: float = 120.0  # m, size of cloud structures
    ships: tuple[RotatedBox, ...] | None = field(default=None)  # explicit ships instead of random ones


@dataclass(frozen=True)
class SeaScene:
    """A generated scene: the image (H, W), its ground resolution and the ground-truth ship boxes."""

    image: np.ndarray
    resolution: float
    ships: list[RotatedBox]
    cloud: np.ndarray  # (H, W) cloud opacity in [0, 1]


def _check(cfg: SeaSceneCfg) -> None:
    h, w = cfg.size_px
    if int(h) != h or int(w) != w or h < 16 or w < 16:
        raise BmoInputError(f"ships.size_px: expected two integers >= 16, got {cfg.size_px!r}")
    if not cfg.margin >= 0 or 2 * (cfg.ship_length[1] / 2 + cfg.margin) >= min(h, w) * cfg.resolution:
        raise BmoInputError(f"ships.margin: expected >= 0 and room for the longest ship, got {cfg.margin!r}")
    for key in ("resolution", "cloud_scale"):
        if not getattr(cfg, key) > 0:
            raise BmoInputError(f"ships.{key}: expected a number > 0, got {getattr(cfg, key)!r}")
    for key in ("cloud_cover", "cloud_opacity", "glint_density"):
        if not 0 <= getattr(cfg, key) <= 1:
            raise BmoInputError(f"ships.{key}: expected a number in [0, 1], got {getattr(cfg, key)!r}")
    if cfg.n_ships < 0 or not 0 <= cfg.close_pairs <= cfg.n_ships // 2:
        raise BmoInputError(
            f"ships.close_pairs: expected 0..n_ships/2, got {cfg.close_pairs!r} for {cfg.n_ships} ships"
        )
    lo, hi = cfg.ship_length
    if not 0 < lo <= hi:
        raise BmoInputError(f"ships.ship_length: expected 0 < min <= max, got {cfg.ship_length!r}")


def _place_ships(cfg: SeaSceneCfg, rng: np.random.Generator) -> list[RotatedBox]:
    """Random ships ``margin`` inside the scene, ``min_gap`` apart, then the close partners."""
    h, w = cfg.size_px
    extent = np.array([w, h]) * cfg.resolution
    ships: list[RotatedBox] = []
    singles = cfg.n_ships - cfg.close_pairs
    for _ in range(200 * max(singles, 1)):
        if len(ships) == singles:
            break
        length = rng.uniform(*cfg.ship_length)
        beam = length * rng.uniform(*cfg.beam_ratio)
        c = rng.uniform(length / 2 + cfg.margin, extent - length / 2 - cfg.margin)
        # Room for a close partner beside every ship: separation counts 2.5 beams on each side.
        if all(np.hypot(*(c - [s.cx, s.cy])) > (length + s.length) / 2 + cfg.min_gap + 3 * beam for s in ships):
            ships.append(RotatedBox(c[0], c[1], length, beam, rng.uniform(0, np.pi)))
    if len(ships) < singles:
        raise BmoInputError(f"ships.n_ships: cannot place {singles} ships {cfg.min_gap} m apart in the scene")
    for s in ships[: cfg.close_pairs]:  # a partner alongside, parallel, a few metres off
        gap = rng.uniform(5.0, 15.0)
        beam = s.width * rng.uniform(0.8, 1.1)
        off = (s.width + beam) / 2 + gap
        n = np.array([-np.sin(s.heading), np.cos(s.heading)])
        c = np.array([s.cx, s.cy]) + off * n
        if np.any(c < s.length / 2) or np.any(c > extent - s.length / 2):
            c = np.array([s.cx, s.cy]) - off * n  # the other side, inside the scene
        ships.append(RotatedBox(c[0], c[1], s.length * rng.uniform(0.7, 1.0), beam, s.heading))
    return ships


def _box_mask(box: RotatedBox, xy: np.ndarray, res: float) -> tuple[np.ndarray, np.ndarray]:
    """Anti-aliased coverage (H, W) in [0, 1] of ``box`` over pixels whose centres are ``xy`` (H, W, 2),
    and each pixel's coordinate along the box's heading (H, W)."""
    d = xy - np.array([box.cx, box.cy])
    u = d[..., 0] * np.cos(box.heading) + d[..., 1] * np.sin(box.heading)
    v = -d[..., 0] * np.sin(box.heading) + d[..., 1] * np.cos(box.heading)
    mu = np.clip(0.5 + (box.length / 2 - np.abs(u)) / res, 0, 1)
    mv = np.clip(0.5 + (box.width / 2 - np.abs(v)) / res, 0, 1)
    return mu * mv, u


def make_sea_scene(cfg: SeaSceneCfg | None = None, seed: int = 0) -> SeaScene:
    """Generate a scene; the same config and seed give the same image, bit for bit."""
    cfg = cfg or SeaSceneCfg()
    _check(cfg)
    rng = np.random.default_rng(seed)
    h, w = cfg.size_px
    res = cfg.resolution
    rows, cols = np.mgrid[0:h, 0:w]
    xy = np.stack([(cols + 0.5) * res, (h - rows - 0.5) * res], axis=-1)  # (H, W, 2) ground
    # Sea with wind waves around one direction and pixel noise.
    img = np.full((h, w), cfg.sea_level)
    wind = rng.uniform(0, 2 * np.pi)
    for _ in range(6):
        ang = wind + rng.normal(0, 0.4)
        k = 2 * np.pi / rng.uniform(8.0, 30.0)
        phase = k * (xy[..., 0] * np.cos(ang) + xy[..., 1] * np.sin(ang)) + rng.uniform(0, 2 * np.pi)
        img += cfg.wave_amplitude / 3 * np.sin(phase)
    img += rng.normal(0, cfg.noise, (h, w))
    glint = rng.random((h, w)) < cfg.glint_density
    img += glint * rng.uniform(0.2, 0.5, (h, w))
    # Ships: a hull and a brighter superstructure block aft (the stern is at negative u).
    ships = list(cfg.ships) if cfg.ships is not None else _place_ships(cfg, rng)
    for s in ships:
        hull, u = _box_mask(s, xy, res)
        bright = rng.uniform(0.65, 0.85)
        block = hull * ((u < -s.length / 6) & (u > -s.length / 2.5))
        img = img * (1 - hull) + hull * bright + block * (0.95 - bright) * 0.8
    # Clouds: smooth noise over a cover fraction, blended over everything.
    cloud = np.zeros((h, w))
    if cfg.cloud_cover > 0 and cfg.cloud_opacity > 0:
        n = ndimage.gaussian_filter(rng.standard_normal((h, w)), cfg.cloud_scale / res / 2, mode="wrap")
        n /= n.std()
        thr = np.quantile(n, 1 - cfg.cloud_cover)
        cloud = np.clip((n - thr) / 1.0, 0, 1) * cfg.cloud_opacity
        img = img * (1 - cloud) + cloud * 0.9
    return SeaScene(np.clip(img, 0, 1), res, ships, cloud)
