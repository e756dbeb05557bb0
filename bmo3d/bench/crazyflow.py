"""bmo3d's Crazyflie beside crazyflow's (utiasDSL, ``pip install 'bmo3d[compare]'``): the same
manoeuvres from the same start, and the speed of the same swarm sizes.

crazyflow flies its system-identified ``cf2x_L250`` (mass 0.0328 kg, arm 0.03253 m, a quadratic
rpm-to-thrust map, first-order rotor dynamics, a drag matrix) under its JAX port of the firmware's
Mellinger controller at 500 Hz, state setpoints at 100 Hz. bmo3d flies ``crazyflie`` (cf2x.urdf's
constants, the firmware's Lee controller, MuJoCo). The manoeuvres (:func:`side_by_side`):

- hover: take off from the floor to 1 m, then 5 s: the total thrust (and over the weight), the height error;
- step: from that hover, 1 m along x, given as a jump of the setpoint (``jump``) and as a setpoint
  that moves at 1 m/s (``ramp``, streamed at 100 Hz with its velocity to crazyflow): the 10-90 % rise
  time, the overshoot, the error after 5 s;
- circle: radius 0.5 m at 0.5 m/s at 1 m, streamed at 100 Hz (crazyflow also gets the velocity and
  acceleration; bmo3d's waypoint interface takes positions only): the RMS error over two laps after one.

Run ``python -m bmo3d.bench.crazyflow`` (a table; ``--json`` one object) or ``bmo3d bench crazyflow``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import time

import numpy as np

from bmo3d.core.conventions import GRAVITY

CONTROL_HZ = 100  # setpoints per second, to both
HOVER = np.array([0.0, 0.0, 1.0])


def crazyflow_available() -> bool:
    """Whether crazyflow is installed (the ``compare`` extra)."""
    return importlib.util.find_spec("crazyflow") is not None


#: XLA's flags for one thread on the CPU (its Eigen pool and its intra-op parallelism).
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


def _in_crazyflow_process(fn: str, *args, one_core: bool = False):
    """``fn(*args)`` of this module in a fresh interpreter (JSON in and out): crazyflow needs scipy's
    array API switched on before scipy is first imported (``SCIPY_ARRAY_API=1``), and bmo3d has
    imported scipy by then; its JAX threads stay out of this process's timings too. With ``one_core``
    the interpreter is held to one CPU (where the system can) and XLA to one thread, as bmo3d runs."""
    pin = (
        "import os; hasattr(os, 'sched_setaffinity') and os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}); "
        if one_core
        else ""
    )
    code = (
        f"{pin}import json, sys; import crazyflow; from bmo3d.bench import crazyflow as b; "
        f"print(json.dumps(getattr(b, {fn!r})(*json.loads(sys.argv[1]))))"
    )
    env = dict(os.environ, SCIPY_ARRAY_API="1")
    if one_core:
        env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} {XLA_ONE_THREAD}".strip()
    p = subprocess.run(
        [sys.executable, "-c", code, json.dumps(list(args))], capture_output=True, text=True, env=env, check=False
    )
    if p.returncode != 0:
        last = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit status {p.returncode}"
        raise RuntimeError(f"crazyflow failed: {last}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _crazyflow_sim(n: int):
    """crazyflow's ``Sim`` of ``n`` cf2x_L250 under state control (imported by name: an optional package)."""
    import warnings  # noqa: PLC0415

    sim_module = importlib.import_module("crazyflow.sim")
    drones = importlib.import_module("crazyflow.drones")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = sim_module.Sim(n_worlds=1, n_drones=n, drone=drones.Drone.cf2x_L250, control="state", freq=500)
    sim.reset()
    return sim


class _Crazyflow:
    """One crazyflow Crazyflie flown by state setpoints."""

    def __init__(self):
        self.sim = _crazyflow_sim(1)
        p = self.sim.data.params
        self.mass = float(np.asarray(p.mass).ravel()[0])
        self._rpm2thrust = np.asarray(p.rpm2thrust).ravel()
        self.every = self.sim.freq // self.sim.control_freq

    def fly(self, pos, vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0)) -> None:
        cmd = np.zeros((1, 1, 16))
        cmd[0, 0, 0:3], cmd[0, 0, 3:6], cmd[0, 0, 6:9], cmd[0, 0, 12] = pos, vel, acc, 1.0
        self.sim.state_control(cmd)
        self.sim.step(self.every)

    def position(self) -> np.ndarray:
        return np.asarray(self.sim.data.states.pos)[0, 0].astype(float)

    def thrust(self) -> float:
        rpm = np.asarray(self.sim.data.states.rotor_vel)[0, 0].astype(float)
        c0, c1, c2 = self._rpm2thrust
        return float(np.sum(c0 + c1 * rpm + c2 * rpm * rpm))


