"""``bmo3d compare MISSION --planners bmo,pso,gso --seeds 30``: planners side by side over many seeds."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from bmo3d.core.args import number_arg


def register(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="several planners on one mission over many seeds: success (Wilson 95%%), detection times, paths",
        description="Run every planner on MISSION with seeds 0..N-1 (a process pool or Ray) and report "
        "what source-seeking papers report; docs/compare.md says what each figure means.",
    )
    p.add_argument("mission", metavar="MISSION", help="a mission .toml or a built-in name")
    p.add_argument("--planners", default="bmo,niching,gso,pso", help="comma-separated planner names")
    p.add_argument("--seeds", type=number_arg(ge=1, integer=True), default=30, metavar="N")
    p.add_argument("--workers", type=number_arg(ge=1, integer=True), default=2, metavar="W")
    p.add_argument("--engine", choices=["local", "ray"], default="local")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write DIR/rows.parquet, DIR/summary.json, DIR/table.md, DIR/compare.png; DIR/rows.jsonl holds "
        "every finished run, and a second call resumes from it",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from bmo3d.algorithm.registry import planner_class
    from bmo3d.mission.load import load_mission
    from bmo3d.sweep import compare as c

    planners = [x.strip() for x in args.planners.split(",") if x.strip()]
    for name in planners:
        planner_class(name)  # one clear line for an unknown name, before any run
        load_mission(args.mission, [f"planner.name={name}", *args.overrides])
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    rows = c.compare(
        args.mission,
        planners,
        args.seeds,
        workers=args.workers,
        engine=args.engine,
        overrides=args.overrides,
        progress=None if args.json else lambda k, n: print(f"\r{k}/{n} runs", end="", file=sys.stderr),
        journal=None if out is None else out / "rows.jsonl",
    )
    summary = c.summarise(rows)
    if out is not None:
        c.write_parquet(rows, out / "rows.parquet")
        (out / "summary.json").write_text(json.dumps(summary, indent=1))
        (out / "table.md").write_text(c.table(summary) + "\n")
        c.figure(rows, summary, out / "compare.png", title=f"{args.mission}: {args.seeds} seeds")
    if args.json:
        print(json.dumps({"mission": args.mission, "seeds": args.seeds, "planners": summary}))
    else:
        print(file=sys.stderr)
        print(c.table(summary))
    return 0
