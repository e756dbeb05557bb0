"""``bmo3d optimize FIELD``: the algorithm alone on a benchmark field."""

from __future__ import annotations

import json

from bmo3d.core.args import number_arg, output_path, seed_arg
from bmo3d.core.budget import check_budget
from bmo3d.core.progress import Progress
from bmo3d.core.table import format_table
from bmo3d.fields.registry import FIELDS


def register(sub) -> None:
    p = sub.add_parser(
        "optimize",
        help="run BMO or GSO alone on a benchmark field",
        description="Run BMO (or GSO) on a benchmark field and report the peaks captured. "
        f"Fields: {', '.join(FIELDS)}.",
    )
    p.add_argument("field", metavar="FIELD", help=f"one of: {', '.join(FIELDS)}")
    p.add_argument("--agents", type=number_arg(ge=2, integer=True), default=50, help="number of Bflies (default 50)")
    p.add_argument("--iterations", type=number_arg(ge=0, integer=True), default=500, help="iterations (default 500)")
    p.add_argument(
        "--step-size", type=number_arg(gt=0), default=None, help="Bs (default: the field's, 0.005 on 3-peaks)"
    )
    p.add_argument("--b1", type=number_arg(ge=0, le=1), default=0.3, help="UV memory in [0, 1] (default 0.3)")
    p.add_argument("--b2", type=number_arg(gt=1), default=25.0, help="fitness weight > 1 (default 25)")
    p.add_argument(
        "--dim",
        type=number_arg(ge=1, le=MAX_DIM, integer=True),
        default=None,
        help="dimension D (gaussian: any; others fixed)",
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument(
        "--algorithm",
        default="bmo",
        metavar="NAME",
        help="the planner: bmo, niching, gso, pso, an installed plugin's name or package.module:Class (default bmo)",
    )
    p.add_argument("--adaptive-step", action="store_true", help="shrink steps near peaks (beyond the paper)")
    p.add_argument(
        "--variant",
        choices=["paper", "niching"],
        default="paper",
        help="BMO's rule: the paper's (default) or the niching variant that holds every source (docs/niching.md)",
    )
    p.add_argument(
        "--niche-radius",
        type=number_arg(gt=0),
        default=None,
        help="niching: l-mates within this distance (default: 2.5%% of the space's largest side)",
    )
    p.add_argument(
        "--capture-radius", type=number_arg(gt=0), default=None, help="capture radius (default: the field's)"
    )
    p.add_argument("--plot", metavar="PATH", default=None, help="write an emergence plot (PNG)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


#: The largest dimension ``--dim`` takes (the fields' grids and the plots have no use for more).
MAX_DIM = 1000
#: Seconds per pair of Bflies and iteration, an upper estimate: BMO's normalisers S_j are O(N^2)
#: (measured 0.8-1.3 ns a pair on two cores at N = 20 000-50 000, 1.6 ns on one), and bytes per
#: Bfly, dimension and iteration of the recorded history (``--plot``).
PAIR_S, HISTORY_BYTES = 3e-9, 8.0


def check_optimize_budget(agents: int, iterations: int, dim: int | None, plot: bool) -> None:
    """Refuse a run whose O(N^2) iterations or recorded history cannot fit this machine."""
    d = dim or 3
    what = f"{agents} agents for {iterations} iterations"
    check_budget("--agents", what, bytes_needed=agents * d * 8.0 * 64 + 64e6 * 2, iteration_s=PAIR_S * agents * agents)
    check_budget(
        "--iterations",
        what,
        bytes_needed=HISTORY_BYTES * agents * d * iterations if plot else 0.0,
        total_s=PAIR_S * agents * agents * iterations,
    )


def run(args) -> int:
    from bmo3d.algorithm.optimize import optimize

    output_path("--plot", args.plot, ".png")
    check_optimize_budget(args.agents, args.iterations, args.dim, bool(args.plot))
    bar = Progress(args.iterations, f"{args.algorithm} {args.field}", enabled=None if not args.json else False)
    if args.iterations * args.agents < 200_000:
        bar.enabled = False
    with bar:
        result = optimize(
            args.field,
            agents=args.agents,
            iterations=args.iterations,
            step_size=args.step_size,
            b1=args.b1,
            b2=args.b2,
            dim=args.dim,
            seed=args.seed,
            algorithm=args.algorithm,
            adaptive_step=args.adaptive_step,
            variant=args.variant,
            niche_radius=args.niche_radius,
            capture_radius=args.capture_radius,
            record=bool(args.plot),
            progress=bar,
        )
    s = result.summary
    if args.plot:
        from bmo3d.mission.plots import plot_emergence

        field = result.swarm.field
        plot_emergence(
            field,
            result.swarm.history,
            args.plot,
            peaks=field.peaks(result.swarm.t),
            title=f"{args.algorithm.upper()} on {args.field}: {args.agents} agents, {args.iterations} iterations",
        )
        s["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(s))
    else:
        rows = [(k, v) for k, v in s.items() if k not in ("agents_per_peak", "peak_ratio")]
        rows += [(f"peak_ratio@{a}", f"{v:.3f}") for a, v in (s["peak_ratio"] or {}).items()]
        print(format_table(["quantity", "value"], rows))
    return 0
