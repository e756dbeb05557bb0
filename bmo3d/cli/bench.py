"""``bmo3d bench TARGET``: speed measurements, as a table or (``--json``) one object."""

from __future__ import annotations

import argparse
import importlib
import json
import sys

#: target -> (module, bench function, table formatter)
TARGETS = {
    "algorithm": ("bmo3d.bench.algorithm", "bench_algorithm", "format_bench"),
    "physics": ("bmo3d.bench.physics", "bench_physics", "format_table"),
    "mission": ("bmo3d.bench.mission", "bench_mission", "format_table"),
    "viewer": ("bmo3d.bench.viewer", "bench_viewer", "format_table"),
    "mavlink": ("bmo3d.bench.mavlink", "bench_mavlink", "format_bench"),
    "sweep": ("bmo3d.bench.sweep", "bench_sweep", "format_table"),
    "coverage": ("bmo3d.bench.coverage", "bench_coverage", "format_table"),
    "scale": ("bmo3d.bench.scale", "bench_scale", "format_table"),
}


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure speed: algorithm, physics, mission, viewer, mavlink, sweep, scale (swarm size); coverage of "
        "multimodal functions",
    )
    p.add_argument("target", choices=list(TARGETS), help="what to measure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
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
    module_name, fn, fmt = TARGETS[args.target]
    module = importlib.import_module(module_name)
    if args.target == "scale":
        result = module.bench_scale(args.kinds, module.QUICK_SIZES if args.quick else args.sizes)
    elif args.quick or args.sizes or args.kinds:
        print(f"bmo3d bench {args.target}: --quick, --sizes and --kinds are for bench scale", file=sys.stderr)
        return 2
    else:
        result = getattr(module, fn)()
    print(json.dumps(result) if args.json else getattr(module, fmt)(result))
    return 0
