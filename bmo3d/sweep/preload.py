"""What the local engine's fork server loads once, so that each run's fresh process starts warm.

Importing this module imports the mission runner and the optimizer and loads the serial compiled
kernels of every kind from numba's disk cache (:func:`bmo3d.sim.build.warm_up`). Each worker is then
forked from that server: a process no run has touched, without a second's imports and kernel loads
per run. Nothing here starts a thread (a fork would not copy it): the threaded BMO kernels, used from
1 000 Bflies on, still load in the worker that needs them.
"""

from __future__ import annotations

import bmo3d.algorithm.optimize  # noqa: F401
import bmo3d.mission.run  # noqa: F401
from bmo3d.sim.build import warm_up
from bmo3d.sim.kinds import PHYSICAL

for _kind in PHYSICAL:
    warm_up(_kind)
