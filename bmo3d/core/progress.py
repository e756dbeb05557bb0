"""A quiet text progress bar on stderr, shown only when stderr is a terminal and bmo3d's log is not
quieted (``bmo3d -q``)."""

from __future__ import annotations

import logging
import sys
import time


class Progress:
    """``with Progress(total, "label") as bar: bar.update(k)``; draws at most ten times a second."""

    def __init__(self, total: int, label: str = "", stream=None, enabled: bool | None = None):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        if enabled is None:
            enabled = self.stream.isatty() and logging.getLogger("bmo3d").isEnabledFor(logging.WARNING)
        self.enabled = enabled
        self._last = 0.0
        self._start = time.perf_counter()

    def update(self, done: int, note: str = "") -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and done < self.total:
            return
        self._last = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        self.stream.write(f"\r{self.label} [{bar}] {done}/{self.total} {now - self._start:5.1f}s {note}")
        self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
