"""``bmo3d bench TARGET``: speed measurements, as a table or (``--json``) one object."""

from __future__ import annotations

import importlib
import json

#: target -> (module, bench function, table formatter)
TARGETS = {
    "algorithm": ("bmo3d.bench_algorithm", "bench_algorithm", "format_bench"),
    "physics": ("bmo3d.sim.bench", "bench_physics", "format_table"),
    "mission": ("bmo3d.bench_mission", "bench_mission", "format_table"),
    "viewer": ("bmo3d.viewer.bench", "bench_viewer", "format_table"),
    "mavlink": ("bmo3d.mavlink.bench", "bench_mavlink", "format_bench"),
    "sweep": ("bmo3d.sweep.bench", "bench_sweep", "format_table"),
    "coverage": ("bmo3d.bench_coverage", "bench_coverage", "format_table"),
    "crazyflow": ("bmo3d.sim.bench_crazyflow", "side_by_side", "format_side_by_side"),
}


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure speed: algorithm, physics, mission, viewer, mavlink, sweep; coverage of multimodal functions; "
        "crazyflow: bmo3d's Crazyflie beside crazyflow's",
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
