"""Run BMO (or GSO) alone on a named field and measure it: the engine behind ``bmo3d optimize``."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from bmo3d.algorithm import scoring
from bmo3d.algorithm.swarm import BMOCfg, Swarm
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Sphere
from bmo3d.fields.registry import get_entry, get_field

if TYPE_CHECKING:
    from bmo3d.algorithm.gso import GSOSwarm


@dataclass
class OptimizeResult:
    """The ``bmo3d optimize --json`` summary and the swarm at the end of the run."""

    summary: dict
    swarm: Swarm | GSOSwarm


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
    """A BMO swarm (parameters ``bmo``) or a GSO swarm (step ``gso_step``, its own default when None)."""
    if algorithm == "bmo":
        return Swarm(field, agents, bmo, space=space, seed=seed, record=record)
    if algorithm == "gso":
        from bmo3d.algorithm.gso import GSOCfg, GSOSwarm
        from bmo3d.core.spaces import Box

        box = space if space is not None else Box(*field.bounds)
        cfg = GSOCfg.for_space(box) if gso_step is None else GSOCfg(step_size=gso_step)
        return GSOSwarm(field, agents, cfg, space=space, seed=seed, record=record)
    raise BmoInputError(f"--algorithm: expected 'bmo' or 'gso', got {algorithm!r}")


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
    step = swarm.cfg.step_size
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
