"""``.tlog`` files: for each MAVLink frame, 8-byte big-endian microseconds since the epoch, then the frame.

pymavlink's ``setup_logfile`` writes nothing on UDP links, so links write their own; the files
replay with ``mavutil.mavlink_connection(path)``, MAVProxy and Mission Planner.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends frames, both directions, to one ``.tlog``; line-buffered enough to survive a crash."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab", buffering=64 * 1024)
        self.frames = 0

    def write(self, frame: bytes | bytearray, t: float | None = None) -> None:
        usec = int((time.time() if t is None else t) * 1e6)
        self._f.write(_STAMP.pack(usec) + bytes(frame))
        self.frames += 1

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()
