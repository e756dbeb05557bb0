"""Fields on a sphere for satellite constellations: the paper's north-pole case and seismic hotspots.

Points are (N, 3) Cartesian positions; a field looks only at their direction from the centre, so
agents may sit on the sphere of any radius (the earth's surface, an orbit). Latitude and longitude
are in degrees (north and east positive); x points to (0N, 0E), z to the north pole. Great-circle
angles and distances are :func:`bmo3d.core.spaces.central_angle` and :class:`bmo3d.core.spaces.Sphere`.

Hotspots are von Mises-Fisher kernels ``w exp(kappa (cos gamma - 1))`` of the great-circle angle
gamma to the epicentre, with ``kappa = 1 / width^2`` (width in radians: near the centre this is a
Gaussian of great-circle distance with standard deviation ``width``). Weights default to the
magnitudes, so hotspots have similar heights and a swarm can capture all of them.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import central_angle
from bmo3d.fields.base import Field

#: IUGG mean earth radius, km.
EARTH_RADIUS_KM = 6371.0088

DATA_DIR = Path(__file__).resolve().parent.parent / "data"


def latlon_to_xyz(lat, lon, radius: float = 1.0) -> np.ndarray:
    """Degrees (N,), (N,) -> Cartesian points (N, 3) on the sphere of ``radius``."""
    la, lo = np.radians(np.asarray(lat, float)), np.radians(np.asarray(lon, float))
    return radius * np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


def _radius(name: str, radius) -> float:
    try:
        r = float(radius)
    except (TypeError, ValueError):
        r = float("nan")
    if not np.isfinite(r) or r <= 0:
        raise BmoInputError(f"{name}: expected a number > 0, got {radius!r}")
    return r


class _SphereField(Field):
    dim = 3

    def __init__(self, radius: float):
        self.radius = _radius(f"{self.name}.radius", radius)
        self.bounds = (np.full(3, -self.radius), np.full(3, self.radius))

    def _unit(self, points) -> np.ndarray:
        p = self._points(points)
        n = np.linalg.norm(p, axis=1, keepdims=True)
        return p / np.where(n > 0, n, 1.0)


class NorthPoleField(_SphereField):
    """The paper's sphere case: fitness is the height ``z`` on the sphere (north pole peak, south valley).

    ``value`` is ``radius * z / |p|``, the height of the point's direction on the sphere, in [-R, R].
    """

    name = "north_pole"

    def __init__(self, radius: float = 1.0):
        super().__init__(radius)

    def value(self, points, t: float = 0.0) -> np.ndarray:
        return self.radius * self._unit(points)[:, 2]

    def peaks(self, t: float = 0.0) -> np.ndarray:
        return np.array([[0.0, 0.0, self.radius]])


class SeismicField(_SphereField):
    """Seismic hotspots at (lat, lon) degrees, each a von Mises-Fisher kernel of angular ``width_deg``.

    ``weights`` default to ``magnitudes``. ``peaks`` are the epicentres on the sphere of ``radius``.
    """

    name = "seismic"

    def __init__(self, lat, lon, magnitudes=None, radius: float = 1.0, width_deg: float = 15.0, weights=None):
        super().__init__(radius)
        lat, lon = np.atleast_1d(np.asarray(lat, float)), np.atleast_1d(np.asarray(lon, float))
        if lat.shape != lon.shape or lat.ndim != 1 or len(lat) == 0:
            raise BmoInputError(f"seismic.lat/lon: expected two equal-length lists, got {lat.shape} and {lon.shape}")
        if np.any(np.abs(lat) > 90) or not np.all(np.isfinite(lon)):
            raise BmoInputError(f"seismic.lat: expected degrees in [-90, 90], got {lat.tolist()}")
        mags = np.ones(len(lat)) if magnitudes is None else np.atleast_1d(np.asarray(magnitudes, float))
        w = mags if weights is None else np.atleast_1d(np.asarray(weights, float))
        if w.shape != lat.shape or np.any(w <= 0):
            raise BmoInputError(f"seismic.weights: expected {len(lat)} numbers > 0, got {w.tolist()}")
        self.width_deg = _radius("seismic.width_deg", width_deg)
        self.kappa = 1.0 / np.radians(self.width_deg) ** 2
        self.lat, self.lon, self.magnitudes, self.weights = lat, lon, mags, w
        self._centers = latlon_to_xyz(lat, lon)  # (K, 3) unit

    @classmethod
    def from_catalog(cls, catalog: Earthquakes, **kw) -> SeismicField:
        """Hotspots at the epicentres of an :class:`Earthquakes` table, weighted by magnitude."""
        return cls(catalog.latitude, catalog.longitude, catalog.magnitude, **kw)

    def value(self, points, t: float = 0.0) -> np.ndarray:
        cos = np.clip(self._unit(points) @ self._centers.T, -1.0, 1.0)  # (N, K)
        return np.exp(self.kappa * (cos - 1.0)) @ self.weights

    def peaks(self, t: float = 0.0) -> np.ndarray:
        return self.radius * self._centers


@dataclass(frozen=True)
class Earthquakes:
    """A table of epicentres: names, ISO dates, latitude and longitude (degrees), magnitude (Mw)."""

    name: tuple[str, ...]
    date: tuple[str, ...]
    latitude: np.ndarray
    longitude: np.ndarray
    magnitude: np.ndarray

    def select(self, names) -> Earthquakes:
        """The rows whose name starts with one of ``names`` (case-insensitive), in table order."""
        keys = [n.lower() for n in names]
        rows = [i for i, n in enumerate(self.name) if any(n.lower().startswith(k) for k in keys)]
        if not rows:
            raise BmoInputError(f"earthquakes: no event matches {list(names)}; known: {list(self.name)}")
        return Earthquakes(
            tuple(self.name[i] for i in rows),
            tuple(self.date[i] for i in rows),
            self.latitude[rows],
            self.longitude[rows],
            self.magnitude[rows],
        )


def load_earthquakes(path: str | Path | None = None) -> Earthquakes:
    """Read an earthquake CSV (columns name, date, latitude, longitude, magnitude; ``#`` comments).

    Default: ``bmo3d/data/earthquakes.csv``, large historical events from the USGS ComCat catalogue.
    """
    path = Path(path) if path is not None else DATA_DIR / "earthquakes.csv"
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        raise BmoInputError(f"earthquakes: cannot read {path}: {e.strerror}") from None
    rows = list(csv.DictReader(lines))
    try:
        return Earthquakes(
            tuple(r["name"] for r in rows),
            tuple(r["date"] for r in rows),
            np.array([float(r["latitude"]) for r in rows]),
            np.array([float(r["longitude"]) for r in rows]),
            np.array([float(r["magnitude"]) for r in rows]),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise BmoInputError(
            f"earthquakes: {path}: expected columns name,date,latitude,longitude,magnitude ({e})"
        ) from None


def capture_errors_km(positions, hotspots, radius_km: float = EARTH_RADIUS_KM) -> np.ndarray:
    """(P,) great-circle distance in km from each hotspot (P, 3) to the nearest agent (N, 3).

    Only directions matter: agents and hotspots may be given on spheres of any radius.
    """
    if len(positions) == 0:
        return np.full(len(hotspots), np.inf)
    angles = central_angle(np.asarray(hotspots, float)[:, None, :], np.asarray(positions, float)[None, :, :])
    return radius_km * angles.min(axis=1)
