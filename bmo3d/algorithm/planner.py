"""The one BMO planner: sense -> update UV -> share -> choose l-mates -> step -> targets.

:func:`iterate` is one BMO iteration as a pure function of arrays; every caller runs it, so the
swarm of ``bmo3d optimize`` (:class:`bmo3d.algorithm.swarm.Swarm`), the robots of ``bmo3d run``
(:class:`bmo3d.mission.run.MissionRun`), the vehicles of ``bmo3d bridge`` and the ship detector
plan with the same code. :class:`MissionPlanner` is its small stateful shell for a mission's
robots: the BMO state and the radio that shares UV between them.

Sharing (phase 2 and 3) is one of:

- global (the paper): every Bfly hears every other;
- within ``BMOCfg.comm_range``: a Bfly hears the Bflies within that distance;
- through a radio (anything with :meth:`bmo3d.sim.comms.Channel.broadcast`): two broadcast rounds,
  positions first (each robot's ``S_j`` needs its neighbours' positions), then UV, fitness and
  ``S_j``; a robot chooses only among the messages that reached it (range, loss, latency).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bmo3d.algorithm import bmo, niching
from bmo3d.algorithm.plan import Plan, PlanState, adapt_steps
from bmo3d.algorithm.protocol import Planner, Radio, bind
from bmo3d.core.errors import BmoInputError


@dataclass(frozen=True)
class BMOCfg:
    """BMO parameters, declared once for every caller. Defaults are those the authors' group used on
    the 3-peaks benchmark.

    Attributes:
        b1: UV memory, ``0 <= b1 <= 1`` (0.3).
        b2: weight of the current fitness, ``> 1`` (25).
        uv0: every Bfly's initial UV (10).
        step_size: ``Bs``, the step toward the l-mate, in field units (0.005 on ``[-3, 3]^2``).
        comm_range: a Bfly hears (and shares UV with) only Bflies within this distance; ``None``
            is the paper's global communication. Robots use their radio instead (mission ``comms``).
        adaptive_step: shrink a Bfly's step when it is its own l-mate or reverses direction.
        step_shrink, step_grow: factors applied per iteration when adaptive (0.7, 1.5: tuned in
            docs/adaptive_step.md; growth lets a step that shrank after an early turn recover).
        min_step: the floor of the adaptive step (``step_size / 20`` when ``None``).
        variant: ``"paper"`` (the paper's rule, the default) or ``"niching"`` (:mod:`bmo3d.algorithm.niching`:
            niches, polish, quota and release; docs/niching.md). The fields below are the variant's.
        niche_radius: a Bfly chooses its l-mate among the Bflies within this distance; ``None``:
            ``niche_fraction`` of the space's extent (its largest side).
        niche_fraction: see ``niche_radius`` (0.025).
        niche_adapt: each Bfly adapts its own niche radius from its readings, starting at the niche
            radius: wider while it hears nobody, narrower when a step toward its l-mate read lower (a
            valley between them). ``None`` (the default): adapt when ``niche_radius`` is not given (a
            radius set in a mission is kept as set).
        polish: a Bfly that is its own l-mate hill-climbs on its own readings (true).
        probe_grow, probe_shrink: its probe step's factors after a better or a worse reading (1.5, 0.7).
        probe_min: the floor of the probe step (``step_size / 100`` when ``None``).
        quota: Bflies kept per marked source; the others are released to unexplored space (4; 0: off).
        settle_iterations: iterations as its own l-mate after which a Bfly marks a source (20).
        niche_seed: seed of the variant's probe directions and release points (0).
        archive: a Bfly whose probe has shrunk to its floor files its home (place and reading) in
            the archive of settled sources and restarts away from every archived one; Bflies that
            climb toward an archived source with a worse reading are released too (false: Bflies
            stay on their sources, as robots should; true where sources outnumber the Bflies).
        polish_tol: with the archive, a settled Bfly is also filed when its probe's last gain in
            reading, shrunk by ``probe_shrink`` after each failure, is below this (``None``: only
            when its probe reaches its floor). The accuracy a run needs, in reading units.
        probe_start: the probe step a Bfly starts polishing with, and the most its probe may grow to
            (``None``: its step, growing to ``max(step_size, niche radius / 2)``). A large start
            searches the coarse shape of the field around a restart before the fine one.
        restart_candidates: random points drawn for a released or restarting Bfly, which goes to the
            one farthest from the sources it knows of (16; fewer: restarts closer to uniform).
        probe_shape: ``"isotropic"`` (the default: a probe in a random direction) or ``"cma"``: each
            polishing Bfly adapts its own probe covariance from its successful probes, the
            (1+1)-Cholesky-CMA-ES rule (:mod:`bmo3d.algorithm.local_search`); ``"cma-path"`` learns
            from the evolution path of its successes instead; ``"cma-active"`` also shrinks the
            directions of its failed probes.
        probe_jumps: the share of a polishing Bfly's probes drawn at a length log-uniform between its
            probe and the most its probe may grow to (``None``: none); a jump that reads better sets
            the probe to its length. Escapes the local peaks of a rugged peak at every scale.
        polish_gap: with the archive, a settled Bfly is also filed when its probe's last gain in
            reading is below this share of how far its home reads below the best filed source
            (``None``: no such rule): a lower peak than one already filed is not polished on to
            ``polish_tol``, so the budget goes to more restarts (many local peaks, few global ones).
    """

    b1: float = 0.3
    b2: float = 25.0
    uv0: float = 10.0
    step_size: float = 0.005
    comm_range: float | None = None
    adaptive_step: bool = False
    step_shrink: float = 0.7
    step_grow: float = 1.5
    min_step: float | None = None
    variant: str = "paper"
    niche_radius: float | None = None
    niche_fraction: float = 0.025
    niche_adapt: bool | None = None
    polish: bool = True
    probe_grow: float = 1.5
    probe_shrink: float = 0.7
    probe_min: float | None = None
    quota: int = 4
    settle_iterations: int = 20
    niche_seed: int = 0
    archive: bool = False
    polish_tol: float | None = None
    probe_start: float | None = None
    restart_candidates: int = 16
    probe_shape: str = "isotropic"
    probe_jumps: float | None = None
    polish_gap: float | None = None

    def __post_init__(self):
        def need(ok, key, expected, got):
            if not ok:
                raise BmoInputError(f"{key}: expected {expected}, got {got!r}")

        finite = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)  # noqa: E731
        need(finite(self.b1) and 0.0 <= self.b1 <= 1.0, "b1", "a number in [0, 1]", self.b1)
        need(finite(self.b2) and self.b2 > 1.0, "b2", "a finite number > 1", self.b2)
        need(finite(self.uv0) and self.uv0 >= 0.0, "uv0", "a finite number >= 0", self.uv0)
        need(finite(self.step_size) and self.step_size > 0, "step_size", "a finite number > 0", self.step_size)
        need(
            self.comm_range is None or (finite(self.comm_range) and self.comm_range > 0),
            "comm_range",
            "a finite number > 0",
            self.comm_range,
        )
        need(isinstance(self.adaptive_step, bool), "adaptive_step", "true or false", self.adaptive_step)
        need(
            finite(self.step_shrink) and 0 < self.step_shrink <= 1,
            "step_shrink",
            "a number in (0, 1]",
            self.step_shrink,
        )
        need(finite(self.step_grow) and self.step_grow >= 1, "step_grow", "a finite number >= 1", self.step_grow)
        need(
            self.min_step is None or (finite(self.min_step) and 0 < self.min_step <= self.step_size),
            "min_step",
            "a number in (0, step_size]",
            self.min_step,
        )
        integer = lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool)  # noqa: E731
        need(self.variant in _VARIANTS, "variant", f"one of {', '.join(map(repr, _VARIANTS))}", self.variant)
        need(
            self.niche_radius is None or (finite(self.niche_radius) and self.niche_radius > 0),
            "niche_radius",
            "a finite number > 0",
            self.niche_radius,
        )
        need(
            finite(self.niche_fraction) and 0 < self.niche_fraction <= 1,
            "niche_fraction",
            "a number in (0, 1]",
            self.niche_fraction,
        )
        need(
            self.niche_adapt is None or isinstance(self.niche_adapt, bool),
            "niche_adapt",
            "true or false",
            self.niche_adapt,
        )
        need(isinstance(self.polish, bool), "polish", "true or false", self.polish)
        need(finite(self.probe_grow) and self.probe_grow >= 1, "probe_grow", "a finite number >= 1", self.probe_grow)
        need(
            finite(self.probe_shrink) and 0 < self.probe_shrink <= 1,
            "probe_shrink",
            "a number in (0, 1]",
            self.probe_shrink,
        )
        need(
            self.probe_min is None or (finite(self.probe_min) and 0 < self.probe_min <= self.step_size),
            "probe_min",
            "a number in (0, step_size]",
            self.probe_min,
        )
        need(integer(self.quota) and self.quota >= 0, "quota", "an integer >= 0", self.quota)
        need(
            integer(self.settle_iterations) and self.settle_iterations >= 1,
            "settle_iterations",
            "an integer >= 1",
            self.settle_iterations,
        )
        need(integer(self.niche_seed) and self.niche_seed >= 0, "niche_seed", "an integer >= 0", self.niche_seed)
        need(isinstance(self.archive, bool), "archive", "true or false", self.archive)
        need(
            self.polish_tol is None or (finite(self.polish_tol) and self.polish_tol > 0),
            "polish_tol",
            "a finite number > 0",
            self.polish_tol,
        )
        need(
            self.probe_start is None or (finite(self.probe_start) and self.probe_start > 0),
            "probe_start",
            "a finite number > 0",
            self.probe_start,
        )
        need(
            integer(self.restart_candidates) and self.restart_candidates >= 1,
            "restart_candidates",
            "an integer >= 1",
            self.restart_candidates,
        )
        need(
            self.probe_shape in PROBE_SHAPES,
            "probe_shape",
            f"one of {', '.join(map(repr, PROBE_SHAPES))}",
            self.probe_shape,
        )
        need(
            self.probe_jumps is None or (finite(self.probe_jumps) and 0 < self.probe_jumps < 1),
            "probe_jumps",
            "a number in (0, 1)",
            self.probe_jumps,
        )
        need(
            self.polish_gap is None or (finite(self.polish_gap) and self.polish_gap > 0),
            "polish_gap",
            "a finite number > 0",
            self.polish_gap,
        )

    @property
    def step_floor(self) -> float:
        return self.min_step if self.min_step is not None else self.step_size / 20

    @property
    def adapts_niches(self) -> bool:
        """Whether each Bfly adapts its niche radius (``niche_adapt``, by default when no radius is set)."""
        return self.niche_radius is None if self.niche_adapt is None else self.niche_adapt

    @property
    def probe_floor(self) -> float:
        return self.probe_min if self.probe_min is not None else self.step_size / 100


def _choose_direct(radius: float | None, uv, fitness, positions, alive) -> tuple[np.ndarray, np.ndarray]:
    """l-mates and their positions with global or in-range (``radius``) sharing among the ``alive`` Bflies."""
    n = len(uv)
    lmates = np.arange(n)
    live = np.flatnonzero(alive)
    if len(live) >= 2:
        sub = bmo.select_lmates(uv[live], fitness[live], positions[live], radius=radius)
        lmates[live] = live[sub]
    return lmates, positions[lmates]


def _choose_received(radio: Radio, uv, fitness, positions, alive) -> tuple[np.ndarray, np.ndarray]:
    """l-mates chosen from the messages each robot received, and the mates' positions as received.

    A radio that can say who hears whom (``links``: nothing lost or late, so every message holds
    what its sender has now) needs no (N, N) table: the choice runs on its neighbour lists, or on
    everyone working when it has no range, with the same l-mates."""
    n = len(uv)
    ask = getattr(radio, "links", None)  # optional: a Radio need not know who hears whom
    links = ask(alive, rounds=2) if ask is not None else None
    if links is not None:
        if links.indptr is None:
            return _choose_direct(None, uv, fitness, positions, alive)
        lmates = bmo.select_lmates_listed(uv, fitness, positions, links.indptr, links.indices)
        lmates = np.where(alive, lmates, np.arange(n))
        return lmates, positions[lmates]
    beacon = radio.broadcast(alive, "beacon", pos=positions)
    norms = bmo.received_share_normalisers(positions, beacon["pos"][0], beacon.valid)
    inbox = radio.broadcast(alive, "uv", pos=positions, uv=uv, fit=fitness, norm=norms)
    rx_pos = inbox["pos"][0]
    lmates = bmo.select_lmates_received(
        uv, fitness, positions, inbox["uv"][0], inbox["fit"][0], rx_pos, inbox["norm"][0], inbox.valid
    )
    lmates = np.where(alive, lmates, np.arange(n))
    own = lmates == np.arange(n)
    mates = np.where(own[:, None], positions, rx_pos[lmates])
    return lmates, mates


def iterate(
    cfg: BMOCfg,
    space,
    state: PlanState,
    positions: np.ndarray,
    fitness: np.ndarray,
    *,
    alive: np.ndarray | None = None,
    radio=None,
    radio_positions: np.ndarray | None = None,
) -> Plan:
    """One BMO iteration (pure but for the radio's own randomness).

    Args:
        cfg: the BMO parameters.
        space: where the Bflies live (:class:`bmo3d.core.spaces.Box`, ``Disc`` or ``Sphere``): it takes
            the step (straight or geodesic) and keeps targets inside.
        state: UV, step sizes and last moves from the previous iteration.
        positions: (N, D) where each Bfly believes it is.
        fitness: (N,) what each Bfly sensed there.
        alive: (N,) bool; a Bfly that is not alive keeps its UV, sends nothing and stays.
        radio: share through this channel (see the module docstring), or a
            :class:`~bmo3d.algorithm.protocol.Radio` already bound to true positions; ``None`` shares
            globally or within ``cfg.comm_range``.
        radio_positions: (N, D') true positions for a channel's range test (default ``positions``).
    """
    positions = np.asarray(positions, dtype=float)
    fitness = np.asarray(fitness, dtype=float)
    n = positions.shape[0]
    alive = np.ones(n, dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
    uv = np.where(alive, bmo.update_uv(state.uv, fitness, cfg.b1, cfg.b2), state.uv)
    link = bind(radio, positions if radio_positions is None else radio_positions)
    return _VARIANTS[cfg.variant](cfg, space, state, positions, fitness, uv, alive, link)


def _iterate_paper(cfg: BMOCfg, space, state: PlanState, positions, fitness, uv, alive, radio: Radio | None) -> Plan:
    """The paper's BMO (``variant = "paper"``): l-mates from the shared UV, one step toward them."""
    n = positions.shape[0]
    if radio is None:
        lmates, mates = _choose_direct(cfg.comm_range, uv, fitness, positions, alive)
    else:
        lmates, mates = _choose_received(radio, uv, fitness, positions, alive)
    targets = space.toward(positions, mates, state.steps)
    moves = targets - positions
    steps = state.steps
    if cfg.adaptive_step:
        steps = adapt_steps(steps, lmates == np.arange(n), state.last_move, moves, cfg)
    return Plan(PlanState(uv, steps, moves), fitness, lmates, targets, moves, mates)


class BMOPlanner:
    """The paper's BMO (or the variant ``config.variant`` names) as a
    :class:`~bmo3d.algorithm.protocol.Planner`: one :func:`iterate` per call. Its parameters are a
    mission's ``[bmo]`` table."""

    Config = BMOCfg
    #: Its parameters are the mission's [bmo] table (its [planner] table names it and holds no more).
    uses_bmo_table = True

    def __init__(self, config: BMOCfg, *, space, dim: int, n: int, rng=None, step_size: float | None = None):
        self.cfg, self.space = config, space
        self.state = PlanState.initial(n, dim, config)

    def plan(self, estimates, fitness, alive, radio: Radio | None) -> Plan:
        plan = iterate(self.cfg, self.space, self.state, estimates, fitness, alive=alive, radio=radio)
        self.state = plan.state
        return plan


class NichingPlanner(BMOPlanner):
    """BMO's niching variant (:mod:`bmo3d.algorithm.niching`), whatever ``[bmo] variant`` says."""

    def __init__(self, config: BMOCfg, **kwargs):
        super().__init__(replace(config, variant="niching"), **kwargs)


class MissionPlanner:
    """The planner of a mission's robots: an algorithm (any :class:`~bmo3d.algorithm.protocol.Planner`;
    a :class:`BMOCfg` is the paper's BMO) and the radio, one plan per call.

    The simulator and the bridge each hold one, built by
    :func:`bmo3d.mission.world.mission_planner`; fed the same positions and readings they give the
    same targets.
    """

    def __init__(self, algorithm: BMOCfg | Planner, space, dim: int, n: int, radio=None):
        if isinstance(algorithm, BMOCfg):
            algorithm = BMOPlanner(algorithm, space=space, dim=dim, n=n)
        self.algorithm, self.space, self.dim, self.radio = algorithm, space, dim, radio

    @property
    def state(self) -> PlanState:
        """The algorithm's state; ``state.uv`` (N,) is each robot's signal (UV, luciferin, best reading)."""
        return self.algorithm.state

    def plan(
        self,
        estimates: np.ndarray,
        fitness: np.ndarray,
        alive: np.ndarray | None = None,
        true_positions: np.ndarray | None = None,
    ) -> Plan:
        """One iteration from the robots' position ``estimates`` (N, >= dim) and readings ``fitness``.

        ``true_positions`` (N, >= 3) decide who is in radio range (radio physics, hidden from the
        algorithm); default: the estimates. Returns the :class:`Plan`; targets and moves are (N, dim).
        """
        d = self.dim
        est = np.asarray(estimates, dtype=float)[:, :d]
        fitness = np.asarray(fitness, dtype=float)
        alive = np.ones(len(est), dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
        true = est if true_positions is None else np.asarray(true_positions, dtype=float)
        return self.algorithm.plan(est, fitness, alive, bind(self.radio, true))

    def goals(self, true_positions: np.ndarray, plan: Plan, altitude: float | None = None) -> np.ndarray:
        """(N, 3) where each robot is sent: its planned move taken from where it truly is, kept inside
        the space; at ``altitude`` when given (robots that fly at a survey height)."""
        g = np.array(true_positions, dtype=float)
        d = self.dim
        g[:, :d] = self.space.contain(g[:, :d] + plan.moves)
        if altitude is not None:
            g[:, 2] = altitude
        return g


#: The one table of BMO variants (``bmo.variant``): the paper's rule and the niching variant of
#: :mod:`bmo3d.algorithm.niching`; each takes the iteration's inputs after phase 1 (UV).
_VARIANTS = {"paper": _iterate_paper, "niching": niching.iterate}

#: The niching variant's probe shapes (``bmo.probe_shape``): a random direction, or each Bfly's own
#: covariance from the (1+1)-CMA-ES (:mod:`bmo3d.algorithm.local_search`), optionally active.
PROBE_SHAPES = ("isotropic", "cma", "cma-path", "cma-active")
