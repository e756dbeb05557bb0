"""``bmo3d bench viewer``: what drawing costs.

Two measurements:

1. **Per frame**, for swarms of 100, 1 000 and 5 000 real robots (MuJoCo worlds from
   ``bmo3d.sim.build_world``, every visible geom drawn): the Python time of one scene update
   (poses of every robot geom, UV colours, l-mate segments, trails; ``atomic()`` + ``flush()``),
   and the updates per second that cost allows under the 30 Hz cap.
2. **The simulation's own speed** in the live viewer, without a browser and with a headless
   Chromium connected (the sim thread and the push thread share the interpreter). The simulation
   here is the viewer's stand-in (:mod:`bmo3d.viewer.testing`, BMO + ``mj_step`` on free bodies),
   whose short iterations make it the worst case for contention.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import cast

import mujoco
import numpy as np

from bmo3d.viewer._server import make_server, stop_server
from bmo3d.viewer.protocol import SimulationView
from bmo3d.viewer.scene import SceneSync, SceneViewCfg

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-gpu",
]


@dataclass
class _Record:
    uv: np.ndarray
    lmates: np.ndarray


def _robot_world(kind: str, n: int):
    from bmo3d.sim import build_world

    side = max(2.0, 0.5 * np.sqrt(n))
    g = np.linspace(-side / 2, side / 2, int(np.ceil(np.sqrt(n))))
    xy = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)[:n]
    return build_world(kind, n, np.column_stack([xy, np.zeros(n)]), shard_robots=n)  # one model: the viewer's


def frame_cost(n: int, kind: str = "bflybot", frames: int = 40, fps_cap: float = 30.0) -> dict:
    """Python ms per scene update for ``n`` robots of ``kind``; no browser connected."""
    try:
        world = _robot_world(kind, n)
    except (ValueError, MemoryError):  # MuJoCo cannot compile that many: the stand-in's free bodies
        from bmo3d.viewer.testing import StandInWorld

        world, kind = StandInWorld(n), "stand-in"
    # SceneSync reads only world, field and iteration of a simulation without a field.
    state = SimpleNamespace(world=world, field=None, iteration=0, time=0.0)
    sim = cast(SimulationView, state)
    rng = np.random.default_rng(0)
    server = make_server("127.0.0.1", 0)
    try:
        scene = SceneSync(server.scene, sim, SceneViewCfg(trails=True, arrows=True))
        record = _Record(uv=rng.uniform(0, 100, n), lmates=rng.integers(0, n, n))
        base = world.data.qpos.copy()
        times = []
        for k in range(frames):
            world.data.qpos[:] = base + rng.normal(0, 1e-3, base.shape)  # every pose changes
            mujoco.mj_kinematics(world.model, world.data)
            state.iteration = k
            record.uv = record.uv * 0.99 + 1.0
            t0 = time.perf_counter()
            with server.atomic():
                scene.update(record)
            server.flush()
            times.append(time.perf_counter() - t0)
        ms = 1e3 * float(np.median(times[3:]))
        return {
            "agents": n,
            "kind": kind,
            "geoms_per_robot": len(scene.robot_nodes),
            "scene_nodes": len(scene.robot_nodes) + len(scene.static_nodes) + len(scene.moving_nodes) + 3,
            "ms_per_frame": round(ms, 3),
            "updates_per_s": round(min(fps_cap, 1e3 / ms), 1),
        }
    finally:
        stop_server(server)


def _pin_threads(pid: int | str, cpus: set[int]) -> None:
    """Pin every thread of process ``pid`` (``"self"``: this one, numba's workers too) to ``cpus``."""
    import os

    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:  # a process that ended meanwhile
        return
    for tid in tids:
        try:
            os.sched_setaffinity(int(tid), cpus)
        except OSError:  # a thread that ended meanwhile
            pass


def _pin_process(cpus: set[int]) -> set[int]:
    """Pin every thread of this process to ``cpus``; returns the old set."""
    import os

    before = os.sched_getaffinity(0)
    _pin_threads("self", cpus)
    return before


def _descendants() -> list[int]:
    """Process ids of this process's children, grandchildren, ..."""
    import os

    parent: dict[int, int] = {}
    for p in os.listdir("/proc"):
        try:
            parent[int(p)] = int(open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()[1])
        except (ValueError, OSError, IndexError):  # not a process, or one that ended meanwhile
            pass
    found, frontier = [], {os.getpid()}
    while frontier:
        frontier = {p for p, pp in parent.items() if pp in frontier}
        found += frontier
    return found


def _pin_children(cpu: int) -> None:
    """Move every thread of every child process to ``cpu``. Called once the page has drawn:
    SwiftShader (Chromium's software WebGL) pins its worker threads one per core of the machine,
    whatever mask they inherited, so launching Chromium under ``taskset`` is not enough."""
    for pid in _descendants():
        _pin_threads(pid, {cpu})


def _with_browser(url: str, measure, pin_cpu: int | None = None):
    """``measure()`` while a headless Chromium (pinned to ``pin_cpu`` when given, with playwright's
    driver) shows ``url``."""
    import os
    import tempfile

    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            os.path.join(tmp, "profile"),
            executable_path=CHROMIUM,
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 800, "height": 600},
        )
        try:
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function(
                "() => window.__viserMutable && window.__viserMutable.nodeRefFromName['/robots/geom_0']",
                timeout=60_000,
            )
            if pin_cpu is not None:
                _pin_children(pin_cpu)
            return measure()
        finally:
            ctx.close()


