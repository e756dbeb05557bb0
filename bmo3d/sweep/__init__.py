"""Parameter sweeps: many independent runs of a mission (or of the optimizer) over a grid and seeds,
on a local process pool or on Ray, into one table; and the HTML report of a sweep.

    from bmo3d.sweep import SweepSpec, run_sweep, make_report
    spec = SweepSpec("bflybot_one_lamp", {"bmo.step_size": ["0.05", "0.1", "0.2"]}, seeds=5)
    result = run_sweep(spec, "sweeps/step", workers=2)
    make_report(result.out)
"""

from bmo3d.sweep.core import SweepResult, run_sweep
from bmo3d.sweep.grid import OPTIMIZE_KEYS, RunSpec, SweepSpec, parse_grid
from bmo3d.sweep.report import aggregate, load_rows, make_report

__all__ = [
    "OPTIMIZE_KEYS",
    "RunSpec",
    "SweepResult",
    "SweepSpec",
    "aggregate",
    "load_rows",
    "make_report",
    "parse_grid",
    "run_sweep",
]
