"""Run a planner (BMO, GSO, PSO, a plugin's) alone on a named field and measure it: the engine behind
``bmo3d optimize``."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bmo3d.algorithm import registry, scoring
from bmo3d.algorithm.swarm import BMOCfg, History, IterativeSwarm, Swarm
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Sphere
from bmo3d.fields.registry import get_entry, get_field

if TYPE_CHECKING:
    from bmo3d.algorithm.gso import GSOSwarm


@dataclass
class OptimizeResult:
    """The ``bmo3d optimize --json`` summary and the swarm at the end of the run."""

    summary: dict
    swarm: Swarm | GSOSwarm | PlannerSwarm


class PlannerSwarm(IterativeSwarm):
    """Any :class:`~bmo3d.algorithm.protocol.Planner` on a field: each step senses the field at the
    agents' positions and plans with no radio (global sharing); agents go to their targets.
    ``history.uv`` is the planner's signal (``state.uv``)."""

    def __init__(self, field, n: int, name: str, config=None, *, bmo: BMOCfg, space=None, seed=0, record=False, dt=1.0):
        """``config``: the planner's own config (None: its defaults); ``bmo``: BMO's parameters, whose
        ``step_size`` is every planner's host step."""
        self._place(field, n, space, seed, None, dt)
        self.algorithm = registry.make_planner(
            name, config, space=self.space, dim=self.space.dim, n=n, rng=self.rng, step_size=bmo.step_size, bmo=bmo
        )
        self.cfg = getattr(self.algorithm, "cfg", config)
        self.fitness = np.full(n, np.nan)
        self.lmates = np.arange(n)
        self.iteration = 0
        self.alive = np.ones(n, dtype=bool)
        self.history = History() if record else None
        if self.history is not None:
            self.history.positions.append(self.positions.copy())

    @property
    def uv(self) -> np.ndarray:
        return self.algorithm.state.uv

    def step(self) -> None:
        t = self.t
        plan = self.algorithm.plan(self.positions, self.field.value(self.positions, t), self.alive, None)
        self.fitness, self.lmates = plan.fitness, plan.lmates
        if self.history is not None:
            self.history.record(t, self.uv, self.fitness, self.lmates, plan.targets)
        self.positions = plan.targets
        self.iteration += 1


#: The BMO parameters ``optimize`` takes as keywords: the fields of the one :class:`BMOCfg`.
BMO_KEYS = tuple(f.name for f in dataclasses.fields(BMOCfg))


def make_swarm(
    algorithm: str,
    field,
    agents: int,
    *,
    bmo: BMOCfg,
    seed: int,
    space=None,
    record: bool = False,
    gso_step: float | None = None,
):
    """The swarm of the planner ``algorithm`` (:mod:`bmo3d.algorithm.registry`): BMO with parameters
    ``bmo``, GSO with step ``gso_step`` (K&G's scaled to the space when None), any other planner with
    its defaults and ``bmo.step_size`` as its step. BMO and GSO keep their own swarms (the same plans
    as :class:`PlannerSwarm` would make, tested)."""
    if algorithm == "bmo":
        return Swarm(field, agents, bmo, space=space, seed=seed, record=record)
    if algorithm == "gso":
        from bmo3d.algorithm.gso import GSOCfg, GSOSwarm
        from bmo3d.core.spaces import Box

        box = space if space is not None else Box(*field.bounds)
        cfg = GSOCfg.for_space(box) if gso_step is None else GSOCfg(step_size=gso_step)
        return GSOSwarm(field, agents, cfg, space=space, seed=seed, record=record)
    try:
        registry.planner_class(algorithm)
    except BmoInputError as exc:
        raise BmoInputError(f"--algorithm: {str(exc).removeprefix('name: ')}") from None
    return PlannerSwarm(field, agents, algorithm, bmo=bmo, space=space, seed=seed, record=record)


def optimize(
    field_name: str,
    *,
    agents: int = 50,
    iterations: int = 500,
    dim: int | None = None,
    seed: int = 0,
    algorithm: str = "bmo",
    capture_radius: float | None = None,
    record: bool = False,
    progress=None,
    bmo: BMOCfg | None = None,
    **bmo_params,
) -> OptimizeResult:
    """Run ``iterations`` of ``algorithm`` on the field ``field_name`` and measure the peaks captured.

    The BMO parameters are ``bmo`` or keywords named as :class:`BMOCfg`'s fields (``b1=0.5``);
    ``step_size`` defaults to the field's own. For GSO only ``step_size`` applies.
    """
    entry = get_entry(field_name)
    field = get_field(field_name, dim)
    if not (isinstance(agents, int) and agents >= 2):
        raise BmoInputError(f"--agents: expected an integer >= 2, got {agents}")
    if not (isinstance(iterations, int) and iterations >= 0):
        raise BmoInputError(f"--iterations: expected an integer >= 0, got {iterations}")
    unknown = sorted(set(bmo_params) - set(BMO_KEYS))
    if unknown:
        raise BmoInputError(f"{unknown[0]}: not a parameter of optimize; BMO's are {', '.join(BMO_KEYS)}")
    given = {k: v for k, v in bmo_params.items() if v is not None}
    gso_step = given.get("step_size")
    if bmo is None:
        bmo = BMOCfg(**{"step_size": entry.step_size, **given})
    elif given:
        bmo = dataclasses.replace(bmo, **given)
    radius = entry.capture_radius if capture_radius is None else capture_radius
    space = Sphere(1.0) if entry.space == "sphere" else None
    distance = space.distance if space is not None else scoring.euclidean
    swarm = make_swarm(algorithm, field, agents, bmo=bmo, seed=seed, space=space, record=record, gso_step=gso_step)

    first_all = None
    start = time.perf_counter()

    def watch(s):
        nonlocal first_all
        peaks = field.peaks(s.t)
        if (
            first_all is None
            and peaks is not None
            and scoring.peaks_captured(s.positions, peaks, radius, distance).all()
        ):
            first_all = s.iteration
        if progress is not None:
            progress.update(s.iteration)

    swarm.run(iterations, callback=watch)
    step = getattr(swarm.cfg, "step_size", None)
    wall = time.perf_counter() - start
    peaks = field.peaks(swarm.t)
    summary = {
        "field": field_name,
        "algorithm": algorithm,
        "agents": agents,
        "iterations": iterations,
        "dim": field.dim,
        "seed": seed,
        "step_size": step,
        "adaptive_step": bmo.adaptive_step if algorithm == "bmo" else False,
        "variant": bmo.variant if algorithm == "bmo" else None,
        "capture_radius": radius,
        "peaks_total": 0 if peaks is None else int(len(peaks)),
        "peaks_captured": None,
        "iterations_to_capture_all": first_all,
        "mean_distance_to_peak": None,
        "agents_per_peak": None,
        "peak_ratio": None,
        "wall_s": round(wall, 4),
    }
    if algorithm == "bmo":
        summary.update(b1=bmo.b1, b2=bmo.b2)
    if peaks is not None:
        score = scoring.score_frame(swarm.positions, peaks, radius, distance=distance)
        summary["peaks_captured"] = int(score.detected.sum())
        summary["agents_per_peak"] = score.robots_within.tolist()
        summary["mean_distance_to_peak"] = score.robot_distance
        if len(peaks):  # CEC's peak ratio: a Bfly within the capture radius, its reading within each accuracy
            here = field.value(swarm.positions, swarm.t)
            summary["peak_ratio"] = scoring.peak_ratio(
                swarm.positions, here, peaks, field.value(peaks, swarm.t), radius, distance=distance
            )
    return OptimizeResult(summary, swarm)
