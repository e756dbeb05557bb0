"""The one place that imports pymavlink: MAVLink 2 (``MAVLINK20=1``) must be set before it loads.

Every other module in :mod:`bmo3d.mavlink` takes ``mavlink`` (the generated ardupilotmega dialect,
a superset of common) from here, so signing and MAVLink 2 framing work whatever imported first.
"""

from __future__ import annotations

import os
import sys

if "pymavlink.mavutil" not in sys.modules:
    os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

__all__ = ["mavlink"]
