"""``bmo3d bench mission``: a whole mission at swarm scale, x real time, with and without the safety layer.

100 quadrotors of ``quadrotor_sources`` (GPS sensing, a 25 m radio, the planner, the safety layer,
MuJoCo physics under their controllers) fly ``iterations`` BMO iterations after take-off; the
figure is simulated seconds per wall second over those iterations (take-off excluded).
"""

from __future__ import annotations

import time


def mission_rate(
    n: int = 100, iterations: int = 20, seed: int = 0, safety: bool = True, mission: str = "quadrotor_sources"
) -> dict:
    """One timed run: ``{"real_time_factor", "sim_s", "wall_s", "cpu_s", "collisions", "min_separation_m"}``
    (``cpu_s``: this process's CPU time, which other processes on the machine disturb far less)."""
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun
    from bmo3d.sim.world import World

    sim = MissionRun(load_mission(mission, [f"vehicles.count={n}", f"iterations={iterations}"]), seed=seed)
    if not isinstance(sim.world, World):
        raise ValueError(f"{mission}: point agents have no safety layer; bench a mission with physics")
    sim.world.safety = safety
    t_sim, t0, c0 = sim.time, time.perf_counter(), time.process_time()
    while not sim.done:
        sim.step_iteration()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    s = sim.summary()
    return {
        "real_time_factor": (sim.time - t_sim) / wall,
        "sim_s": round(sim.time - t_sim, 2),
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 3),
        "collisions": s["collisions"],
        "min_separation_m": s["min_separation_m"],
    }


def bench_mission(n: int = 100, iterations: int = 20, repeat: int = 3) -> dict:
    """The mission row with the safety layer and without it, and what the layer costs: the runs
    alternate, ``repeat`` of each, and each row keeps its fastest (the least disturbed by the machine).
    ``safety_cost`` compares CPU time per simulated second; ``safety_cost_wall`` the x real time."""
    runs = {True: [], False: []}
    for _ in range(repeat):
        for safety in (True, False):
            runs[safety].append(mission_rate(n, iterations, safety=safety))
    on, off = (max(runs[s], key=lambda r: r["sim_s"] / r["cpu_s"]) for s in (True, False))
    return {
        "mission": "quadrotor_sources",
        "robots": n,
        "iterations": iterations,
        "repeat": repeat,
        "with_safety": on,
        "without_safety": off,
        "safety_cost": 1.0 - (on["sim_s"] / on["cpu_s"]) / (off["sim_s"] / off["cpu_s"]),
        "safety_cost_wall": 1.0 - on["real_time_factor"] / off["real_time_factor"],
    }


def format_table(r: dict) -> str:
    lines = [
        f"{'':<16} {'x real time':>12} {'sim s':>7} {'wall s':>7} {'cpu s':>7} {'collisions':>11} {'min sep (m)':>12}"
    ]
    for key in ("with_safety", "without_safety"):
        x = r[key]
        lines.append(
            f"{key.replace('_', ' '):<16} {x['real_time_factor']:>12.1f} {x['sim_s']:>7.1f} {x['wall_s']:>7.2f} "
            f"{x['cpu_s']:>7.2f} "
            f"{x['collisions']:>11d} {x['min_separation_m'] or float('nan'):>12.2f}"
        )
    lines.append(
        f"{r['robots']} quadrotors, {r['mission']}: the safety layer costs {100 * r['safety_cost']:.0f}% "
        f"(CPU time per simulated second; {100 * r['safety_cost_wall']:.0f}% by the wall clock)"
    )
    return "\n".join(lines)
