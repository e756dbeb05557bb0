"""The browser viewer: the simulation drawn with viser, live or recorded.

Public names (the rest is private to the modules):

- :func:`serve_live` / :class:`LiveViewer`: a viser server with the simulation in its own thread.
- :func:`record_run`: a run saved as a ``.viser`` recording and/or a self-contained ``.html``.
- :func:`prepare_web`, :func:`add_run`: the static page of recorded runs in ``web/``.
- :func:`bench_viewer`, :func:`format_bench`: what drawing costs, per frame and for the simulation.
- :class:`SimulationView`: all the viewer reads of a simulation (:mod:`bmo3d.viewer.protocol`).
"""

from bmo3d.viewer.live import LiveViewer, serve_live
from bmo3d.viewer.protocol import SimulationView
from bmo3d.viewer.record import record_run
from bmo3d.viewer.web import add_run, prepare_web

__all__ = ["LiveViewer", "serve_live", "record_run", "prepare_web", "add_run", "SimulationView"]
