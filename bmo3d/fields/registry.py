"""Named fields for ``bmo3d optimize``: a small registry with defaults that suit each field.

``get_field(name, dim)`` builds one; an unknown name is a :class:`BmoInputError` that lists the
known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.fields.base import Field


@dataclass(frozen=True)
class FieldEntry:
    """How to build a field and the defaults that go with it.

    ``dims`` is the set of dimensions it supports (``None``: any D >= 1); ``step_size`` and
    ``capture_radius`` are in the field's units (the paper's 0.005 on the 6-wide 3-peaks domain,
    scaled with the domain).
    """

    make: Callable[[int], Field]
    description: str
    dims: tuple[int, ...] | None
    step_size: float
    capture_radius: float
    space: str = "box"


def _gaussian(dim: int) -> Field:
    from bmo3d.fields.sources import GaussianSources

    # Three bumps of different heights inside [-3, 3]^D, well apart, on fixed places for any D.
    centers = np.zeros((3, dim))
    centers[0, 0], centers[1, 0], centers[2, 0] = -1.5, 1.5, 0.0
    if dim > 1:
        centers[:, 1] = [-1.0, -1.0, 1.5]
    bounds = (np.full(dim, -3.0), np.full(dim, 3.0))
    return GaussianSources(centers, amplitudes=[1.0, 0.8, 0.6], widths=0.5, bounds=bounds)


def _three_peaks(dim):
    from bmo3d.fields.benchmarks import ThreePeaks

    return ThreePeaks()


def _moving_three_peaks(dim):
    from bmo3d.fields.moving import shifting_three_peaks

    return shifting_three_peaks()


def _rastrigin(dim):
    from bmo3d.fields.benchmarks import Rastrigin

    return Rastrigin()


def _schwefel(dim):
    from bmo3d.fields.benchmarks import Schwefel

    return Schwefel()


def _sphere(dim):
    from bmo3d.fields.seismic import NorthPoleField

    return NorthPoleField(radius=1.0)


FIELDS: dict[str, FieldEntry] = {
    "three-peaks": FieldEntry(_three_peaks, "MATLAB peaks on [-3, 3]^2: 3 maxima", (2,), 0.005, 0.1),
    "moving-three-peaks": FieldEntry(_moving_three_peaks, "the paper's 3-peaks shifting along +x", (2,), 0.005, 0.15),
    "rastrigin": FieldEntry(_rastrigin, "Rastrigin on [-5, 5]^2: 100 maxima", (2,), 0.005, 0.1),
    "schwefel": FieldEntry(_schwefel, "Schwefel on [-50, 500] x [50, 500]: 15 maxima", (2,), 0.4, 8.0),
    "sphere": FieldEntry(
        _sphere, "unit sphere surface, fitness = height: peak at the north pole", (3,), 0.005, 0.1, "sphere"
    ),
    "gaussian": FieldEntry(_gaussian, "three Gaussian sources in [-3, 3]^D, any D", None, 0.02, 0.1),
}


def get_entry(name: str) -> FieldEntry:
    if name not in FIELDS:
        raise BmoInputError(f"FIELD: unknown field {name!r}; known: {', '.join(FIELDS)}")
    return FIELDS[name]


def get_field(name: str, dim: int | None = None) -> Field:
    """The field ``name`` in ``dim`` dimensions (default: its natural one)."""
    entry = get_entry(name)
    natural = entry.dims[0] if entry.dims else 3
    dim = natural if dim is None else dim
    if entry.dims is not None and dim not in entry.dims:
        raise BmoInputError(f"--dim: field {name!r} is {entry.dims[0]}-D, got --dim {dim}")
    if dim < 1:
        raise BmoInputError(f"--dim: expected an integer >= 1, got {dim}")
    return entry.make(dim)
