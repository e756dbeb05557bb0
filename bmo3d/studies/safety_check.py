"""Collisions and success of every built-in physical mission over several seeds.

    python -m bmo3d.studies.safety_check --seeds 5 [--first-seed 0] [--workers 2] [--missions a,b]
        [--set KEY=VALUE ...] [--all-effects] [--json]

Prints one row per (mission, seed): robot-robot contacts, the smallest centre distance between two
working robots, sources detected, success and tracking error, and the battery's charge at the end when
it has one; exits 1 if any run had a contact. ``--all-effects`` flies every mission with each
``[physics]`` effect its robots feel (:data:`bmo3d.sim.physics_cfg.ALL_EFFECTS`: docs/crazyflie.md).
The test suite asserts it on the runs it makes anyway (tests/test_missions.py, tests/test_app_missions.py);
this runs every physical mission.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor

from bmo3d.core.args import add_mission_args

#: The built-in missions whose robots have bodies that can touch.
PHYSICAL_MISSIONS = (
    "bflybot_one_lamp",
    "bflybot_two_lamps",
    "bflybot_red_blue",
    "bflybot_lamp_circle",
    "bflybot_lamps_linear",
    "bflybot_lamps_updown",
    "waterbot_sources",
    "waterbot_drift",
    "quadrotor_sources",
    "quadrotor_forest_fire",
    "crazyflie_lights",
)


def run_one(args: tuple) -> dict:
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import run_mission
    from bmo3d.mission.world import safety_radius

    name, seed, overrides = args[:3]
    if len(args) > 3 and args[3]:  # every effect the mission's robots feel
        from bmo3d.sim.physics_cfg import all_effects_overrides

        overrides = [*all_effects_overrides(load_mission(name).vehicles.type), *overrides]
    mission = load_mission(name, overrides)
    s = run_mission(mission, seed=seed).summary()
    track = s.get("tracking_error_m") or {}
    return {
        "mission": name,
        "seed": seed,
        "collisions": s["collisions"],
        "min_separation_m": s["min_separation_m"],
        "min_separation_required": safety_radius(mission),
        "detected": s.get("sources_detected"),
        "sources": len(s["sources"]),
        "success": s.get("success"),
        "tracking_mean_second_half": track.get("mean_second_half"),
        "wall_s": s["wall_s"],
        **({"battery_min": s["battery_charge"]["min"]} if "battery_charge" in s else {}),
        **_extra(s),
    }


def _extra(summary: dict) -> dict:
    fire = summary.get("fire") or {}
    return {"ignitions_found": fire.get("ignitions_detected")} if fire else {}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--missions", default=",".join(PHYSICAL_MISSIONS))
    add_mission_args(p, mission=None, seed=False)
    p.add_argument("--all-effects", action="store_true", help="with every [physics] effect the robots feel")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    seeds = range(a.first_seed, a.first_seed + a.seeds)
    jobs = [(m, s, a.overrides, a.all_effects) for m in a.missions.split(",") for s in seeds]
    rows = []
    with ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(run_one, jobs):  # in order, each as soon as it and those before it are done
            rows.append(r)
            if not a.json:
                print(" ".join(f"{k}={v}" for k, v in r.items()), flush=True)
    if a.json:
        print(json.dumps(rows))
    return 1 if any(r["collisions"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
