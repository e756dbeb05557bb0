"""``bmo3d bench TARGET``: speed measurements, as a table or (``--json``) one object."""

from __future__ import annotations

import importlib
import json

#: target -> (module, bench function, table formatter)
TARGETS = {
    "algorithm": ("bmo3d.bench.algorithm", "bench_algorithm", "format_bench"),
    "physics": ("bmo3d.bench.physics", "bench_physics", "format_table"),
    "mission": ("bmo3d.bench.mission", "bench_mission", "format_table"),
    "viewer": ("bmo3d.bench.viewer", "bench_viewer", "format_table"),
    "mavlink": ("bmo3d.bench.mavlink", "bench_mavlink", "format_bench"),
    "sweep": ("bmo3d.bench.sweep", "bench_sweep", "format_table"),
    "coverage": ("bmo3d.bench.coverage", "bench_coverage", "format_table"),
    "env": ("bmo3d.bench.env", "bench_env", "format_table"),
}


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure speed: algorithm, physics, mission, viewer, mavlink, sweep, env; coverage of multimodal fields",
    )
    p.add_argument("target", choices=list(TARGETS), help="what to measure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    module_name, fn, fmt = TARGETS[args.target]
    module = importlib.import_module(module_name)
    result = getattr(module, fn)()
    print(json.dumps(result) if args.json else getattr(module, fmt)(result))
    return 0
