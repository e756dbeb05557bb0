"""The live viewer: a viser server, the simulation in its own thread, the scene pushed at a capped rate.

Two threads besides viser's own:

- the **sim thread** steps ``sim.step_iteration()`` as fast as it can (or at a chosen multiple of
  real time), whether or not a browser is connected, and applies Play / Pause / Step / Reset;
- the **push thread** copies the current state into the scene at most ``fps`` times a second, only
  while at least one browser is connected, as one atomic batch per frame. Every connected browser
  gets the same broadcast, so several can watch at once. Frames are spaced so that serving them
  costs at most :data:`DRAW_SHARE` of the CPU time the simulation itself gets: building the frame
  (either thread) plus viser's thread, which encodes and sends it to the browsers. Big swarms, a
  busy machine or many browsers are drawn less often, not the simulation slowed.

The push thread reads ``sim.world.data`` without stopping the simulation: a frame may mix poses of
two consecutive physics steps, which cannot be seen. Reset runs in the sim thread; when it gives the
simulation a new world (another swarm size), the push thread rebuilds the scene.
"""

from __future__ import annotations

import copy
import dataclasses
import threading
import time
from typing import Any, Generic, NamedTuple

from bmo3d.viewer._server import make_server, stop_server
from bmo3d.viewer.camera import frame_camera
from bmo3d.viewer.panel import History, Panel, detected_of
from bmo3d.viewer.protocol import M, PhysicsHook, RecordView, SimulationView
from bmo3d.viewer.scene import SceneSync, SceneViewCfg

#: Serving frames (building them, and viser encoding and sending them) may take at most this
#: share of the CPU time the simulation gets; they share the interpreter.
DRAW_SHARE = 0.05

#: Frames are never further apart than this (s) while the simulation runs.
MAX_GAP_S = 1.0


