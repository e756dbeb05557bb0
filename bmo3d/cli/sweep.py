"""``bmo3d sweep MISSION --grid k=v1,v2 ...`` and ``bmo3d report DIR``."""

from __future__ import annotations

import json
import sys

from bmo3d.core.args import number_arg
from bmo3d.core.errors import BmoInputError

SWEEP_EPILOG = """\
MISSION is a mission file or built-in name (grid keys are --set keys: bmo.step_size,
vehicles.placement, vehicles.count, iterations, ...), or optimize:FIELD (e.g. optimize:three-peaks)
with grid keys agents, iterations, step_size, b1, b2, dim, algorithm (bmo|gso), adaptive_step,
capture_radius. Every grid point runs with seeds 0..N-1. Results: DIR/results.csv (and .parquet),
DIR/runs/*.json, DIR/sweep.json. Failed runs are recorded with their error; --resume runs only what
is missing."""


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a mission (or the optimizer) over a grid of parameters and seeds",
        description="Run the Cartesian product of the grid times N seeds, each an independent "
        "run, on a local process pool or on Ray, into one table.",
        epilog=SWEEP_EPILOG,
    )
    p.add_argument("mission", metavar="MISSION", help="a mission .toml, a built-in name, or optimize:FIELD")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a swept key and its values (repeatable; the product of all is run)",
    )
    p.add_argument(
        "--seeds",
        type=number_arg(ge=1, integer=True),
        default=3,
        metavar="N",
        help="seeds 0..N-1 per grid point (default 3)",
    )
    p.add_argument(
        "--iterations",
        type=number_arg(ge=1, integer=True),
        default=None,
        help="iterations of every run (default: the mission's)",
    )
    p.add_argument(
        "--workers",
        type=number_arg(ge=1, le=1024, integer=True),
        default=None,
        metavar="K",
        help="parallel runs (default: CPU count)",
    )
    p.add_argument(
        "--engine",
        choices=["local", "ray"],
        default="local",
        help="local process pool (default) or Ray tasks (pip install 'bmo3d[ray]')",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="an existing Ray cluster (auto, host:6379, ray://host:10001); default: start one",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="results folder (default sweeps/<mission>-<time>)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted sweep in DIR")
    p.add_argument("--retry-failed", action="store_true", help="with --resume, run failed runs again too")
    p.add_argument(
        "--reuse-workers",
        action="store_true",
        help="run many runs per worker process (faster for tiny runs; by default each run gets "
        "a fresh process, so results do not depend on scheduling)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_sweep_command)

    r = sub.add_parser(
        "report",
        help="plots and tables of a sweep, in one HTML file",
        description="Every varying metric of a sweep against each swept parameter "
        "(mean and std over seeds), as plots and tables.",
    )
    r.add_argument("folder", metavar="DIR", help="a folder written by bmo3d sweep")
    r.add_argument("--out", default=None, metavar="PATH.html", help="default DIR/report.html")
    r.add_argument("--metrics", default=None, metavar="M1,M2", help="only these columns (default: all that vary)")
    r.add_argument("--png-dir", default=None, metavar="DIR", help="also save each plot as DIR/<metric>.png")
    r.add_argument("--json", action="store_true", help="print the aggregated numbers as one JSON object")
    r.set_defaults(func=run_report_command)


def _table(result) -> str:
    from bmo3d.core.table import format_table

    s = result.summary()
    text = format_table(
        ["quantity", "value"],
        [
            ("folder", s["out"]),
            ("runs", s["total"]),
            ("run now", s["ran"]),
            ("already done", s["skipped"]),
            ("ok", s["ok"]),
            ("failed", s["failed"]),
            ("wall time (s)", s["wall_s"]),
            ("tables", ", ".join(s["tables"])),
        ],
    )
    if s["errors"]:
        text += "\n\nfailed runs:\n" + "\n".join(f"  {e['key']}: {e['error']}" for e in s["errors"][:10])
        if len(s["errors"]) > 10:
            text += f"\n  ... and {len(s['errors']) - 10} more (see the error column)"
    return text


def run_sweep_command(args) -> int:
    from bmo3d.sweep.core import run_sweep
    from bmo3d.sweep.grid import SweepSpec, parse_grid

    if args.retry_failed and not args.resume:
        raise BmoInputError("--retry-failed: only with --resume")
    spec = SweepSpec(args.mission, parse_grid(args.grid), args.seeds, args.iterations)
    result = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        engine=args.engine,
        address=args.address,
        resume=args.resume,
        retry_failed=args.retry_failed,
        progress=None if not args.json else False,
        fresh=not args.reuse_workers,
    )
    print(json.dumps(result.summary()) if args.json else _table(result))
    return 0


def run_report_command(args) -> int:
    from bmo3d.sweep.report import make_report, report_data

    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    if args.out and not str(args.out).endswith(".html"):
        raise BmoInputError(f"--out: expected a path ending in .html, got {args.out!r}")
    if args.json:
        data = report_data(args.folder, metrics)
        data.pop("_rows")
        print(json.dumps(data))
        return 0
    path = make_report(args.folder, args.out, png_dir=args.png_dir, metrics=metrics)
    print(f"wrote {path}", file=sys.stderr)
    return 0
