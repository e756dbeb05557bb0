"""``bmo3d bench env``: the RL environment's step against the same mission's iteration in ``bmo3d run``.

Both fly ``quadrotor_sources`` with ``n`` robots and the mission's BMO: ``run`` through
:meth:`MissionRun.step_iteration`, the env (:func:`bmo3d.envs.swarm_env`) with a policy that is the
mission's own planner fed the env's state (so the env's cost is its own bookkeeping: the extra radio
round, the observations, the rewards, the checks). The figure is CPU seconds per simulated second
(the moves differ in length once the two runs' radio draws part, so per-iteration times are not
comparable; per simulated second they are), and the env's overhead over the run in percent.
PyFlyt's multi-agent quadrotor env (``pyflyt``, if installed; ``BMO3D_PYFLYT_PYTHON`` names the
interpreter of its venv) at the same robot count and a 10 Hz control rate gives agent-steps per
second and x real time beside it, and the ratio of the two real-time factors.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time


def _run_rate(mission: str, n: int, iterations: int, seed: int) -> dict:
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    run = MissionRun(load_mission(mission, [f"vehicles.count={n}", f"iterations={iterations}"]), seed=seed)
    t_sim, c0 = run.time, time.process_time()
    while not run.done:
        run.step_iteration()
    cpu = time.process_time() - c0
    return {"cpu_s": round(cpu, 3), "sim_s": round(run.time - t_sim, 2), "cpu_per_sim_s": cpu / (run.time - t_sim)}


def _env_rate(mission: str, n: int, iterations: int, seed: int) -> dict:
    from bmo3d.envs import swarm_env

    env = swarm_env(mission, overrides=[f"vehicles.count={n}", f"iterations={iterations}"], max_offset=1e6)
    env.reset(seed=seed)
    core = env.core
    run = core.run
    assert run is not None
    t_sim, c0, steps = run.time, time.process_time(), 0
    done = False
    while not done:
        plan = run.planner.plan(run.loc.estimates, core._fitness, run.alive, core._true)  # BMO as the policy
        _, _, term, trunc, _ = env.step(plan.moves)
        done, steps = term or trunc, steps + 1
    cpu = time.process_time() - c0
    return {
        "cpu_s": round(cpu, 3),
        "sim_s": round(run.time - t_sim, 2),
        "cpu_per_sim_s": cpu / (run.time - t_sim),
        "agent_steps_per_s": n * steps / cpu,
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


def bench_env(counts=(10, 100), iterations: int = 6, mission: str = "quadrotor_sources", seed: int = 0) -> dict:
    """``{"rows": [{"robots", "run_cpu_per_sim_s", "env_cpu_per_sim_s", "overhead_pct", ...}]}``."""
    rows = []
    for n in counts:
        r = _run_rate(mission, n, iterations, seed)
        e = _env_rate(mission, n, iterations, seed)
        row = {
            "robots": n,
            "run_cpu_per_sim_s": round(r["cpu_per_sim_s"], 4),
            "env_cpu_per_sim_s": round(e["cpu_per_sim_s"], 4),
            "overhead_pct": round(100.0 * (e["cpu_per_sim_s"] / r["cpu_per_sim_s"] - 1.0), 1),
            "env_agent_steps_per_s": round(e["agent_steps_per_s"], 1),
            "env_real_time_factor": round(1.0 / e["cpu_per_sim_s"], 1),
        }
        p = _pyflyt_rate(n, 50)
        if p is not None:
            row["pyflyt_agent_steps_per_s"] = round(p["agent_steps_per_s"], 1)
            row["pyflyt_real_time_factor"] = round(p["real_time_factor"], 2)
            row["env_over_pyflyt_real_time"] = round(row["env_real_time_factor"] / p["real_time_factor"], 1)
        rows.append(row)
    return {"mission": mission, "iterations": iterations, "rows": rows}


def format_table(result: dict) -> str:
    keys = list(dict.fromkeys(k for r in result["rows"] for k in r))
    lines = [f"bmo3d bench env: {result['mission']}, {result['iterations']} iterations (CPU time)", "  ".join(keys)]
    lines += ["  ".join(str(r.get(k, "-")) for k in keys) for r in result["rows"]]
    return "\n".join(lines)