class LiveViewer(Generic[M]):
    """``LiveViewer(sim, host, port).start()``; ``url``; ``stop()``. Safe to drive from tests."""

    def __init__(
        self,
        sim: SimulationView[M],
        host: str = "127.0.0.1",
        port: int = 8080,
        fps: float = 30.0,
        label: str = "bmo3d",
        seed: int | None = None,
        view_cfg: SceneViewCfg | None = None,
        push_without_clients: bool = False,
    ):
        self.sim, self.fps = sim, float(fps)
        self.push_without_clients = push_without_clients
        before = set(threading.enumerate())
        self.server = make_server(host, port, label)
        self._io_threads = [t for t in threading.enumerate() if t not in before]  # viser's event loop
        self.view_cfg = view_cfg or SceneViewCfg()
        self.scene = SceneSync(self.server.scene, sim, self.view_cfg)
        frame_camera(self.server, sim, self.scene.robot_size)
        self.history = History()
        self.record: RecordView | None = None
        self.metrics: dict = {}
        self.playing = True
        self._speed: float | None = None
        self._steps = 0
        self._pending_reset: tuple | None = None
        self._generation = 0  # bumped by every reset
        self._drawn_generation = 0
        self._push_lock = threading.Lock()
        self._last_push = 0.0
        self._gap = 1.0 / self.fps  # s between frames, set by _budget() from the CPU they cost
        self._draw_cpu = [0.0, 0.0]  # CPU s spent building frames: by the sim thread, by the push thread
        self._pushes = 0  # frames in the current push_hz window
        self._frames = 0  # frames since start
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.rates = {
            "iterations_per_s": 0.0,
            "push_hz": 0.0,
            "push_ms": 0.0,
            "serve_share": 0.0,  # CPU of serving frames / CPU of the simulation, last window
            "close_pairs": 0.0,
            "contacts": 0.0,
        }
        self.error: BaseException | None = None
        self.panel = Panel(
            self.server.gui,
            self,
            seed=int(sim.seed) if seed is None else seed,
            step_size=float(sim.mission.bmo.step_size),
            count=int(sim.mission.vehicles.count),
            trails=self.view_cfg.trails,
            arrows=self.view_cfg.arrows,
            show_field=self.view_cfg.field,
        )
        if isinstance(sim, PhysicsHook):  # draw and pace inside long iterations, from the sim thread
            sim.on_physics = self._on_physics
        self._threads = [
            threading.Thread(target=self._guard(self._sim_loop), name="bmo3d-sim", daemon=True),
            threading.Thread(target=self._guard(self._push_loop), name="bmo3d-push", daemon=True),
        ]

    # -- lifecycle ---------------------------------------------------------------------------
    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def start(self) -> LiveViewer:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        for t in self._threads:
            if t.is_alive() and t is not threading.current_thread():
                t.join(timeout=5)
        stop_server(self.server)

    def wait(self) -> None:
        """Block until interrupted (Ctrl-C) or a thread fails; re-raise a thread's failure."""
        try:
            while not self._stop.wait(0.5):
                pass
        finally:
            self.stop()
        if self.error is not None:
            raise self.error

    def _guard(self, fn):
        def run():
            try:
                fn()
            except BaseException as exc:  # surface a crash to wait(), do not die silently
                self.error = exc
                self._stop.set()

        return run

    # -- controller (called from GUI callbacks) ----------------------------------------------
    def play(self) -> None:
        self.playing = True
        self._anchor = None
        self._wake.set()

    def pause(self) -> None:
        self.playing = False

    def step(self) -> None:
        self.playing = False
        self._steps += 1
        self._wake.set()

    def set_speed(self, factor: float | None) -> None:
        self._speed = factor
        self._anchor = None

    def reset(self, seed: int | None = None, step_size: float | None = None, count: int | None = None) -> None:
        self._pending_reset = (seed, step_size, count)
        self._wake.set()

    def set_trails(self, on: bool) -> None:
        self.scene.set_trails(on)

    def set_arrows(self, on: bool) -> None:
        self.scene.set_arrows(on)

    def set_field(self, on: bool) -> None:
        self.scene.set_field(on)

    # -- the sim thread ----------------------------------------------------------------------
    _anchor: tuple[float, float] | None = None  # (wall, sim time) when real-time pacing started

    def _apply_reset(self) -> None:
        assert self._pending_reset is not None
        seed, step_size, count = self._pending_reset
        self._pending_reset = None
        m = self.sim.mission
        try:
            self.sim.mission = with_values(m, step_size, count)
            self.sim.reset(seed=seed)
        except ValueError as exc:  # BmoInputError included: say so, and go back to what worked
            for client in self.server.get_clients().values():
                client.add_notification("Reset failed", str(exc), color="red", auto_close_seconds=8.0)
            self.sim.mission = m
            self.sim.reset(seed=seed)
        self.record = None
        self.history.clear()
        self._anchor = None
        self._generation += 1

    def _sim_loop(self) -> None:
        last_metrics = 0.0
        window_start, window_iters = time.monotonic(), 0
        budget = self._clocks()
        while not self._stop.is_set():
            if self._pending_reset is not None:
                self._apply_reset()
            if not (self.playing and not self.sim.done) and self._steps == 0:
                self._wake.wait(0.05)
                self._wake.clear()
                continue
            if self._steps:
                self._steps -= 1
            rec = self.sim.step_iteration()
            self.record = rec
            window_iters += 1
            now = time.monotonic()
            if now - last_metrics > 0.25 or not self.playing:
                self.metrics = dict(self.sim.metrics())
                last_metrics = now
            self.history.add(self.sim.iteration, rec.uv, detected_of(self.metrics))
            if self._frame_due():
                self._push_frame()
            if now - window_start > 1.0:
                self.rates["iterations_per_s"] = window_iters / (now - window_start)
                budget = self._budget(budget)
                window_start, window_iters = now, 0
            self._pace()

    def _on_physics(self, sim: Any) -> None:
        """Called by the simulation every few physics steps inside an iteration."""
        if self.record is not None and self._frame_due():
            self._push_frame()
        self._pace()

    def _pace(self) -> None:
        if self._speed is None or not self.playing:
            return
        now, t = time.monotonic(), float(self.sim.time)
        if self._anchor is None:
            self._anchor = (now, t)
        ahead = (t - self._anchor[1]) / self._speed - (now - self._anchor[0])
        if ahead > 0:
            self._stop.wait(min(ahead, 1.0))

    # -- pushing frames ----------------------------------------------------------------------
    # A frame is pushed by whichever thread is free: the sim thread between two iterations when
    # iterations are short (so drawing never competes with the simulation for the interpreter),
    # the push thread when the sim is paused or inside a long iteration (physics releases the GIL).
    def _push_frame(self) -> bool:
        if not self._push_lock.acquire(blocking=False):
            return False
        try:
            t0 = time.monotonic()
            if self._generation != self._drawn_generation:
                self._drawn_generation = self._generation
                if self.sim.world.model is not self.scene.model or self.sim.world.n != self.scene.n:
                    self.scene.remove()
                    self.scene = SceneSync(self.server.scene, self.sim, self.view_cfg)
                else:
                    self.scene.overlay.reset()
            if self.push_without_clients or self.server.get_clients():
                cpu0 = time.thread_time()  # this thread's own work, not time spent waiting for a core
                with self.server.atomic():
                    self.scene.update(self.record)
                self.server.flush()
                self._pushes += 1
                self._frames += 1
                self.rates["push_ms"] = 1e3 * (time.monotonic() - t0)
                self.rates["close_pairs"] = float(len(self.scene.overlay.close_pairs))
                self.rates["contacts"] = float(self.scene.overlay.collisions)
                self._draw_cpu[threading.current_thread() is not self._threads[0]] += time.thread_time() - cpu0
            self._last_push = t0
            return True
        finally:
            self._push_lock.release()

    def _frame_due(self, slack: float = 1.0) -> bool:
        gap = self._gap if self.playing else 1.0 / self.fps
        return time.monotonic() - self._last_push >= slack * gap

    def _clocks(self) -> _Clocks:
        """The clocks :meth:`_budget` compares; read in the sim thread."""
        io = 0.0
        for t in self._io_threads:
            if t.ident is not None and t.is_alive():
                try:
                    io += time.clock_gettime(time.pthread_getcpuclockid(t.ident))
                except OSError:  # the thread ended meanwhile
                    pass
        return _Clocks(time.monotonic(), time.thread_time(), self._draw_cpu[0], sum(self._draw_cpu), io, self._frames)

    def _budget(self, last: _Clocks) -> _Clocks:
        """Space frames so that serving them costs DRAW_SHARE of the simulation's CPU (since ``last``)."""
        now = self._clocks()
        sim = (now.sim_thread - last.sim_thread) - (now.drawn_in_sim - last.drawn_in_sim)
        serve = (now.drawn - last.drawn) + (now.io - last.io)
        frames = now.frames - last.frames
        if sim > 0 and frames > 0:
            self.rates["serve_share"] = serve / sim
            gap = (serve / frames) * (now.wall - last.wall) / (DRAW_SHARE * sim)
            self._gap = min(MAX_GAP_S, max(1.0 / self.fps, gap))
        return now

    def _push_loop(self) -> None:
        period = 1.0 / self.fps
        last_panel, window_start = 0.0, time.monotonic()
        while not self._stop.is_set():
            t0 = time.monotonic()
            if self._frame_due(1.5):  # the sim thread has not drawn lately: paused, or a long iteration
                self._push_frame()
            if t0 - last_panel > 0.5:
                last_panel = t0
                self.panel.refresh(
                    iteration=int(self.sim.iteration),
                    sim_time=float(self.sim.time),
                    playing=self.playing,
                    metrics=self.metrics,
                    history=self.history,
                    rates=self.rates,
                )
            if t0 - window_start > 1.0:
                self.rates["push_hz"] = self._pushes / (t0 - window_start)
                self._pushes, window_start = 0, t0
            self._stop.wait(max(0.0, period / 2 - (time.monotonic() - t0)))


