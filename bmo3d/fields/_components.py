"""8-connected components of a boolean grid, typed (``scipy.ndimage.label``'s return depends on ``output``)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

_EIGHT = np.ones((3, 3))


def components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """``(labels, count)`` of the 8-connected components of ``mask``: labels 1..count, 0 outside."""
    result = ndimage.label(mask, structure=_EIGHT)
    assert isinstance(result, tuple)  # label() returns (labels, count) when given no output array
    return result[0], int(result[1])
