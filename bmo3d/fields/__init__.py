"""Signal fields: ``value(points (N, D), t) -> (N,)``; see :class:`bmo3d.fields.base.Field`."""

from bmo3d.fields.base import Field

__all__ = ["Field"]
