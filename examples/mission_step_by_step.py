"""A built-in mission in MuJoCo, one iteration at a time, with the safety layer's figures.

Run it with ``python examples/mission_step_by_step.py [MISSION] [--iterations T] [--seed K]``: load a
mission (with an override, as ``--set`` does), step its :class:`~bmo3d.mission.run.MissionRun`, print
what each iteration recorded, then the run's summary.
"""

from __future__ import annotations

import argparse

from bmo3d import MissionRun, load_mission


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("mission", nargs="?", default="quadrotor_sources")
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    run = MissionRun(load_mission(args.mission, ["bmo.step_size=0.5"]), seed=args.seed)
    for _ in range(args.iterations):
        record = run.step_iteration()
        print(f"t = {record.t:6.1f} s  best reading {record.fitness.max():.3g}  mean UV {record.uv.mean():.3g}")
    summary = run.summary()
    print(f"{summary['sources_detected']} sources detected, minimum separation {summary['min_separation_m']} m")
    return summary


if __name__ == "__main__":
    main()
