"""``bmo3d run [MISSION]``: run a mission headless, measure it, and optionally save or show it."""

from __future__ import annotations

import json
import logging
import sys

from bmo3d.core.args import add_mission_args, mission_overrides, number_arg, output_path

DEFAULT_MISSION = "bflybot_one_lamp"

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run a mission and measure it",
        description="Run a mission file (or a built-in mission by name; default "
        f"{DEFAULT_MISSION}) and print a summary.",
    )
    add_mission_args(p, mission=DEFAULT_MISSION)
    p.add_argument(
        "--iterations",
        type=number_arg(ge=1, integer=True),
        default=None,
        help="BMO iterations (default: the mission's)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="write trajectories, metrics and plots here")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--view", action="store_true", help="watch it live in the browser")
    p.add_argument("--host", default="127.0.0.1", help="viewer host (default 127.0.0.1)")
    p.add_argument(
        "--port", type=number_arg(ge=0, le=65535, integer=True), default=8080, help="viewer port (default 8080)"
    )
    p.add_argument("--record", default=None, metavar="PATH.viser", help="save a replayable recording")
    p.add_argument("--html", default=None, metavar="PATH.html", help="save a self-contained replay page")
    p.set_defaults(func=run)


def summary_table(s: dict) -> str:
    from bmo3d.core.table import format_table

    head = format_table(
        ["quantity", "value"],
        [
            ("mission", s["mission"]),
            ("vehicle", s["vehicle"]),
            ("robots", s["robots"]),
            ("seed", s["seed"]),
            ("iterations", s["iterations"]),
            ("simulated time (s)", s["sim_time_s"]),
            ("wall time (s)", s["wall_s"]),
            ("collisions", s["collisions"]),
            ("robots working", s.get("robots_alive")),
            ("sources detected", f"{s.get('sources_detected', '-')}/{len(s['sources'])}"),
            ("success", s.get("success")),
            ("success first held (s)", s.get("converged_s")),
        ],
    )
    rows = [
        (src["name"], src["position"], src["robots_within"], src["detected"], src["first_detection_s"])
        for src in s["sources"]
    ]
    body = format_table(["source", "position", "robots within", "detected", "first detection (s)"], rows)
    extra = ""
    if "tracking_error_m" in s:
        te = s["tracking_error_m"]
        extra = (
            f"\ntracking error (m): final {te['final']}, mean over the second half {te['mean_second_half']}, "
            f"max {te['max_second_half']}"
        )
    return head + "\n\n" + body + extra


def run(args) -> int:
    from bmo3d.mission.load import load_mission, naming_the_file

    output_path("--record", args.record, ".viser")
    output_path("--html", args.html, ".html")
    output_path("--out", args.out, directory=True)
    iterations = [] if args.iterations is None else [f"iterations={args.iterations}"]
    mission = load_mission(args.mission, iterations + mission_overrides(args))
    with naming_the_file(mission):
        return _run(args, mission)


def _run(args, mission) -> int:
    from bmo3d.core.progress import Progress
    from bmo3d.mission.output import prepare_out_dir, write_run
    from bmo3d.mission.run import MissionRun

    out = prepare_out_dir(args.out) if args.out else None
    v = mission.vehicles
    log.info(
        "%s: %d %s robots, %d iterations, seed %d", mission.name, v.count, v.type, mission.iterations, mission.seed
    )
    sim = MissionRun(mission, seed=args.seed)
    if args.view:
        from bmo3d.viewer import serve_live

        serve_live(sim, host=args.host, port=args.port, block=True)
        return 0
    if args.record or args.html:
        from bmo3d.viewer import record_run

        record_run(sim, mission.iterations, path_viser=args.record, path_html=args.html)
    else:
        with Progress(mission.iterations, mission.name, enabled=None if not args.json else False) as bar:
            while not sim.done:
                sim.step_iteration()
                bar.update(sim.iteration)
    summary = sim.summary()
    if out is not None:
        summary["outputs"] = [str(p) for p in write_run(sim, summary, out)]
    if args.json:
        print(json.dumps(summary))
    else:
        print(summary_table(summary))
        if out is not None:
            print(f"\nwrote {len(summary['outputs'])} files to {out}", file=sys.stderr)
    return 0