class _Bmo3d:
    """One bmo3d Crazyflie flown by waypoints."""

    def __init__(self):
        from bmo3d.sim import build_world  # noqa: PLC0415
        from bmo3d.sim.crazyflie import CRAZYFLIE  # noqa: PLC0415

        self.world = build_world("crazyflie", 1, [[0.0, 0.0, 0.0]])
        self.mass = CRAZYFLIE.mass
        self.every = int(round(1.0 / CONTROL_HZ / self.world.dt))

    def fly(self, pos, vel=None, acc=None) -> None:
        self.world.set_targets([pos])
        self.world.step(self.every)

    def position(self) -> np.ndarray:
        return self.world.positions()[0].copy()

    def thrust(self) -> float:
        return float(self.world.thrust()[0])


def _ticks(seconds: float) -> int:
    return int(round(seconds * CONTROL_HZ))


def _take_off(drone) -> np.ndarray:
    """From the floor to the hover point, 5 s; returns where it hovers."""
    for _ in range(_ticks(5.0)):
        drone.fly(HOVER)
    return drone.position()


def _manoeuvres(make) -> dict:
    """Each manoeuvre with a new drone from ``make()``, taken off from the floor to 1 m first."""
    drone = make()
    _take_off(drone)
    hover_thrust = np.mean([drone.thrust() for _ in range(_ticks(1.0)) if drone.fly(HOVER) is None])
    out: dict = {
        "hover_thrust_n": round(float(hover_thrust), 5),
        "thrust_over_weight": round(float(hover_thrust / (drone.mass * GRAVITY)), 4),
        "hover_height_error_m": round(float(abs(drone.position()[2] - HOVER[2])), 4),
    }
    for mode in ("jump", "ramp"):
        drone = make()
        start = _take_off(drone)
        xs = []
        for k in range(_ticks(5.0)):
            x = 1.0 if mode == "jump" else min(1.0, (k + 1) / CONTROL_HZ)
            moving = mode == "ramp" and x < 1.0
            drone.fly(start + [x, 0.0, 0.0], vel=(1.0 if moving else 0.0, 0.0, 0.0))
            xs.append(drone.position() - start)
        out[f"step_{mode}"] = _step_figures(np.array(xs))
    drone = make()
    start = _take_off(drone)
    r, v = 0.5, 0.5
    w = v / r
    lap = 2 * np.pi / w
    err = []
    for k in range(_ticks(3 * lap)):
        t = (k + 1) / CONTROL_HZ
        c, s = np.cos(w * t), np.sin(w * t)
        ref = start + [r * (c - 1.0), r * s, 0.0]
        drone.fly(ref, vel=(-v * s, v * c, 0.0), acc=(-v * w * c, -v * w * s, 0.0))
        if t > lap:
            err.append(np.linalg.norm(drone.position() - ref))
    out["circle_rms_error_m"] = round(float(np.sqrt(np.mean(np.square(err)))), 4)
    out["circle_max_error_m"] = round(float(np.max(err)), 4)
    return out


def _step_figures(xs: np.ndarray) -> dict:
    """Rise time (10-90 %), overshoot and final error of a 1 m step along x, sampled at CONTROL_HZ."""
    x = xs[:, 0]
    t10 = int(np.argmax(x >= 0.1)) if (x >= 0.1).any() else None
    t90 = int(np.argmax(x >= 0.9)) if (x >= 0.9).any() else None
    tumbled = not np.isfinite(xs).all() or np.abs(xs[:, 2]).max() > 0.5
    return {
        "rise_time_s": None if t10 is None or t90 is None else round((t90 - t10) / CONTROL_HZ, 3),
        "overshoot_m": round(float(max(x.max() - 1.0, 0.0)), 4),
        "final_error_m": round(float(np.linalg.norm(xs[-1] - [1.0, 0.0, 0.0])), 4),
        "lost_height": bool(tumbled),
    }


def crazyflow_manoeuvres() -> dict:
    """:func:`_manoeuvres` of crazyflow's Crazyflie (call it where crazyflow could be imported)."""
    return _manoeuvres(_Crazyflow)