@contextmanager
def _busy_cpu(cpu: int):
    """A process spinning on ``cpu`` for the duration: that CPU as busy as a browser keeps it."""
    import os
    import subprocess
    import sys

    pin = lambda: os.sched_setaffinity(0, {cpu})  # noqa: E731
    spin = subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=pin)
    try:
        yield
    finally:
        spin.kill()
        spin.wait()


def sim_speed(n: int = 1000, seconds: float = 6.0, browser: bool = True) -> dict:
    """Iterations/s (and CPU ms of this process per iteration) of the stand-in simulation in a
    LiveViewer: not drawing, drawing without a browser, with a headless Chromium on the same cores,
    and (on a machine with two or more CPUs) with the simulation pinned to CPU 0 and Chromium to
    CPU 1: what serving a browser costs the simulation when the browser renders elsewhere, as one
    with a GPU does. Chromium without a GPU renders WebGL in software, close to a core of its own.

    The pinned baseline (``pinned``) is the simulation alone on CPU 0 while a spinning process keeps
    CPU 1 as busy as Chromium does, measured before and after the browser: on a shared machine a
    busy CPU 1 pushes other programs onto CPU 0, which slows the simulation whatever keeps CPU 1
    busy (a spinner alone on CPU 1, no browser: the pinned simulation ~70% slower at load 8). The
    baseline with CPU 1 left to the rest of the machine is ``pinned_cpu1_free``."""
    import os

    from bmo3d.viewer.live import LiveViewer
    from bmo3d.viewer.testing import StandInMissionRun

    out: dict[str, float] = {"agents": n}

    def measure(viewer, key: str) -> None:
        time.sleep(1.0)  # settle
        i0, t0, c0 = viewer.sim.iteration, time.monotonic(), time.process_time()
        time.sleep(seconds)
        iters = max(1, viewer.sim.iteration - i0)
        out[f"iterations_per_s_{key}"] = iters / (time.monotonic() - t0)
        out[f"cpu_ms_per_iteration_{key}"] = 1e3 * (time.process_time() - c0) / iters
        out[f"push_hz_{key}"] = viewer.rates["push_hz"]

    viewer = LiveViewer(StandInMissionRun(count=n, step_size=0.01), port=0).start()
    can_browse = browser and Path(CHROMIUM).exists()
    try:
        measure(viewer, "no_browser")
        viewer.push_without_clients = True  # the Python side of drawing, without a browser's CPU
        measure(viewer, "pushing")
        viewer.push_without_clients = False
        if can_browse:
            _with_browser(viewer.url, lambda: measure(viewer, "browser"))
            if len(os.sched_getaffinity(0)) >= 2:
                before = _pin_process({0})
                try:
                    measure(viewer, "pinned_cpu1_free")
                    with _busy_cpu(1):  # the baseline, before and after the browser (averaged)
                        measure(viewer, "pinned_before")
                    _with_browser(viewer.url, lambda: measure(viewer, "pinned_browser"), pin_cpu=1)
                    with _busy_cpu(1):
                        measure(viewer, "pinned_after")
                    for q in ("iterations_per_s", "cpu_ms_per_iteration"):
                        out[f"{q}_pinned"] = (out[f"{q}_pinned_before"] + out[f"{q}_pinned_after"]) / 2
                finally:
                    _pin_process(before)
    finally:
        viewer.stop()

    def slower(a, b):
        a, b = out.get(f"iterations_per_s_{a}"), out.get(f"iterations_per_s_{b}")
        return None if not a or not b else round(100 * (1 - b / a), 1)

    slow = {
        "slowdown_pct": slower("no_browser", "browser"),
        "slowdown_pushing_pct": slower("no_browser", "pushing"),
        "slowdown_pinned_pct": slower("pinned", "pinned_browser"),
        "slowdown_pinned_cpu1_free_pct": slower("pinned_cpu1_free", "pinned_browser"),
    }
    return {k: (round(v, 1) if isinstance(v, float) else v) for k, v in {**out, **slow}.items()}


