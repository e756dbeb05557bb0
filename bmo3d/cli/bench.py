"""``bmo3d bench TARGET``: speed measurements, as a table or (``--json``) one object."""

from __future__ import annotations

import importlib
import json

from bmo3d.core.errors import BmoInputError

#: target -> (module, bench function, table formatter)
TARGETS = {
    "algorithm": ("bmo3d.bench.algorithm", "bench_algorithm", "format_bench"),
    "physics": ("bmo3d.bench.physics", "bench_physics", "format_table"),
    "mission": ("bmo3d.bench.mission", "bench_mission", "format_table"),
    "viewer": ("bmo3d.bench.viewer", "bench_viewer", "format_table"),
    "mavlink": ("bmo3d.bench.mavlink", "bench_mavlink", "format_bench"),
    "sweep": ("bmo3d.bench.sweep", "bench_sweep", "format_table"),
    "coverage": ("bmo3d.bench.coverage", "bench_coverage", "format_table"),
    "crazyflow": ("bmo3d.bench.crazyflow", "side_by_side", "format_side_by_side"),
}

#: ``bench coverage --suite``: suite -> (module, bench function, table formatter, its keyword for ``--runs``)
SUITES = {
    "own": ("bmo3d.bench.coverage", "bench_coverage", "format_table", "seeds"),
    "cec2013": ("bmo3d.bench.cec2013", "bench_cec2013", "format_table", "runs"),
}


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure speed: algorithm, physics, mission, viewer, mavlink, sweep; coverage of multimodal functions; "
        "crazyflow: bmo3d's Crazyflie beside crazyflow's",
    )
    p.add_argument("target", choices=list(TARGETS), help="what to measure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--suite",
        choices=list(SUITES),
        default=None,
        help="coverage only: bmo3d's own seven functions (default) or the CEC'2013 niching suite F1-F20",
    )
    p.add_argument("--runs", type=int, default=None, help="coverage only: runs (seeds) per function (5; cec2013: 25)")
    p.set_defaults(func=run)


def run(args) -> int:
    suite, runs = getattr(args, "suite", None), getattr(args, "runs", None)
    if args.target != "coverage" and (suite is not None or runs is not None):
        raise BmoInputError(f"{'--suite' if suite is not None else '--runs'}: only bench coverage takes it")
    if runs is not None and runs < 1:
        raise BmoInputError(f"--runs: expected an integer >= 1, got {runs}")
    if args.target == "coverage":
        module_name, fn, fmt, runs_key = SUITES[suite or "own"]
        kwargs = {} if runs is None else {runs_key: runs}
    else:
        (module_name, fn, fmt), kwargs = TARGETS[args.target], {}
    module = importlib.import_module(module_name)
    result = getattr(module, fn)(**kwargs)
    print(json.dumps(result) if args.json else getattr(module, fmt)(result))
    return 0
