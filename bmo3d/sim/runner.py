"""The mission loop: robots sense, update UV, broadcast, choose l-mates from what they heard, move.

:class:`Simulation` runs one mission iteration by iteration (the viewer and the MAVLink layer drive
it the same way); :func:`run_mission` runs it to the end and returns the summary that
``bmo3d run --json`` prints. Positions outside this module are in the mission's frame (the paper's:
origin at the arena's lower-left corner); the MuJoCo world is centred on the arena.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from bmo3d.fields.factory import build_field
from bmo3d.geometry import Sphere
from bmo3d.mission import Mission
from bmo3d.planner import mission_planner
from bmo3d.safety import Fence
from bmo3d.sim.localisation import Localisation
from bmo3d.sim.placement import initial_positions, run_rngs
from bmo3d.sim.point import PointWorld
from bmo3d.sim.sensing import Sensors

#: Physics time between checks that every robot has finished its move (s).
MOVE_CHECK_S = 0.05


@dataclass
class IterationRecord:
    """One iteration: true ``positions`` and ``estimates`` (N, 3), ``uv``, ``fitness``, ``lmates``
    (N,), ``alive`` (N,) bool, ``sources`` (P, D) true source positions, ``t`` (s) at its end."""

    iteration: int
    t: float
    positions: np.ndarray
    estimates: np.ndarray
    uv: np.ndarray
    fitness: np.ndarray
    lmates: np.ndarray
    alive: np.ndarray
    sources: np.ndarray | None


def arena_fence(mission) -> Fence:
    """The fence the safety layer keeps robots in: the arena (its circle when round), floor to ceiling."""
    a = mission.arena
    lo = np.asarray(a.origin, dtype=float)
    hi = lo + np.asarray(a.size, dtype=float)
    if a.boundary == "circle":
        return Fence.cylinder((lo + hi) / 2, float(min(a.size)) / 2, 0.0, a.ceiling)
    return Fence.box(lo, hi, 0.0, a.ceiling)


class Simulation:
    """One mission in motion. ``field`` may be given to use a field built in Python."""

    def __init__(self, mission: Mission, seed: int | None = None, field=None):
        self.mission = mission
        self._custom_field = field
        #: Called as ``on_physics(sim)`` every MOVE_CHECK_S of physics inside an iteration (viewers).
        self.on_physics = None
        self.reset(seed)

    # --- set-up -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Start over (with a new seed if given); picks up changes made to ``self.mission``."""
        m = self.mission
        self.seed = m.seed if seed is None else int(seed)
        rng_place, rng_sense, rng_comms, rng_loc = run_rngs(self.seed)
        # The run's seed also seeds a field that draws its own scenario (fire, sea scene).
        self.field = self._custom_field if self._custom_field is not None else build_field(replace(m, seed=self.seed))
        self.sphere = Sphere(m.arena.radius) if m.arena.shape == "sphere" else None
        v = m.vehicles
        self.kind = v.type
        n = v.count
        self.offset = np.zeros(3)  # where the mission frame's origin sits in the centred MuJoCo world
        if self.sphere is None:
            self.offset[:2] = np.asarray(m.arena.origin, dtype=float) + np.asarray(m.arena.size, dtype=float) / 2
        start = initial_positions(m, rng_place)  # (N, 3) mission frame
        self.world = self._build_world(start)
        self.iteration = 0
        self.records: list[IterationRecord] = []
        self.fitness = np.zeros(n)
        self.lmates = np.arange(n)
        self.alive = np.ones(n, dtype=bool)
        self.sensors = Sensors(self.field, m.sensing, n, rng_sense)
        self.planner = mission_planner(m, rng_comms)
        self.goals = None  # (N, 3) where the planner last sent the robots, mission frame
        self._faults_done = [False] * len(m.faults)
        if self.kind == "quadrotor":
            self._take_off()
        self.loc = Localisation(
            m.sensing if self.kind != "point" else replace(m.sensing, position="truth"), self.positions(), rng_loc
        )
        self.first_detection = {}
        self.tracking = []  # per iteration: mean over sources of the distance to the nearest robot
        self.robot_distance = []  # per iteration: mean over robots of the distance to the nearest source
        self.converged = None  # (t, iteration) when the success test first held
        self.wall_s = 0.0
        self._update_sources()

    def _build_world(self, start: np.ndarray):
        m = self.mission
        if self.kind == "point":
            return PointWorld(start - self.offset, dt=1.0, sphere_radius=m.arena.radius if self.sphere else None)
        from bmo3d.sim import ArenaSpec, Circle, SourceMarker, build_world

        circles = tuple(
            Circle(tuple(np.asarray(c.center) - self.offset[:2]), c.radius, tuple(c.rgba)) for c in m.arena.circles
        )
        size = float(max(m.arena.size)) * 1.25
        arena = ArenaSpec(size=size, circles=circles, surface="auto" if m.arena.surface == "none" else m.arena.surface)
        markers = [SourceMarker(tuple(p), rgba, radius) for p, rgba, radius in self._marker_specs(0.0)]
        return build_world(
            self.kind,
            m.vehicles.count,
            start - self.offset,
            arena=arena,
            sources=markers,
            seed=self.seed,
            min_separation=m.vehicles.min_separation,
            fence=arena_fence(m).shifted(-self.offset[:2]),
        )

    def _marker_specs(self, t):
        """(world position, rgba, radius) of every source marker at ``t``."""
        peaks = self.field.peaks(t)
        if peaks is None:
            return []
        cfgs = getattr(self.field, "source_cfgs", None)
        centres = self.field.centres(t) if hasattr(self.field, "centres") else peaks
        out = []
        size = 0.04 * float(max(self.mission.arena.size))
        for k, c in enumerate(np.atleast_2d(centres)):
            p = np.zeros(3)
            p[: min(3, len(c))] = c[:3]
            rgba = cfgs[k].rgba if cfgs else (1.0, 0.85, 0.2, 1.0)
            out.append((p - self.offset, rgba, size))
        return out

    def _take_off(self) -> None:
        alt = self.mission.vehicles.altitude
        self.world.takeoff(alt)
        for _ in range(int(20.0 / MOVE_CHECK_S)):
            self.world.step(max(1, int(MOVE_CHECK_S / self.world.dt)))
            if self.world.arrived(0.3).all():
                break

    # --- state ------------------------------------------------------------------------------
    @property
    def uv(self) -> np.ndarray:
        return self.planner.state.uv

    @property
    def channel(self):
        """The robots' radio (:class:`bmo3d.sim.comms.Channel`)."""
        return self.planner.radio

    @property
    def time(self) -> float:
        return self.world.time

    @property
    def done(self) -> bool:
        m = self.mission
        return self.iteration >= m.iterations or (m.max_time_s is not None and self.time >= m.max_time_s)

    def positions(self) -> np.ndarray:
        """True positions ``(N, 3)`` in the mission frame."""
        return self.world.positions() + self.offset

    def sources(self) -> np.ndarray | None:
        """True source positions now, ``(P, D)`` in the mission frame."""
        return self.field.peaks(self.time)

    def _update_sources(self) -> None:
        specs = self._marker_specs(self.time)
        if specs:
            self.world.set_source_positions(np.array([s[0] for s in specs]))

    # --- the loop ---------------------------------------------------------------------------
    def _apply_faults(self) -> None:
        now = self.time
        for k, f in enumerate(self.mission.faults):
            if f.type == "comms" or self._faults_done[k] or now < f.at_s:
                continue
            self._faults_done[k] = True
            if f.type == "stop":
                self.alive[f.robot] = False
                enabled = self.world.enabled.copy()
                enabled[f.robot] = False
                self.world.enabled = enabled
            elif f.type == "sensor":
                self.sensors.failed[f.robot] = True
        # Channel faults hold between at_s and until_s; several at once compound.
        keep = 1.0
        for f in self.mission.faults:
            if f.type == "comms" and f.at_s <= now and (f.until_s is None or now < f.until_s):
                keep *= 1.0 - f.loss
        self.channel.extra_loss = 1.0 - keep

    def step_iteration(self) -> IterationRecord:
        """One BMO iteration of the whole swarm, physics included."""
        start = time.perf_counter()
        m = self.mission
        w = self.world
        self._apply_faults()
        if m.bmo.sense_time_s > 0 and self.kind != "point":
            w.step(int(round(m.bmo.sense_time_s / w.dt)))
        t = self.time
        self._update_sources()
        true = self.positions()
        fitness = self.sensors.read(true, w.yaws(), t, w, self.offset)
        plan = self.planner.plan(self.loc.estimates, fitness, self.alive, true)
        self.fitness, self.lmates = fitness, plan.lmates
        self._move(true, plan)
        self.loc.update(self.positions())
        self.iteration += 1
        rec = IterationRecord(
            self.iteration,
            self.time,
            self.positions().copy(),
            self.loc.estimates.copy(),
            self.uv.copy(),
            fitness.copy(),
            plan.lmates.copy(),
            self.alive.copy(),
            self._peaks_now(),
        )
        self.records.append(rec)
        self._track(rec)
        self.wall_s += time.perf_counter() - start
        return rec

    def _peaks_now(self):
        p = self.field.peaks(self.time)
        if p is None:
            return None
        p = np.asarray(p, dtype=float)
        return np.zeros((0, self.field.dim)) if p.size == 0 else p.reshape(len(p), -1)

    def _move(self, true: np.ndarray, plan) -> None:
        """Drive every robot by its planned move from where it truly is; wait until they arrive."""
        m = self.mission
        w = self.world
        own = plan.lmates == np.arange(len(plan.lmates))
        self.goals = self.planner.goals(true, plan, m.vehicles.altitude if self.kind == "quadrotor" else None)
        w.set_targets(self.goals - self.offset)
        tol = max(0.01, 0.25 * m.bmo.step_size)
        checks = max(1, int(round(MOVE_CHECK_S / w.dt)))
        for _ in range(max(1, int(np.ceil(m.bmo.move_timeout_s / MOVE_CHECK_S)))):
            w.step(checks)
            if self.on_physics is not None:
                self.on_physics(self)
            moving = self.alive & ~own
            if w.arrived(tol)[moving].all():
                break

    # --- metrics ----------------------------------------------------------------------------
    def _distances(self, positions: np.ndarray, sources: np.ndarray) -> np.ndarray:
        """(N, P) distance from robots to sources: great-circle on a sphere, else horizontal."""
        if self.sphere is not None:
            return self.sphere.distance(positions[:, None, :], sources[None, :, :3])
        d = min(2, sources.shape[1])
        return np.linalg.norm(positions[:, None, :d] - sources[None, :, :d], axis=2)

    def _track(self, rec: IterationRecord) -> None:
        if rec.sources is None:
            return
        d = self._distances(rec.positions[rec.alive], rec.sources)
        if d.size == 0:  # no working robot, or no source right now (a fire that burned out)
            return
        r = self.mission.success.detection_radius
        for k in np.nonzero((d <= r).any(axis=0))[0]:
            self.first_detection.setdefault(int(k), round(rec.t, 3))
        self.tracking.append(float(d.min(axis=0).mean()))
        self.robot_distance.append(float(d.min(axis=1).mean()))
        if self.converged is None and self._succeeded(d):
            self.converged = (round(rec.t, 3), rec.iteration)

    def _succeeded(self, d: np.ndarray) -> bool:
        """The mission's success test on robot-to-source distances ``d`` (N_alive, P)."""
        s = self.mission.success
        if d.shape[1] == 0:  # nothing to find is not a success
            return False
        detected = int((d <= s.detection_radius).any(axis=0).sum()) if len(d) else 0
        need = d.shape[1] if s.sources_detected == "all" else int(s.sources_detected)
        ok = detected >= need
        if s.all_robots_within:
            ok = ok and len(d) > 0 and bool((d.min(axis=1) <= s.detection_radius).all())
        return ok

    def metrics(self) -> dict:
        """Sources detected, robots within the detection radius of each, collisions, tracking error."""
        m = self.mission
        pos = self.positions()
        sources = self._peaks_now()
        out = {
            "sources": [],
            "collisions": int(getattr(self.world, "collision_events", 0)),
            "min_separation_m": _finite_or_none(getattr(self.world, "min_distance", None)),
        }
        if sources is not None:
            r = m.success.detection_radius
            d = self._distances(pos[self.alive], sources)
            cfgs = getattr(self.field, "source_cfgs", None)
            for k in range(len(sources)):
                within = int((d[:, k] <= r).sum())
                out["sources"].append(
                    {
                        "name": (cfgs[k].name if cfgs and cfgs[k].name else f"source {k}"),
                        "position": [round(float(v), 4) for v in sources[k]],
                        "robots_within": within,
                        "detected": within > 0,
                        "first_detection_s": self.first_detection.get(k),
                    }
                )
            out["sources_detected"] = sum(s["detected"] for s in out["sources"])
            out["success"] = self._succeeded(d)
            out["converged_s"] = self.converged and self.converged[0]
            out["converged_iteration"] = self.converged and self.converged[1]
            if self.tracking:
                out["tracking_error_m"] = _series_summary(self.tracking, with_max=True)
            if self.robot_distance:
                out["robot_distance_m"] = _series_summary(self.robot_distance)
        hook = getattr(self.field, "mission_metrics", None)
        if hook is not None:  # application fields add their own figures (fire, ships, seismic)
            out.update(hook(self))
        out["messages"] = {"sent": self.channel.sent, "delivered": self.channel.delivered}
        out["robots_alive"] = int(self.alive.sum())
        return out

    def summary(self) -> dict:
        """The ``bmo3d run --json`` object."""
        m = self.mission
        return {
            "mission": m.name,
            "vehicle": self.kind,
            "robots": m.vehicles.count,
            "seed": self.seed,
            "iterations": self.iteration,
            "sim_time_s": round(self.time, 3),
            "wall_s": round(self.wall_s, 3),
            **self.metrics(),
        }


def _finite_or_none(x) -> float | None:
    return round(float(x), 4) if x is not None and np.isfinite(x) else None


def _series_summary(values: list[float], with_max: bool = False) -> dict:
    half = values[len(values) // 2 :]
    out = {"final": round(values[-1], 4), "mean_second_half": round(float(np.mean(half)), 4)}
    if with_max:
        out["max_second_half"] = round(float(np.max(half)), 4)
    return out


def run_mission(
    mission: Mission, seed: int | None = None, iterations: int | None = None, field=None, progress=None
) -> Simulation:
    """Run ``mission`` to its end (or ``iterations``); returns the finished :class:`Simulation`."""
    if iterations is not None:
        mission = replace(mission, iterations=int(iterations))
    sim = Simulation(mission, seed=seed, field=field)
    while not sim.done:
        sim.step_iteration()
        if progress is not None:
            progress.update(sim.iteration)
    return sim