class _Clocks(NamedTuple):
    wall: float  # monotonic s
    sim_thread: float  # CPU s of the sim thread, drawing included
    drawn_in_sim: float  # CPU s the sim thread spent building frames
    drawn: float  # CPU s spent building frames, both threads
    io: float  # CPU s of viser's threads (encoding, sending, GUI messages)
    frames: int


def with_values(mission: M, step_size: float | None, count: int | None) -> M:
    """A copy of ``mission`` with a new step size and swarm size; ``mission`` is left as it was."""
    if step_size is not None and float(step_size) > 0:
        mission = _put(mission, "bmo", _put(mission.bmo, "step_size", float(step_size)))
    if count is not None and int(count) > 0:
        mission = _put(mission, "vehicles", _put(mission.vehicles, "count", int(count)))
    return mission


def _put(obj: Any, name: str, value: Any) -> Any:
    """A copy of ``obj`` with ``name`` set to ``value`` (``obj`` may be a frozen dataclass)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.replace(obj, **{name: value})
    new = copy.copy(obj)
    setattr(new, name, value)
    return new


def serve_live(
    sim: SimulationView[Any],
    host: str = "127.0.0.1",
    port: int = 8080,
    block: bool = True,
    fps: float = 30.0,
    seed: int | None = None,
) -> LiveViewer[Any]:
    """Serve ``sim`` live in the browser; print the URL. ``block=False`` returns the running viewer.

    ``host`` defaults to 127.0.0.1 (viser's own default would be every interface); ``port=0`` picks
    a free port. ``seed`` is what the panel's Reset uses first (default ``sim.seed``). With
    ``block=True`` this returns only after Ctrl-C (KeyboardInterrupt propagates).
    """
    viewer = LiveViewer(sim, host=host, port=port, fps=fps, seed=seed).start()
    print(f"bmo3d viewer: {viewer.url}", flush=True)
    if block:
        viewer.wait()
    return viewer
