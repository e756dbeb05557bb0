"""``bmo3d bench TARGET``: speed measurements, as a table or (``--json``) one object."""

from __future__ import annotations

import argparse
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
    "scale": ("bmo3d.bench.scale", "bench_scale", "format_table"),
    "env": ("bmo3d.bench.env", "bench_env", "format_table"),
}

#: ``bench coverage --suite``: suite -> (module, bench function, table formatter, its keyword for ``--runs``)
SUITES = {
    "own": ("bmo3d.bench.coverage", "bench_coverage", "format_table", "seeds"),
    "cec2013": ("bmo3d.bench.cec2013", "bench_cec2013", "format_table", "runs"),
}

#: the options only some targets take: option -> its target
TARGET_OPTIONS = {"suite": "coverage", "runs": "coverage", "sizes": "scale", "kinds": "scale", "quick": "scale"}


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure speed: algorithm, physics, mission, viewer, mavlink, sweep, scale (swarm size), env (the RL "
        "environments); coverage of multimodal functions; crazyflow: bmo3d's Crazyflie beside crazyflow's",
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
    p.add_argument("--sizes", type=_sizes, default=None, help="scale: swarm sizes, comma-separated (e.g. 100,1000)")
    p.add_argument("--kinds", type=_names, default=None, help="scale: kinds, comma-separated (default: all four)")
    p.add_argument("--quick", action="store_true", help="scale: two small sizes (the output's shape, for CI)")
    p.set_defaults(func=run)


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected swarm sizes like 100,1000, got {text!r}") from None
    if not sizes or min(sizes) < 2:
        raise argparse.ArgumentTypeError(f"expected swarm sizes of at least 2 robots, got {text!r}")
    return sizes


def _names(text: str) -> tuple[str, ...]:
    from bmo3d.bench.scale import KINDS

    names = tuple(x.strip() for x in text.split(","))
    bad = [x for x in names if x not in KINDS]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown kind {bad[0]!r}; expected some of {', '.join(KINDS)}")
    return names


def run(args) -> int:
    for option, target in TARGET_OPTIONS.items():
        if getattr(args, option, None) not in (None, False) and args.target != target:
            raise BmoInputError(f"--{option}: only bench {target} takes it")
    suite, runs = getattr(args, "suite", None), getattr(args, "runs", None)
    if runs is not None and runs < 1:
        raise BmoInputError(f"--runs: expected an integer >= 1, got {runs}")
    if args.target == "coverage":
        module_name, fn, fmt, runs_key = SUITES[suite or "own"]
        kwargs = {} if runs is None else {runs_key: runs}
    else:
        (module_name, fn, fmt), kwargs = TARGETS[args.target], {}
    module = importlib.import_module(module_name)
    if args.target == "scale":
        result = module.bench_scale(args.kinds, module.QUICK_SIZES if args.quick else args.sizes)
    else:
        result = getattr(module, fn)(**kwargs)
    print(json.dumps(result) if args.json else getattr(module, fmt)(result))
    return 0
