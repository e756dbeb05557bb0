"""A mission defined in Python with a field of its own: two lamps that blink out of phase.

Run it with ``python examples/custom_field.py [--iterations T] [--seed K]``. It shows the API the
CLI uses: build a mission from a table, give the simulation any object that follows the field
contract (``value(points, t)``, ``peaks(t)``, ``dim``), run it, and read the summary.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from bmo3d.fields import Field, Lamps
from bmo3d.fields.motion import Static
from bmo3d.mission.load import mission_from_dict
from bmo3d.mission.run import run_mission


class BlinkingLamps(Field):
    """Two lamps whose power swings between 30% and 100%, half a period apart."""

    dim = 2
    name = "blinking-lamps"

    def __init__(self, period_s: float = 120.0):
        self.lamps = Lamps([Static([0.65, 1.15, 0.6]), Static([1.65, 1.15, 0.6])], [14.0, 14.0])
        self.period_s = period_s

    def value(self, points, t=0.0):
        phase = 2 * np.pi * t / self.period_s
        gains = 0.65 + 0.35 * np.array([np.cos(phase), -np.cos(phase)])
        c = self.lamps.centers(t)
        p = np.asarray(points, dtype=float)[:, :2]
        h = c[None, :, 2]
        d = np.sqrt(np.sum((p[:, None, :] - c[None, :, :2]) ** 2, axis=2) + h**2)
        return (self.lamps.efficiency * 14.0 * gains[None, :] * h / d**3).sum(axis=1)

    def peaks(self, t=0.0):
        return self.lamps.peaks(t)


MISSION = {
    "name": "custom_blinking_lamps",
    "description": "Eight Bflybots and two lamps that blink out of phase (a field written in Python)",
    "iterations": 40,
    "vehicles": {"type": "bflybot", "count": 8, "placement": "quadrants", "margin": 0.15},
    "arena": {
        "size": [2.3, 2.3],
        "boundary": "circle",
        "circles": [
            {"center": [1.15, 1.15], "radius": 1.15},
            {"center": [0.65, 1.15], "radius": 0.25},
            {"center": [1.65, 1.15], "radius": 0.25},
        ],
    },
    # The [field] table is still validated; the Python field below replaces it at run time.
    "field": {"type": "lamps", "sources": [{"position": [0.65, 1.15, 0.6]}, {"position": [1.65, 1.15, 0.6]}]},
    "bmo": {"step_size": 0.10},
    "success": {"detection_radius": 0.25},
}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    mission = mission_from_dict(MISSION, "examples/custom_field.py")
    sim = run_mission(mission, seed=args.seed, iterations=args.iterations, field=BlinkingLamps())
    summary = sim.summary()
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
