"""The mission loop: robots sense, update UV, broadcast, choose l-mates from what they heard, move.

:class:`MissionRun` runs one mission iteration by iteration (the viewer and the MAVLink layer drive
it the same way); :func:`run_mission` runs it to the end and returns the summary that
``bmo3d run --json`` prints. Positions outside this module are in the mission's frame (the paper's:
origin at the arena's lower-left corner); the MuJoCo world is centred on the arena.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bmo3d.algorithm import scoring
from bmo3d.core.spaces import Sphere
from bmo3d.fields.base import Field
from bmo3d.mission.fields import build_field
from bmo3d.mission.schema import Mission
from bmo3d.mission.world import initial_positions, mission_planner, run_streams, run_world, world_offset
from bmo3d.sim.comms import Channel
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.localisation import Localisation
from bmo3d.sim.sensing import Sensors
from bmo3d.sim.world import World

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


class MissionRun:
    """One mission in motion. ``field`` may be given to use a field built in Python."""

    def __init__(self, mission: Mission, seed: int | None = None, field: Field | None = None):
        self.mission = mission
        self._custom_field = field
        #: Called as ``on_physics(sim)`` every MOVE_CHECK_S of physics inside an iteration (viewers).
        self.on_physics: Callable[[MissionRun], None] | None = None
        self.reset(seed)

    # --- set-up -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Start over (with a new seed if given); picks up changes made to ``self.mission``."""
        m = self.mission
        self.seed = m.seed if seed is None else int(seed)
        rng_place, rng_sense, rng_comms, rng_loc = run_streams(self.seed)
        # The run's seed also seeds a field that draws its own scenario (fire, sea scene).
        self.field = self._custom_field if self._custom_field is not None else build_field(replace(m, seed=self.seed))
        self.sphere = Sphere(m.arena.radius) if m.arena.shape == "sphere" else None
        v = m.vehicles
        self.kind = v.type
        self._spec = kind_spec(v.type)
        n = v.count
        self.offset = world_offset(m)  # where the mission frame's origin sits in the centred MuJoCo world
        start = initial_positions(m, rng_place)  # (N, 3) mission frame
        self.world = run_world(m, start, self._marker_specs(0.0) if self._spec.physics else (), seed=self.seed)
        self.iteration = 0
        self.records: list[IterationRecord] = []
        #: per record: its working robots scored against its sources (None without sources)
        self.scores: list[scoring.FrameScore | None] = []
        self._entered = np.zeros(v.count, dtype=bool)  # (N,) each robot within a source's radius yet
        self._distance = scoring.mission_distance(self.sphere)
        self.fitness = np.zeros(n)
        self.lmates = np.arange(n)
        self.alive = np.ones(n, dtype=bool)
        self.sensors = Sensors(self.field, m.sensing, n, rng_sense)
        self.planner = mission_planner(m, rng_comms)
        self.goals = None  # (N, 3) where the planner last sent the robots, mission frame
        self._faults_done = [False] * len(m.faults)
        if self._spec.flies:
            self._take_off()
        self.loc = Localisation(
            m.sensing if self._spec.physics else replace(m.sensing, position="truth"), self.positions(), rng_loc
        )
        self.wall_s = 0.0
        self._started = time.perf_counter()
        self._update_sources()

    def _marker_specs(self, t):
        """(world position, rgba, radius) of every source marker at ``t``."""
        peaks = self.field.peaks(t)
        if peaks is None:
            return []
        cfgs = getattr(self.field, "source_cfgs", None)
        centers_at = getattr(self.field, "centers", None)  # fixed markers of a field whose peaks come and go
        centers = centers_at(t) if centers_at is not None else peaks
        out = []
        size = 0.04 * float(max(self.mission.arena.size))
        for k, c in enumerate(np.atleast_2d(centers)):
            p = np.zeros(3)
            p[: min(3, len(c))] = c[:3]
            rgba = cfgs[k].rgba if cfgs else (1.0, 0.85, 0.2, 1.0)
            out.append((p - self.offset, rgba, size))
        return out

    def _take_off(self) -> None:
        """Lift a flying swarm to ``vehicles.altitude`` (for at most 20 s) before the first iteration."""
        w = self.world
        assert isinstance(w, World)  # the kinds that fly have physics
        w.takeoff(self.mission.vehicles.altitude)
        for _ in range(int(20.0 / MOVE_CHECK_S)):
            w.step(max(1, int(MOVE_CHECK_S / w.dt)))
            if w.arrived(0.3).all():
                break

    # --- state ------------------------------------------------------------------------------
    @property
    def uv(self) -> np.ndarray:
        return self.planner.state.uv

    @property
    def channel(self) -> Channel:
        """The robots' radio."""
        radio = self.planner.radio
        assert isinstance(radio, Channel)  # a mission's planner always has its radio (mission_planner)
        return radio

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
        """One iteration of the whole swarm, physics included: :meth:`sense`, the planner, :meth:`finish`."""
        true, fitness = self.sense()
        plan = self.planner.plan(self.loc.estimates, fitness, self.alive, true)
        return self.finish(true, fitness, plan)

    def sense(self) -> tuple[np.ndarray, np.ndarray]:
        """An iteration's first half: faults, the sensing scan, every robot's reading where it truly
        is. ``(true positions (N, 3), readings (N,))``; the planner sees only the readings and
        ``loc.estimates``."""
        self._started = time.perf_counter()
        m = self.mission
        w = self.world
        self._apply_faults()
        if m.bmo.sense_time_s > 0 and self._spec.physics:
            w.step(int(round(m.bmo.sense_time_s / w.dt)))
        t = self.time
        self._update_sources()
        true = self.positions()
        return true, self.sensors.read(true, w.yaws(), t, w, self.offset)

    def finish(
        self, true: np.ndarray, fitness: np.ndarray, plan, moving: np.ndarray | None = None, duration_s=None
    ) -> IterationRecord:
        """An iteration's second half: the robots fly ``plan`` from where they truly are (``true``,
        from :meth:`sense`); its record and score. ``moving`` (N,) the robots whose arrival ends the
        move (default: those not their own l-mate); ``duration_s``: move for exactly that long instead."""
        self.fitness, self.lmates = fitness, plan.lmates
        self._move(true, plan, moving, duration_s)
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
        score = None
        if rec.sources is not None:
            score = self._score(rec.positions[rec.alive], rec.sources, self._entered[rec.alive])
            self._entered[rec.alive] = score.entered
        self.scores.append(score)
        self.wall_s += time.perf_counter() - self._started
        return rec

    def _peaks_now(self):
        p = self.field.peaks(self.time)
        if p is None:
            return None
        p = np.asarray(p, dtype=float)
        return np.zeros((0, self.field.dim)) if p.size == 0 else p.reshape(len(p), -1)

    def _move(self, true: np.ndarray, plan, moving=None, duration_s=None) -> None:
        """Drive every robot by its planned move from where it truly is; wait until they arrive (or
        ``duration_s`` of physics)."""
        m = self.mission
        w = self.world
        if moving is None:
            moving = plan.lmates != np.arange(len(plan.lmates))
        self.goals = self.planner.goals(true, plan, m.vehicles.altitude if self._spec.flies else None)
        w.set_targets(self.goals - self.offset)
        tol = max(0.01, 0.25 * m.bmo.step_size)
        checks = max(1, int(round(MOVE_CHECK_S / w.dt)))
        limit = m.bmo.move_timeout_s if duration_s is None else duration_s
        for _ in range(max(1, int(np.ceil(limit / MOVE_CHECK_S)))):
            w.step(checks)
            if self.on_physics is not None:
                self.on_physics(self)
            if duration_s is None and w.arrived(tol)[self.alive & moving].all():
                break

    # --- metrics ----------------------------------------------------------------------------
    def metrics(self) -> dict:
        """Sources detected, robots within the detection radius of each, collisions, tracking error."""
        pos = self.positions()
        out = {
            "sources": [],
            "collisions": int(getattr(self.world, "collision_events", 0)),
            "min_separation_m": _finite_or_none(getattr(self.world, "min_distance", None)),
        }
        sources = self._peaks_now()
        if sources is not None:
            out.update(self._source_metrics(pos[self.alive], sources))
        hook = getattr(self.field, "mission_metrics", None)
        if hook is not None:  # application fields add their own figures (fire, ships, seismic)
            out.update(hook(self.records, pos, self.alive, self.mission.success.detection_radius))
        charge = getattr(self.world, "battery_charge", lambda: None)()
        if charge is not None:  # only with [physics.battery]: the summaries of other missions stay as they were
            out["battery_charge"] = {"min": round(float(charge.min()), 4), "mean": round(float(charge.mean()), 4)}
        out["messages"] = {"sent": self.channel.sent, "delivered": self.channel.delivered}
        out["robots_alive"] = int(self.alive.sum())
        return out

    def _score(self, working: np.ndarray, sources: np.ndarray, entered: np.ndarray) -> scoring.FrameScore:
        s = self.mission.success
        return scoring.score_frame(
            working, sources, s.detection_radius, s.sources_detected, s.robots, self._distance, entered
        )

    def _source_metrics(self, working: np.ndarray, sources: np.ndarray) -> dict:
        """The figures of the sources now (``working``: the working robots' positions) and over the
        iterations so far with a source: first detections, when the success test first held, the
        tracking error and the robots' distance to the nearest source (iterations with a working robot)."""
        now = self._score(working, sources, self._entered[self.alive])
        scored = [(r, sc) for r, sc in zip(self.records, self.scores, strict=True) if sc is not None]
        first = scoring.first_capture([round(r.t, 3) for r, _ in scored], [sc.detected for _, sc in scored])
        cfgs = getattr(self.field, "source_cfgs", None)
        out: dict = {
            "sources": [
                {
                    "name": (cfgs[k].name if cfgs and cfgs[k].name else f"source {k}"),
                    "position": [round(float(v), 4) for v in sources[k]],
                    "robots_within": int(now.robots_within[k]),
                    "detected": bool(now.detected[k]),
                    "first_detection_s": first.get(k),
                }
                for k in range(len(sources))
            ],
            "sources_detected": int(now.detected.sum()),
            "success": now.success,
        }
        held = ((round(r.t, 3), r.iteration) for r, sc in scored if sc.success)
        out["converged_s"], out["converged_iteration"] = next(held, (None, None))
        tracking = [sc.tracking_error for _, sc in scored if sc.tracking_error is not None]
        nearest = [sc.robot_distance for _, sc in scored if sc.robot_distance is not None]
        if tracking:
            out["tracking_error_m"] = _series_summary(tracking, with_max=True)
            out["robot_distance_m"] = _series_summary(nearest)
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
    mission: Mission,
    seed: int | None = None,
    iterations: int | None = None,
    field: Field | None = None,
    progress=None,
) -> MissionRun:
    """Run ``mission`` to its end (or ``iterations``); returns the finished :class:`MissionRun`."""
    if iterations is not None:
        mission = replace(mission, iterations=int(iterations))
    sim = MissionRun(mission, seed=seed, field=field)
    while not sim.done:
        sim.step_iteration()
        if progress is not None:
            progress.update(sim.iteration)
    return sim


#: The earlier name of :class:`MissionRun` (``bmo3d.Simulation``), kept for scripts written against it.
Simulation = MissionRun
