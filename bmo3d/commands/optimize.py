"""``bmo3d optimize FIELD``: the algorithm alone on a benchmark field."""

from __future__ import annotations

import json

from bmo3d.commands import seed_arg
from bmo3d.errors import BmoInputError
from bmo3d.fields.registry import FIELDS
from bmo3d.progress import Progress
from bmo3d.table import format_table


def register(sub) -> None:
    p = sub.add_parser("optimize", help="run BMO or GSO alone on a benchmark field",
                       description="Run BMO (or GSO) on a benchmark field and report the peaks captured. "
                                   f"Fields: {', '.join(FIELDS)}.")
    p.add_argument("field", metavar="FIELD", help=f"one of: {', '.join(FIELDS)}")
    p.add_argument("--agents", type=int, default=50, help="number of Bflies (default 50)")
    p.add_argument("--iterations", type=int, default=500, help="iterations (default 500)")
    p.add_argument("--step-size", type=float, default=None, help="Bs (default: the field's, 0.005 on 3-peaks)")
    p.add_argument("--b1", type=float, default=0.3, help="UV memory in [0, 1] (default 0.3)")
    p.add_argument("--b2", type=float, default=25.0, help="fitness weight > 1 (default 25)")
    p.add_argument("--dim", type=int, default=None, help="dimension D (gaussian: any; others fixed)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument("--algorithm", choices=["bmo", "gso"], default="bmo")
    p.add_argument("--adaptive-step", action="store_true", help="shrink steps near peaks (beyond the paper)")
    p.add_argument("--capture-radius", type=float, default=None, help="capture radius (default: the field's)")
    p.add_argument("--plot", metavar="PATH", default=None, help="write an emergence plot (PNG)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from bmo3d.optimize import optimize

    if args.b1 < 0 or args.b1 > 1:
        raise BmoInputError(f"--b1: expected a number in [0, 1], got {args.b1}")
    if args.b2 <= 1:
        raise BmoInputError(f"--b2: expected a number > 1, got {args.b2}")
    if args.step_size is not None and not args.step_size > 0:
        raise BmoInputError(f"--step-size: expected a number > 0, got {args.step_size}")
    if args.plot and not str(args.plot).lower().endswith(".png"):
        raise BmoInputError(f"--plot: expected a path ending in .png, got {args.plot!r}")
    bar = Progress(args.iterations, f"{args.algorithm} {args.field}", enabled=None if not args.json else False)
    if args.iterations * args.agents < 200_000:
        bar.enabled = False
    with bar:
        result = optimize(args.field, agents=args.agents, iterations=args.iterations, step_size=args.step_size,
                          b1=args.b1, b2=args.b2, dim=args.dim, seed=args.seed, algorithm=args.algorithm,
                          adaptive_step=args.adaptive_step, capture_radius=args.capture_radius,
                          record=bool(args.plot), progress=bar)
    s = result.summary
    if args.plot:
        from bmo3d.plots import plot_emergence

        field = result.swarm.field
        plot_emergence(field, result.swarm.history, args.plot, peaks=field.peaks(result.swarm.t),
                       title=f"{args.algorithm.upper()} on {args.field}: {args.agents} agents, {args.iterations} iterations")
        s["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(s))
    else:
        rows = [(k, v) for k, v in s.items() if k != "agents_per_peak"]
        print(format_table(["quantity", "value"], rows))
    return 0
