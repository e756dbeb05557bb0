"""A grayscale image laid on the sea plane as a field, with the paper's ship-sharpening normalisation.

The image's pixel (row r, column c) covers the ground square whose centre is
``origin + ((c + 0.5) res, (H - r - 0.5) res)``: row 0 is the northern (top) edge, x is east, y is
north, ``res`` is the ground resolution in metres per pixel. Values between pixel centres are
bilinear; outside the image the field is 0.

The paper (section 4.1) normalises the grayscale image "to sharpen the peak of the ship and ground
the other noise". :func:`normalise_sea_image` does it in four steps, each for a stated reason:

1. A light Gaussian smoothing (``smooth_px``) averages pixel noise and single-pixel glints down.
2. A white top-hat (image minus its grey opening with a square of side ``background_m``) removes
   everything wider than that square: the sea level, its gradients and clouds, which are smooth and
   much wider than a ship. What remains is narrow bright structure: ships (and wave crests).
3. The residual is divided by ``plateau_sigmas`` robust noise deviations (1.4826 x median absolute
   deviation of the residual) and clipped to [0, 1]: a ship, many deviations above the sea, becomes
   a flat plateau at 1, so Bflies that reach it stop at its edge (no neighbour on the ship is
   brighter) and their positions outline it, as in the paper's figure of Bflies on ship edges.
4. Raised to ``power``: the sea noise, a few deviations high, is pushed toward 0 (flattened).
5. Optionally (``basin_m`` > 0) a capture basin: off the plateaus, the value is at least
   ``basin_level exp(-d / basin_m)``, d the distance to the nearest plateau pixel (value >= 0.5)
   of a bright region of at least ``min_area`` m^2. A ship only a few pixels wide is otherwise
   felt by a Bfly only within a pixel or two of it; the basin lets every Bfly within tens of
   metres climb to it, while the plateau stays flat and the outline is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._components import components
from bmo3d.fields.base import Field


def load_grayscale(image) -> np.ndarray:
    """A path (PNG, JPEG, anything Pillow reads) or an array, as an (H, W) float64 image in [0, 1].

    Colour arrays (H, W, 3|4) use the ITU-R 601 luma weights; integer arrays are divided by their
    dtype's maximum (255 for uint8).
    """
    if isinstance(image, (str, Path)):
        from PIL import Image

        try:
            with Image.open(image) as im:
                return np.asarray(im.convert("L"), dtype=float) / 255.0
        except OSError as e:
            raise BmoInputError(f"image: cannot read {image}: {e}") from None
    a = np.asarray(image)
    if np.issubdtype(a.dtype, np.integer):
        a = a / float(np.iinfo(a.dtype).max)
    a = np.asarray(a, dtype=float)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[..., :3] @ np.array([0.299, 0.587, 0.114])
    if a.ndim != 2 or min(a.shape) < 2 or not np.all(np.isfinite(a)):
        raise BmoInputError(f"image: expected a finite (H, W) or (H, W, 3) image, got shape {np.shape(image)}")
    return a


@dataclass(frozen=True)
class SeaNormalisation:
    """Parameters of :func:`normalise_sea_image` (see the module docstring for what each does)."""

    background_m: float = 50.0  # wider than any ship's beam, narrower than clouds
    smooth_px: float = 1.0
    plateau_sigmas: float = 10.0
    power: float = 2.0
    basin_m: float = 0.0  # 0: no basin
    basin_level: float = 0.5
    min_area: float = 80.0  # m^2: smaller bright regions (glints, wave crests) get no basin


def normalise_sea_image(image: np.ndarray, resolution: float, cfg: SeaNormalisation | None = None) -> np.ndarray:
    """Ships as flat plateaus at 1 on a sea flattened toward 0: (H, W) in [0, 1]."""
    cfg = cfg or SeaNormalisation()
    for key in ("background_m", "plateau_sigmas", "power"):
        if not getattr(cfg, key) > 0:
            raise BmoInputError(f"image.{key}: expected a number > 0, got {getattr(cfg, key)!r}")
    img = np.asarray(image, dtype=float)
    if cfg.smooth_px > 0:
        img = ndimage.gaussian_filter(img, cfg.smooth_px, mode="nearest")
    side = max(3, int(round(cfg.background_m / resolution)) | 1)
    residual = np.asarray(ndimage.white_tophat(img, size=(side, side), mode="nearest"))  # typed as maybe None
    mad = np.median(np.abs(residual - np.median(residual)))
    scale = cfg.plateau_sigmas * max(1.4826 * mad, 1e-6)
    out = np.clip(residual / scale, 0.0, 1.0) ** cfg.power
    if cfg.basin_m > 0:
        labels, n = components(out >= 0.5)
        area = np.bincount(labels.ravel(), minlength=n + 1) * resolution**2
        big = (area >= cfg.min_area)[labels] & (labels > 0)
        if big.any():
            d = np.asarray(ndimage.distance_transform_edt(~big)) * resolution  # typed as maybe a tuple
            out = np.maximum(out, cfg.basin_level * np.exp(-d / cfg.basin_m) * (~big))
    return out


class ImageField(Field):
    """A grayscale image on the ground at ``resolution`` m/pixel, lower-left corner at ``origin``.

    ``normalisation``: a :class:`SeaNormalisation` to apply (the paper's ship sharpening), or
    ``None`` to sample the raw grayscale. ``self.raw`` keeps the grayscale, ``self.image`` what is
    sampled. No peaks are known from an image alone: ``peaks`` returns ``None``.
    """

    dim = 2
    name = "image"

    def __init__(
        self,
        image,
        resolution: float = 1.0,
        origin=(0.0, 0.0),
        normalisation: SeaNormalisation | None = SeaNormalisation(),
    ):
        try:
            res = float(resolution)
        except (TypeError, ValueError):
            res = float("nan")
        if not np.isfinite(res) or res <= 0:
            raise BmoInputError(f"image.resolution: expected metres per pixel > 0, got {resolution!r}")
        self.resolution = res
        self.origin = np.asarray(origin, dtype=float).reshape(2)
        self.raw = load_grayscale(image)
        self.image = self.raw if normalisation is None else normalise_sea_image(self.raw, res, normalisation)
        h, w = self.raw.shape
        self.bounds = (self.origin.copy(), self.origin + res * np.array([w, h], dtype=float))

    def to_pixels(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, column) of ground points (N, 2)."""
        p = np.asarray(points, float)
        h = self.raw.shape[0]
        col = (p[:, 0] - self.origin[0]) / self.resolution - 0.5
        row = h - 0.5 - (p[:, 1] - self.origin[1]) / self.resolution
        return row, col

    def to_ground(self, rows, cols) -> np.ndarray:
        """Ground positions (N, 2) of pixel centres (rows, cols)."""
        rows, cols = np.asarray(rows, float), np.asarray(cols, float)
        h = self.raw.shape[0]
        return self.origin + self.resolution * np.stack([cols + 0.5, h - rows - 0.5], axis=-1)

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        row, col = self.to_pixels(self._points(points))
        return ndimage.map_coordinates(self.image, [row, col], order=1, mode="constant", cval=0.0)
