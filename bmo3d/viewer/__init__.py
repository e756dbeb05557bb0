"""The browser viewer: the simulation drawn with viser, live or recorded.

Public names (the rest is private to the modules):

- :func:`serve_live` / :class:`LiveViewer`: a viser server with the simulation in its own thread.
- :func:`record_run`: a run saved as a ``.viser`` recording and/or a self-contained ``.html``.
- :func:`prepare_web`, :func:`add_run`: the static page of recorded runs in ``web/``.
- :class:`SimulationView`: all the viewer reads of a simulation (:mod:`bmo3d.viewer.protocol`).
"""

from typing import TYPE_CHECKING

from bmo3d._lazy import lazy_exports

if TYPE_CHECKING:  # at run time each name is imported on first use (viser only when asked for)
    from bmo3d.viewer.live import LiveViewer, serve_live
    from bmo3d.viewer.protocol import SimulationView
    from bmo3d.viewer.record import record_run
    from bmo3d.viewer.web import add_run, prepare_web

_EXPORTS = {
    "LiveViewer": "bmo3d.viewer.live",
    "serve_live": "bmo3d.viewer.live",
    "SimulationView": "bmo3d.viewer.protocol",
    "record_run": "bmo3d.viewer.record",
    "add_run": "bmo3d.viewer.web",
    "prepare_web": "bmo3d.viewer.web",
}
__all__ = ["LiveViewer", "serve_live", "SimulationView", "record_run", "add_run", "prepare_web"]
__getattr__ = lazy_exports(__name__, _EXPORTS)
