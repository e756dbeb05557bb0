"""``bmo3d bench env``: the RL environment's step against the same mission's iteration in ``bmo3d run``.

Both fly ``quadrotor_sources`` with ``n`` robots and the mission's BMO: the run as ``bmo3d run``
iterates (:meth:`MissionRun.sense`, the planner, :meth:`MissionRun.finish`), the env
(:func:`bmo3d.envs.swarm_env`) with a policy that is the mission's own planner fed the env's state.
The two fly the same flight bit for bit (``same_flight`` checks the final positions), so their CPU
times compare like for like: the env's extra is its own bookkeeping (its radio round, the
observations, the checks, the rewards). Both time from the first sensing done (the env's
``reset`` senses) to the mission's end. The runs alternate ``repeats`` times (run, env, run, env,
...) and the overhead is the median of the pairs' ratios; ``own_pct`` is the env's time outside
:meth:`MissionRun.sense` and :meth:`MissionRun.finish` within its steps, over the time inside
them (measured in the same process, so load moves it least).

PyFlyt's multi-agent quadrotor env (``pyflyt``, if installed; ``BMO3D_PYFLYT_PYTHON`` names the
interpreter of its venv) at the same robot count and a 10 Hz control rate gives agent-steps per
second and x real time beside it, and the ratio of the two real-time factors.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np


def _overrides(n: int, iterations: int) -> list[str]:
    return [f"vehicles.count={n}", f"iterations={iterations}"]


def _run_rate(mission: str, n: int, iterations: int, seed: int) -> dict:
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    run = MissionRun(load_mission(mission, _overrides(n, iterations)), seed=seed)
    true, fitness = run.sense()  # as the env's reset does, untimed in both
    t_sim, c0 = run.time, time.process_time()
    while True:  # MissionRun.step_iteration, its sensing moved to the iteration's end
        run.finish(true, fitness, run.planner.plan(run.loc.estimates, fitness, run.alive, true))
        if run.done:
            break
        true, fitness = run.sense()
    cpu = time.process_time() - c0
    return {"cpu_s": cpu, "sim_s": run.time - t_sim, "final": run.positions().copy()}


def _timed(acc: list, f):
    def timed(*args, **kwargs):
        c0 = time.process_time()
        try:
            return f(*args, **kwargs)
        finally:
            acc[0] += time.process_time() - c0

    return timed


def _env_rate(mission: str, n: int, iterations: int, seed: int) -> dict:
    from bmo3d.envs import swarm_env

    env = swarm_env(mission, overrides=_overrides(n, iterations), max_offset=1e6)
    env.reset(seed=seed)
    core = env.core
    run = core.run
    assert run is not None
    inside = [0.0]  # CPU s in MissionRun.sense and .finish, called from the env's steps
    run.sense, run.finish = _timed(inside, run.sense), _timed(inside, run.finish)
    t_sim, c0, steps, in_steps = run.time, time.process_time(), 0, 0.0
    done = False
    while not done:
        plan = run.planner.plan(run.loc.estimates, core._fitness, run.alive, core._true)  # BMO as the policy
        s0 = time.process_time()
        _, _, term, trunc, _ = env.step(plan.moves)
        in_steps += time.process_time() - s0
        done, steps = term or trunc, steps + 1
    cpu = time.process_time() - c0
    return {
        "cpu_s": cpu,
        "sim_s": run.time - t_sim,
        "final": run.positions().copy(),
        "steps": steps,
        "own_s": in_steps - inside[0],
        "inside_s": inside[0],
    }


_PYFLYT = """
import json, sys, time
import numpy as np
from PyFlyt.pz_envs import MAQuadXHoverEnvV2 as MAQuadXHoverEnv
n, steps = int(sys.argv[1]), int(sys.argv[2])
side = int(np.ceil(np.sqrt(n)))
starts = np.array([[2.0 * (i % side), 2.0 * (i // side), 1.0] for i in range(n)])
env = MAQuadXHoverEnv(
    start_pos=starts, start_orn=np.zeros((n, 3)), agent_hz=10, flight_mode=7, flight_dome_size=10.0 + 2.0 * side
)
env.reset(seed=0)
hold = {a: np.array([p[0], p[1], 0.0, p[2]]) for a, p in zip(env.possible_agents, starts)}  # mode 7: x, y, yaw, z
c0, k = time.process_time(), 0
for _ in range(steps):
    if not env.agents:
        break
    env.step({a: hold[a] for a in env.agents})
    k += 1
cpu = time.process_time() - c0
env.close()
print(json.dumps({"agent_steps_per_s": n * k / cpu, "real_time_factor": k / 10.0 / cpu}))
"""


def _pyflyt_rate(n: int, steps: int) -> dict | None:
    """PyFlyt's MAQuadXHoverEnv with ``n`` drones at 10 Hz holding their start positions (flight mode 7,
    position setpoints): agent-steps per CPU second
    and x real time; None without PyFlyt. It runs in ``$BMO3D_PYFLYT_PYTHON`` (PyFlyt wants numpy < 2,
    so it usually lives in its own venv) or this interpreter."""
    python = os.environ.get("BMO3D_PYFLYT_PYTHON", sys.executable)
    try:
        out = subprocess.run(
            [python, "-c", _PYFLYT, str(n), str(steps)], capture_output=True, text=True, timeout=1800, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_env(
    counts=(10, 100), iterations: int = 6, mission: str = "quadrotor_sources", seed: int = 0, repeats: int = 3
) -> dict:
    """``{"rows": [{"robots", "run_cpu_per_sim_s", "env_cpu_per_sim_s", "overhead_pct", "own_pct", ...}]}``."""
    rows = []
    for n in counts:
        _run_rate(mission, n, 1, seed)  # warm: kernels, caches
        _env_rate(mission, n, 1, seed)
        pairs = [
            (_run_rate(mission, n, iterations, seed), _env_rate(mission, n, iterations, seed)) for _ in range(repeats)
        ]
        runs, envs = [p[0] for p in pairs], [p[1] for p in pairs]
        run_cpu = statistics.median(r["cpu_s"] / r["sim_s"] for r in runs)
        env_cpu = statistics.median(e["cpu_s"] / e["sim_s"] for e in envs)
        ratio = statistics.median(e["cpu_s"] / r["cpu_s"] for r, e in pairs)
        own = statistics.median(e["own_s"] / e["inside_s"] for e in envs)
        row = {
            "robots": n,
            "same_flight": all(np.array_equal(r["final"], e["final"]) for r, e in pairs),
            "run_cpu_per_sim_s": round(run_cpu, 4),
            "env_cpu_per_sim_s": round(env_cpu, 4),
            "overhead_pct": round(100.0 * (ratio - 1.0), 1),
            "own_pct": round(100.0 * own, 1),
            "env_agent_steps_per_s": round(n * envs[0]["steps"] / statistics.median(e["cpu_s"] for e in envs), 1),
            "env_real_time_factor": round(1.0 / env_cpu, 1),
        }
        p = _pyflyt_rate(n, 50)
        if p is not None:
            row["pyflyt_agent_steps_per_s"] = round(p["agent_steps_per_s"], 1)
            row["pyflyt_real_time_factor"] = round(p["real_time_factor"], 2)
            row["env_over_pyflyt_real_time"] = round(row["env_real_time_factor"] / p["real_time_factor"], 1)
        rows.append(row)
    return {"mission": mission, "iterations": iterations, "repeats": repeats, "rows": rows}


def format_table(result: dict) -> str:
    keys = list(dict.fromkeys(k for r in result["rows"] for k in r))
    head = f"bmo3d bench env: {result['mission']}, {result['iterations']} iterations, {result['repeats']} repeats"
    lines = [head + " (CPU time)", "  ".join(keys)]
    lines += ["  ".join(str(r.get(k, "-")) for k in keys) for r in result["rows"]]
    return "\n".join(lines)
