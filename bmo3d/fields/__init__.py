"""Signal fields: ``value(points (N, D), t) -> (N,)``; see :class:`bmo3d.fields.base.Field`.

Benchmarks (3-peaks, Rastrigin, Schwefel), point sources (Gaussians, lamps), moving fields, and the
paper's applications: a spreading forest fire, the seismic sphere, ships in sea images and
drifting patches on water. A field is a function of points and time; swarms run on fields
(:mod:`bmo3d.algorithm`), never inside them (ship detection is :mod:`bmo3d.mission.ships_detect`).
"""

from bmo3d.fields.base import Field
from bmo3d.fields.benchmarks import Rastrigin, Schwefel, ThreePeaks
from bmo3d.fields.drift import DriftingPatches
from bmo3d.fields.fire import AlexandridisModel, Landscape, Wildfire
from bmo3d.fields.fire_heat import FireHeatField, Plume
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.moving import MovingField, shifting_three_peaks
from bmo3d.fields.seismic import EARTH_RADIUS_KM, NorthPoleField, SeismicField, load_earthquakes
from bmo3d.fields.ships import RotatedBox, SeaScene, SeaSceneCfg, make_sea_scene
from bmo3d.fields.sources import GaussianSources, Lamps

__all__ = [
    "Field",
    "ThreePeaks",
    "Rastrigin",
    "Schwefel",
    "GaussianSources",
    "Lamps",
    "MovingField",
    "shifting_three_peaks",
    "Wildfire",
    "Landscape",
    "AlexandridisModel",
    "FireHeatField",
    "Plume",
    "NorthPoleField",
    "SeismicField",
    "load_earthquakes",
    "EARTH_RADIUS_KM",
    "ImageField",
    "SeaNormalisation",
    "SeaSceneCfg",
    "make_sea_scene",
    "SeaScene",
    "RotatedBox",
    "DriftingPatches",
]
