"""The browser viewer: the simulation drawn with viser, live or recorded.

Public names (the rest is private to the modules):

- :func:`serve_live` / :class:`LiveViewer`: a viser server with the simulation in its own thread.
- :func:`record_run`: a run saved as a ``.viser`` recording and/or a self-contained ``.html``.
- :func:`prepare_web`, :func:`add_run`: the static page of recorded runs in ``web/``.
- :func:`bench_viewer`, :func:`format_bench`: what drawing costs, per frame and for the simulation.

The viewer sees a simulation only through: ``sim.world`` (``model``, ``data``, ``n``,
``positions()``, ``robot_body_ids``), ``sim.field``, ``sim.iteration``, ``sim.time``, ``sim.done``,
``sim.step_iteration()`` (a record with ``uv`` and ``lmates``), ``sim.reset(seed)``,
``sim.sources()``, ``sim.metrics()`` and ``sim.mission.bmo.step_size`` /
``sim.mission.vehicles.count``.
"""

from bmo3d.viewer.live import LiveViewer, serve_live
from bmo3d.viewer.record import record_run
from bmo3d.viewer.web import add_run, prepare_web

__all__ = ["LiveViewer", "serve_live", "record_run", "prepare_web", "add_run"]