def bench_viewer(counts=(100, 1000, 5000), kind: str = "bflybot", sim_agents: int = 1000, browser: bool = True) -> dict:
    """``{"frames": [per-count dicts], "sim": {...}}``; see the module docstring."""
    return {"frames": [frame_cost(int(n), kind) for n in counts], "sim": sim_speed(sim_agents, browser=browser)}


def format_table(result: dict) -> str:
    rows = [("agents", "geoms/robot", "scene nodes", "Python ms/frame", "updates/s (cap 30)")]
    rows += [
        (
            f"{r['agents']:,}",
            r["geoms_per_robot"],
            r["scene_nodes"],
            f"{r['ms_per_frame']:.2f}",
            f"{r['updates_per_s']:.0f}",
        )
        for r in result["frames"]
    ]
    w = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(str(c).rjust(w[i]) for i, c in enumerate(r)) for r in rows]
    lines.insert(1, "  ".join("-" * x for x in w))
    s = result["sim"]
    b = s.get("iterations_per_s_browser")
    lines += [
        "",
        f"simulation, {s['agents']:,} agents (stand-in), iterations/s:",
        f"  not drawing                       {s['iterations_per_s_no_browser']}",
        f"  drawing at {s['push_hz_pushing']:.0f} Hz, no browser        {s['iterations_per_s_pushing']}"
        f"  ({s['slowdown_pushing_pct']}% slower)",
        f"  headless Chromium on this machine {b} ({s['slowdown_pct']}% slower, {s.get('push_hz_browser')} updates/s)"
        if b
        else "  (no Chromium: browser not measured)",
    ]
    if s.get("iterations_per_s_pinned_browser"):
        lines += [
            f"  alone on CPU 0, CPU 1 left free     {s['iterations_per_s_pinned_cpu1_free']}",
            f"  alone on CPU 0, CPU 1 kept busy     {s['iterations_per_s_pinned']}",
            f"  the same, Chromium on CPU 1         {s['iterations_per_s_pinned_browser']}"
            f"  ({s['slowdown_pinned_pct']}% slower, {s.get('push_hz_pinned_browser')} updates/s;"
            f" {s['slowdown_pinned_cpu1_free_pct']}% against CPU 1 free)",
        ]
    modes = ("no_browser", "pushing", "browser", "pinned", "pinned_browser")
    cpu = [(k, s.get(f"cpu_ms_per_iteration_{k}")) for k in modes]
    lines.append("  CPU ms of this process per iteration: " + ", ".join(f"{k} {v}" for k, v in cpu if v is not None))
    return "\n".join(lines)


format_bench = format_table
