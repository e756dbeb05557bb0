"""BMO alone on a field: a swarm of 50 Bflies on the 3-peaks function, scored.

Run it with ``python examples/swarm_on_a_field.py [--iterations T] [--seed K]``: the four phases by
hand for one iteration, then a :class:`~bmo3d.algorithm.swarm.Swarm` for many, and how many Bflies
sit within 0.1 of each peak (:mod:`bmo3d.algorithm.scoring`).
"""

from __future__ import annotations

import argparse

import numpy as np

from bmo3d import BMOCfg, Swarm
from bmo3d.algorithm import scoring
from bmo3d.algorithm.bmo import move, select_lmates, update_uv
from bmo3d.fields import ThreePeaks


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--iterations", type=int, default=500)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    field = ThreePeaks()

    # One iteration by hand: UV, the l-mates from the shared UV, one step toward them
    x = np.random.default_rng(args.seed).uniform(-3, 3, (50, 2))
    f = field.value(x)
    uv = update_uv(np.full(50, 10.0), f, b1=0.3, b2=25.0)
    x = move(x, select_lmates(uv, f, x), step_size=0.005)

    # The same, as a swarm
    swarm = Swarm(field, 50, BMOCfg(step_size=0.005), seed=args.seed).run(args.iterations)
    per_peak = scoring.agents_per_peak(swarm.positions, field.peaks(), radius=0.1)
    print(f"Bflies within 0.1 of each of the {len(per_peak)} peaks after {args.iterations} iterations: {per_peak}")
    return {"per_peak": [int(k) for k in per_peak], "iterations": args.iterations}


if __name__ == "__main__":
    main()