def side_by_side() -> dict:
    """``{"bmo3d": {...}, "crazyflow": {...}}``: the figures of :func:`_manoeuvres` for each."""
    out: dict = {"bmo3d": _manoeuvres(_Bmo3d)}
    if crazyflow_available():
        out["crazyflow"] = _in_crazyflow_process("crazyflow_manoeuvres")
    out["load_average"] = round(os.getloadavg()[0], 2)
    return out


def crazyflow_real_time_factor(
    n: int, sim_seconds: float | None = None, repeats: int = 5, one_core: bool = False
) -> tuple[float, float]:
    """Best-of-``repeats`` simulated seconds per wall second and per CPU second (all of its threads) of
    crazyflow's swarm of ``n``, each flying to a point 1 m away, measured in a fresh interpreter
    (:func:`crazyflow_factor_here`); with ``one_core``, that interpreter on one CPU and XLA on one thread."""
    wall, cpu = _in_crazyflow_process("crazyflow_factor_here", n, sim_seconds, repeats, one_core=one_core)
    return float(wall), float(cpu)


def crazyflow_factor_here(n: int, sim_seconds: float | None = None, repeats: int = 5) -> list[float]:
    """``[wall, cpu]`` of :func:`crazyflow_real_time_factor` in this process (crazyflow imported first).

    crazyflow at its fastest on the CPU: its default first-principles model under its compiled
    pipeline (JAX, XLA's CPU backend, as many threads as XLA takes), the whole timed chunk as one
    ``Sim.step`` call (one ``jax.lax.scan``, compiled once in a warm-up of the same length: no Python
    between its steps, as bmo3d's ``World.step`` runs its chunk), its state controller at 100 Hz and
    its attitude loop and physics at 500 Hz, the rates of bmo3d's Crazyflie."""
    sim = _crazyflow_sim(n)
    cmd = np.zeros((1, n, 16))
    cmd[..., :3] = np.asarray(sim.data.states.pos)
    cmd[..., 0] += 1.0
    cmd[..., 2] += 2.0
    cmd[..., 12] = 1.0
    sim.state_control(cmd)
    seconds = (0.2 if n >= 500 else 0.5) if sim_seconds is None else sim_seconds
    steps = max(1, int(round(seconds * sim.freq)))
    for _ in range(2):  # compiles the scan of this length (twice: the first step changes a static flag of its data)
        sim.step(steps)
        sim.data.states.pos.block_until_ready()
    best, best_cpu = 0.0, 0.0
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.step(steps)
        sim.data.states.pos.block_until_ready()
        best = max(best, steps / sim.freq / (time.perf_counter() - t0))
        best_cpu = max(best_cpu, steps / sim.freq / max(time.process_time() - c0, 1e-9))
    return [best, best_cpu]


def format_side_by_side(result: dict) -> str:
    """The figures of :func:`side_by_side` as a table."""
    who = [k for k in ("bmo3d", "crazyflow") if k in result]
    rows = [
        ("hover thrust (N)", lambda r: r["hover_thrust_n"]),
        ("thrust / weight", lambda r: r["thrust_over_weight"]),
        ("hover height error (m)", lambda r: r["hover_height_error_m"]),
    ]
    for mode in ("jump", "ramp"):
        rows += [
            (f"1 m step ({mode}): rise 10-90 % (s)", lambda r, m=mode: r[f"step_{m}"]["rise_time_s"]),
            (f"1 m step ({mode}): overshoot (m)", lambda r, m=mode: r[f"step_{m}"]["overshoot_m"]),
            (f"1 m step ({mode}): error at 5 s (m)", lambda r, m=mode: r[f"step_{m}"]["final_error_m"]),
            (f"1 m step ({mode}): lost height", lambda r, m=mode: r[f"step_{m}"]["lost_height"]),
        ]
    rows += [
        ("circle 0.5 m at 0.5 m/s: RMS error (m)", lambda r: r["circle_rms_error_m"]),
        ("circle: max error (m)", lambda r: r["circle_max_error_m"]),
    ]
    lines = [f"{'':<40}" + "".join(f"{w:>12}" for w in who)]
    for name, get in rows:
        lines.append(f"{name:<40}" + "".join(f"{str(get(result[w])):>12}" for w in who))
    if "crazyflow" not in result:
        lines.append("crazyflow is not installed: pip install 'bmo3d[compare]'")
    return "\n".join(lines)


if __name__ == "__main__":
    res = side_by_side()
    print(json.dumps(res) if "--json" in sys.argv[1:] else format_side_by_side(res))
