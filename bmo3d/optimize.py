"""Run BMO (or GSO) alone on a named field and measure it: the engine behind ``bmo3d optimize``."""

from __future__ import annotations

import time
from dataclasses import dataclass


from bmo3d import metrics
from bmo3d.errors import BmoInputError
from bmo3d.fields.registry import get_entry, get_field
from bmo3d.geometry import Sphere
from bmo3d.swarm import BMOConfig, Swarm


@dataclass
class OptimizeResult:
    summary: dict
    swarm: object


def make_swarm(algorithm: str, field, agents: int, *, step_size: float, b1: float, b2: float, seed: int,
               adaptive_step: bool, space=None, record: bool = False):
    """A BMO or GSO swarm on ``field`` with the given parameters."""
    if algorithm == "bmo":
        cfg = BMOConfig(b1=b1, b2=b2, step_size=step_size, adaptive_step=adaptive_step)
        return Swarm(field, agents, cfg, space=space, seed=seed, record=record)
    if algorithm == "gso":
        from bmo3d.geometry import Box
        from bmo3d.gso import GSOConfig, GSOSwarm

        box = space if space is not None else Box(*field.bounds)
        cfg = GSOConfig.for_space(box) if step_size is None else GSOConfig(step_size=step_size)
        return GSOSwarm(field, agents, cfg, space=space, seed=seed, record=record)
    raise BmoInputError(f"--algorithm: expected 'bmo' or 'gso', got {algorithm!r}")


def optimize(field_name: str, *, agents: int = 50, iterations: int = 500, step_size: float | None = None,
             b1: float = 0.3, b2: float = 25.0, dim: int | None = None, seed: int = 0, algorithm: str = "bmo",
             adaptive_step: bool = False, capture_radius: float | None = None, record: bool = False,
             progress=None) -> OptimizeResult:
    """Run ``iterations`` of ``algorithm`` on the field ``field_name`` and measure the peaks captured."""
    entry = get_entry(field_name)
    field = get_field(field_name, dim)
    if not (isinstance(agents, int) and agents >= 2):
        raise BmoInputError(f"--agents: expected an integer >= 2, got {agents}")
    if not (isinstance(iterations, int) and iterations >= 0):
        raise BmoInputError(f"--iterations: expected an integer >= 0, got {iterations}")
    step = entry.step_size if step_size is None else step_size
    if algorithm == "gso" and step_size is None:
        step = None  # GSO's own default: 0.03 on the 6-wide 3-peaks domain, scaled with the domain
    if step is not None and not step > 0:
        raise BmoInputError(f"--step-size: expected a number > 0, got {step}")
    radius = entry.capture_radius if capture_radius is None else capture_radius
    space = Sphere(1.0) if entry.space == "sphere" else None
    distance = space.distance if space is not None else metrics._euclid
    swarm = make_swarm(algorithm, field, agents, step_size=step, b1=b1, b2=b2, seed=seed,
                       adaptive_step=adaptive_step, space=space, record=record)

    first_all = None
    start = time.perf_counter()

    def watch(s):
        nonlocal first_all
        peaks = field.peaks(s.t)
        if first_all is None and peaks is not None and metrics.peaks_captured(s.positions, peaks, radius, distance).all():
            first_all = s.iteration
        if progress is not None:
            progress.update(s.iteration)

    swarm.run(iterations, callback=watch)
    step = swarm.config.step_size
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
        "adaptive_step": adaptive_step,
        "capture_radius": radius,
        "peaks_total": 0 if peaks is None else int(len(peaks)),
        "peaks_captured": None,
        "iterations_to_capture_all": first_all,
        "mean_distance_to_peak": None,
        "agents_per_peak": None,
        "wall_s": round(wall, 4),
    }
    if algorithm == "bmo":
        summary.update(b1=b1, b2=b2)
    if peaks is not None:
        per = metrics.agents_per_peak(swarm.positions, peaks, radius, distance)
        summary["peaks_captured"] = int((per > 0).sum())
        summary["agents_per_peak"] = per.tolist()
        summary["mean_distance_to_peak"] = metrics.mean_distance_to_nearest_peak(swarm.positions, peaks, distance)
    return OptimizeResult(summary, swarm)
