"""``bmo3d view MISSION``: watch a mission live in the browser."""

from __future__ import annotations

from bmo3d.core.args import add_mission_args, mission_overrides, number_arg
from bmo3d.core.errors import BmoInputError


def register(sub) -> None:
    p = sub.add_parser(
        "view",
        help="watch a mission live in the browser",
        description="Serve a mission live in the browser (viser): play, pause, step, "
        "reset with new parameters, plots of UV and sources detected.",
    )
    add_mission_args(p)
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="interface to serve on (default 127.0.0.1; 0.0.0.0 shares it on the network)",
    )
    p.add_argument(
        "--port",
        type=number_arg(ge=0, le=65535, integer=True),
        default=8080,
        help="port (default 8080; 0 picks a free one)",
    )
    p.add_argument(
        "--fps", type=number_arg(gt=0, le=1000), default=30.0, help="scene updates per second at most (default 30)"
    )
    p.set_defaults(func=view)


def view(args) -> int:
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun
    from bmo3d.viewer.live import serve_live

    mission = load_mission(args.mission, mission_overrides(args))
    sim = MissionRun(mission, seed=args.seed)
    try:
        serve_live(sim, host=args.host, port=args.port, block=True, fps=args.fps, seed=sim.seed)
    except OSError as exc:  # the port is taken, or the host is not ours
        raise BmoInputError(f"view: cannot serve on {args.host}:{args.port}: {exc.strerror or exc}") from None
    return 0
