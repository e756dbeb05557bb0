"""Niching BMO: the paper's four phases, made to hold every source it finds and look for the rest.

``BMOCfg(variant="niching")`` selects it; :func:`bmo3d.algorithm.planner.iterate` dispatches here in one
place, so ``bmo3d optimize``, mission files (``[bmo] variant = "niching"``), the simulator and the
bridge all run the same code. The paper's rule (``variant = "paper"``) stays the default.

Still BMO at heart: every Bfly updates its UV (phase 1), shares it by the paper's inverse-distance
rule (phase 2), chooses the first better Bfly in received-UV order as its l-mate (phase 3) and steps
toward it (phase 4). Three ingredients are added, and a fourth for sources that outnumber the Bflies
(docs/niching.md has the design and the evidence):

1. **Niches**: a Bfly hears, for the l-mate choice, only the Bflies within ``niche_radius`` (the
   paper's distribution restricted to that radius, as ``comm_range`` does): sub-swarms form around
   each source and a Bfly on a lower peak is not pulled across the valley to a higher one.
2. **Polish** (a restart with a shrinking step): a Bfly that is its own l-mate (nobody better in its
   niche) no longer stands still: it probes around the best place it has read, a (1+1) hill-climb on
   its own readings, its probe step growing after a success and shrinking after a failure; so the
   top Bfly of a niche climbs to the peak and isolated Bflies climb alone.
3. **Quota and release**: a Bfly that has been its own l-mate for ``settle_iterations`` marks a
   source. Beyond ``quota`` Bflies in a marked niche, the lowest-read others are released: they
   jump to a point of the space far from every marked source they know of, with a fresh UV.
4. **Archive** (``BMOCfg.archive``, off by default): a Bfly whose probe reached its floor files its home
   in the archive of settled sources and restarts far from every filed one; followers of a filed source
   that read worse than it restart too. The archive is what a run answers with, besides the positions.
5. **A niche radius per Bfly** (``BMOCfg.niche_adapt``, by default when no radius is set): widened
   while the Bfly hears nobody, cut where a step toward its l-mate read lower (a valley between).

What each Bfly uses: its own readings and position, and what it heard (positions, UV, readings and
the "marked" flag). With a radio (robots), only the messages it received; never the true peaks.
Each iteration costs one field reading per Bfly, as the paper's.

The state is :class:`NichingState` (a :class:`~bmo3d.algorithm.plan.PlanState` with the variant's memory);
a plain PlanState is taken as the initial one. Randomness (probe directions, release points) comes
from a generator seeded by ``BMOCfg.niche_seed`` and the iteration count, so a run is
deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.distance import cdist

from bmo3d.algorithm import bmo, local_search
from bmo3d.algorithm.plan import Plan, PlanState, adapt_steps
from bmo3d.core.errors import BmoInputError

#: Adaptive niche radius (``BMOCfg.niche_adapt``): a Bfly that hears nobody within its radius widens
#: it by RADIUS_GROW (up to its reach, at first the space's extent); one that read lower after a step
#: toward a better l-mate (a valley between them) narrows its radius and its reach to VALLEY_CUT of
#: the distance to that l-mate (not below the configured radius x RADIUS_MIN). A Bfly that jumps
#: (release, restart) starts again from the configured radius.
RADIUS_GROW = 1.25
VALLEY_CUT = 0.5
RADIUS_MIN = 0.125


@dataclass(frozen=True)
class NichingState(PlanState):
    """The variant's state: the planner's ``uv``, ``steps``, ``last_move`` and, per Bfly, ``home``
    (N, D) the best place read since it last became its own l-mate, ``home_fit`` (N,) the reading
    there, ``probe`` (N,) its probe step, ``still`` (N,) iterations in a row as its own l-mate,
    ``t`` the iteration count, ``archive`` (A, D + 1) the settled sources filed so far (place,
    reading; ``BMOCfg.archive``), ``radius`` (N,) each Bfly's niche radius (``BMOCfg.niche_adapt``),
    ``gain`` (N,) its probes' last gain in reading, shrunk by each failure (``BMOCfg.polish_tol``),
    ``reach`` (N,) the most it may widen to (cut where it found a valley) and ``mate_d`` (N,) how far
    the l-mate it stepped toward was (0: none); with ``BMOCfg.probe_shape = "cma"``, ``shape`` (N, D, D)
    each Bfly's probe shape, ``psucc`` (N,) its smoothed probe success rate and ``direction`` (N, D)
    its last probe's direction, ``path`` (N, D) the evolution path of its successful probes
    (:mod:`bmo3d.algorithm.local_search`); with ``BMOCfg.probe_jumps``, ``jump`` (N,) the length of
    its last probe when it was a jump (0: not a jump)."""

    home: np.ndarray
    home_fit: np.ndarray
    probe: np.ndarray
    still: np.ndarray
    t: int = 0
    archive: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    gain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reach: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mate_d: np.ndarray = field(default_factory=lambda: np.zeros(0))
    shape: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    psucc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    direction: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    jump: np.ndarray = field(default_factory=lambda: np.zeros(0))
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @classmethod
    def from_plan_state(cls, state: PlanState, positions: np.ndarray, fitness: np.ndarray) -> NichingState:
        if isinstance(state, NichingState):
            return state
        n = positions.shape[0]
        return cls(
            state.uv,
            state.steps,
            state.last_move,
            positions.copy(),
            fitness.copy(),
            state.steps.copy(),
            np.zeros(n, dtype=np.int64),
            0,
            np.zeros((0, positions.shape[1] + 1)),
        )


def extent(space) -> float:
    """A length scale of the space: the largest side of a box, a disc's diameter, half a great circle."""
    if hasattr(space, "lo"):  # the bounded sides (a flying swarm's height is not bounded)
        span = space.hi - space.lo
        return float(np.max(span[np.isfinite(span)], initial=0.0))
    if hasattr(space, "center"):
        return 2.0 * float(space.radius)
    return float(np.pi * space.radius)


def niche_radius(cfg, space) -> float:
    return cfg.niche_radius if cfg.niche_radius is not None else cfg.niche_fraction * extent(space)


def _sample(space, rng: np.random.Generator, k: int, positions: np.ndarray) -> np.ndarray:
    """``k`` points uniformly in the space (a disc: uniform in its area); a box's unbounded axes
    (the height a swarm flies at) are sampled where the swarm is."""
    if hasattr(space, "lo"):
        p = np.asarray(positions, dtype=float)
        lo = np.where(np.isfinite(space.lo), space.lo, p.min(axis=0))
        hi = np.where(np.isfinite(space.hi), space.hi, p.max(axis=0))
        return rng.uniform(lo, hi, size=(k, len(lo)))
    if hasattr(space, "sample"):
        return space.sample(k, rng)
    r = space.radius * np.sqrt(rng.random(k))
    a = 2 * np.pi * rng.random(k)
    c = np.asarray(space.center, dtype=float)
    p = np.zeros((k, space.dim))
    p[:, 0], p[:, 1] = c[0] + r * np.cos(a), c[1] + r * np.sin(a)
    return p


def _pairwise(space, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) distances in the space (great-circle on a sphere)."""
    if hasattr(space, "lo") or hasattr(space, "center"):
        return cdist(a, b)
    return space.distance(a[:, None, :], b[None, :, :])


def _unit(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    v = rng.normal(size=(n, dim))
    return v / np.maximum(np.linalg.norm(v, axis=1), 1e-300)[:, None]


def file_sources(archive: np.ndarray, places: np.ndarray, readings: np.ndarray, merge: float) -> np.ndarray:
    """The archive (A, D + 1) with the settled sources ``places`` (K, D) read ``readings`` (K,) filed:
    one within ``merge`` of a filed source replaces it when it reads better, the others are added."""
    for k in np.argsort(-readings, kind="stable"):
        if len(archive):
            d = np.linalg.norm(archive[:, :-1] - places[k], axis=1)
            j = int(np.argmin(d))
            if d[j] <= merge:
                if readings[k] > archive[j, -1]:
                    archive = archive.copy()
                    archive[j] = np.append(places[k], readings[k])
                continue
        archive = np.vstack([archive, np.append(places[k], readings[k])])
    return archive


def adapt_radius(cfg, space, st: NichingState, r0: float, raw: np.ndarray, alive: np.ndarray):
    """(N,) each Bfly's niche radius and reach for this iteration, from its own readings: one that
    stepped toward a better l-mate last iteration and now reads lower than before the step has a valley
    between it and that l-mate: its radius and reach drop to ``VALLEY_CUT`` of that distance (so it
    stops following across)."""
    n = len(raw)
    if st.radius.shape != (n,):
        return np.full(n, r0), np.full(n, max(extent(space), r0))
    radius, reach = st.radius, st.reach
    if cfg.adapts_niches:
        valley = alive & (st.mate_d > 0) & (raw < st.home_fit)
        cut = np.maximum(np.minimum(radius, VALLEY_CUT * st.mate_d), RADIUS_MIN * r0)
        radius, reach = np.where(valley, cut, radius), np.where(valley, np.minimum(reach, cut), reach)
    return radius, reach


def settled(cfg, st: NichingState) -> np.ndarray:
    """(N,) bool: the Bflies that mark a source (own l-mate long enough, probe shrunk)."""
    small = st.probe < cfg.step_size / 4 if cfg.polish else True
    return (st.still >= cfg.settle_iterations) & small


def iterate(cfg, space, state, positions, fitness, uv, alive, radio):
    """One niching-BMO iteration; ``uv`` is phase 1's result (the planner computes it); ``radio`` a
    :class:`~bmo3d.algorithm.protocol.Radio` or None (global). Returns the
    planner's :class:`~bmo3d.algorithm.plan.Plan` with a :class:`NichingState`."""
    n, dim = positions.shape
    st = NichingState.from_plan_state(state, positions, fitness)
    raw = fitness
    r = niche_radius(cfg, space)
    radius, reach = adapt_radius(cfg, space, st, r, raw, alive)
    rng = np.random.default_rng((int(cfg.niche_seed), int(st.t)))
    idx = np.arange(n)

    # Polish, part 1: a Bfly probing around its home stands for its home: it reports the best of its
    # home's reading and the probe's, and its UV takes that reading (phase 1 on it).
    # It also reports its home as its position: the place that reading was taken, so a Bfly that
    # chooses it as l-mate steps toward the peak, not toward the prober (robots chasing a prober
    # push it off its peak).
    probing = (st.still > 0) & alive if cfg.polish else np.zeros(n, dtype=bool)
    reported = positions
    if probing.any():
        up = probing & (st.home_fit > fitness)
        fitness = np.where(up, st.home_fit, fitness)
        reported = np.where(up[:, None], st.home, positions)
        uv = np.where(probing, bmo.update_uv(st.uv, fitness, cfg.b1, cfg.b2), uv)

    # What each Bfly heard: (N, N) valid, and the senders' positions, readings, UV and marks.
    # A Bfly marks a source when it has been its own l-mate for settle_iterations and its probe has
    # shrunk below step_size / 4 (its probes fail: it sits on a peak, it is not climbing alone).
    marked = settled(cfg, st)
    if radio is None:
        heard = np.broadcast_to(alive[None, :], (n, n)).copy()
        np.fill_diagonal(heard, False)
        rx_pos, rx_fit, rx_mark = reported, fitness, marked
        d = _pairwise(space, positions, reported)
        lmates = idx.copy()
        live = np.flatnonzero(alive)
        if len(live) >= 2 and not cfg.adapts_niches:  # phases 2-3 within the niche radius (the paper's kernels)
            lmates[live] = live[bmo.select_lmates(uv[live], fitness[live], reported[live], radius=r)]
        elif len(live) >= 2:  # each Bfly hears within its own radius
            rl = radius[live]
            hear = _pairwise(space, reported[live], reported[live]) <= rl[:, None]
            lmates[live] = live[
                bmo.select_lmates(uv[live], fitness[live], reported[live], radius=float(rl.max()), heard=hear)
            ]
        mates = reported[lmates]
    else:
        beacon = radio.broadcast(alive, "beacon", pos=positions)
        d_beacon = _pairwise(space, positions, beacon["pos"][0])
        near = beacon.valid & (d_beacon <= radius[:, None])
        norms = bmo.received_share_normalisers(positions, beacon["pos"][0], near)
        inbox = radio.broadcast(alive, "uv", pos=reported, uv=uv, fit=fitness, norm=norms, mark=marked)
        heard = inbox.valid
        rx_pos, rx_fit, rx_mark = inbox["pos"][0], inbox["fit"][0], inbox["mark"][0]
        d = _pairwise(space, positions, rx_pos)
        lmates = bmo.select_lmates_received(
            uv, fitness, positions, inbox["uv"][0], rx_fit, rx_pos, inbox["norm"][0], heard & (d <= radius[:, None])
        )
        lmates = np.where(alive, lmates, idx)
        own = lmates == idx
        mates = np.where(own[:, None], positions, rx_pos[lmates])

    own = (lmates == idx) & alive
    still = np.where(own, st.still + 1, 0)

    # Polish: own l-mates hill-climb on their own readings around the best place they have read.
    home, home_fit, probe = st.home, st.home_fit, st.probe
    gain = st.gain if st.gain.shape == (n,) else np.full(n, np.inf)
    cma = cfg.polish and cfg.probe_shape != "isotropic"
    shape, psucc, direction, path = st.shape, st.psucc, st.direction, st.path
    jump = np.zeros(n) if cfg.probe_jumps is not None else st.jump
    if cfg.polish:
        better = raw > home_fit
        fresh = ~probing
        if cma:  # each prober's shape learns from its last probe; a Bfly that starts polishing starts round
            if shape.shape != (n, dim, dim):
                shape, psucc = local_search.identity(n, dim), np.zeros(n)
                direction, path = np.zeros((n, dim)), np.zeros((n, dim))
            learn = probing & (st.jump == 0) if st.jump.shape == (n,) else probing  # not from a long jump
            shape, psucc, path = local_search.update(
                shape,
                psucc,
                path,
                direction,
                learn,
                better,
                active=cfg.probe_shape == "cma-active",
                cumulate=cfg.probe_shape == "cma-path",
            )
            shape = np.where(fresh[:, None, None], np.eye(dim), shape)
            psucc = np.where(fresh, local_search.P_TARGET, psucc)
            path = np.where(fresh[:, None], 0.0, path)
        gain = np.where(fresh, np.inf, np.where(better, raw - home_fit, gain * cfg.probe_shrink))
        home = np.where((fresh | better)[:, None], positions, home)
        home_fit = np.where(fresh | better, raw, home_fit)
        start = st.steps
        if cfg.probe_start is not None:  # log-uniform between the step and probe_start: coarse and fine searches
            start = st.steps * (cfg.probe_start / st.steps) ** rng.random(n)
        cap = max(cfg.step_size, r / 2, cfg.probe_start or 0.0)
        if cfg.probe_jumps is not None and st.jump.shape == (n,):
            # A long jump that read better sets the probe to its length; one that failed leaves it as it was.
            jumped_last = probing & (st.jump > 0)
            grown = np.where(jumped_last, st.jump, probe * cfg.probe_grow)
            shrunk = np.where(jumped_last, probe, probe * cfg.probe_shrink)
            probe = np.where(fresh, start, np.where(better, grown, shrunk))
        else:
            probe = np.where(fresh, start, np.where(better, probe * cfg.probe_grow, probe * cfg.probe_shrink))
        probe = np.clip(probe, cfg.probe_floor, cap)
    targets = space.toward(positions, mates, st.steps)
    if cfg.polish:
        if cma:
            direction = local_search.draw(shape, rng)
            u = direction
        else:
            u = _unit(rng, n, dim)
        length = probe
        if cfg.probe_jumps is not None:  # some probes jump: a length log-uniform between the probe and its cap
            long = own & (rng.random(n) < cfg.probe_jumps)
            jump = np.where(long, probe * (cap / probe) ** rng.random(n), 0.0)
            length = np.where(long, jump, probe)
        probe_to = (
            space.contain(home + length[:, None] * u)
            if hasattr(space, "lo") or hasattr(space, "center")
            else space.toward(home, home + u, length)
        )
        targets = np.where(own[:, None], probe_to, targets)

    # Quota and release: beyond `quota` Bflies in a marked niche, the lowest-read are released.
    uv_next = uv
    jumped = np.zeros(n, dtype=bool)
    if cfg.quota > 0:
        marker_d = np.where(heard & rx_mark[None, :], d, np.inf)  # (N, N) distance to each heard mark
        nearest = np.argmin(marker_d, axis=1)
        in_niche = marker_d[idx, nearest] <= radius
        # Bflies i heard near the same marker with a better reading than i's.
        dm = _pairwise(space, rx_pos[nearest], rx_pos)  # (N, N): from i's marker to every sender
        better_near = heard & (dm <= radius[:, None]) & (rx_fit[None, :] > fitness[:, None])
        release = alive & in_niche & ~marked & (better_near.sum(axis=1) >= cfg.quota)
        if release.any():
            k = cfg.restart_candidates
            cand = _sample(space, rng, n * k, positions).reshape(n, k, -1)  # (N, K, D)
            marks_known = np.where(heard & rx_mark[None, :], True, False)
            far = np.empty((n, k))
            for_rows = np.flatnonzero(release)
            dc = _pairwise(space, cand[for_rows].reshape(-1, cand.shape[2]), rx_pos).reshape(len(for_rows), k, n)
            dc = np.where(marks_known[for_rows][:, None, :], dc, np.inf)
            far[for_rows] = dc.min(axis=2)
            choice = np.argmax(far[for_rows], axis=1)
            targets = targets.copy()
            targets[for_rows] = cand[for_rows, choice]
            uv_next = uv.copy()
            uv_next[for_rows] = cfg.uv0
            still = np.where(release, 0, still)
            jumped = release

    archive = st.archive
    if cfg.archive:
        if radio is not None:
            raise BmoInputError("bmo.archive: the archive of settled sources needs direct sharing, not a radio")
        polished = probe <= cfg.probe_floor * cfg.probe_grow
        if cfg.polish_tol is not None:  # or its probes no longer gain what the answer needs
            polished |= gain < cfg.polish_tol
        if cfg.polish_gap is not None and len(archive):  # a peak lower than the best filed needs no fine polish
            polished |= gain < cfg.polish_gap * (archive[:, -1].max() - home_fit)
        done = alive & own & (still >= cfg.settle_iterations) & polished
        archive = file_sources(archive, home[done], home_fit[done], r / 4)
        # Bflies following others toward a filed source they read worse than climb a known peak: they
        # restart too (a Bfly polishing alone goes on: it may file the source better).
        d_arch = _pairwise(space, positions, archive[:, :-1]) if len(archive) else np.full((n, 0), np.inf)
        known = (d_arch <= r / 2) & (raw[:, None] < archive[None, :, -1])
        restart = done | (alive & ~own & known.any(axis=1))
        if restart.any():
            rows = np.flatnonzero(restart)
            k = cfg.restart_candidates
            cand = _sample(space, rng, len(rows) * k, positions).reshape(len(rows), k, -1)
            avoid = np.vstack([archive[:, :-1], rx_pos[np.flatnonzero(rx_mark)]])
            dc = _pairwise(space, cand.reshape(-1, dim), avoid).reshape(len(rows), k, -1)
            choice = np.argmax(dc.min(axis=2, initial=np.inf), axis=1)
            targets = targets.copy()
            targets[rows] = cand[np.arange(len(rows)), choice]
            uv_next = np.where(restart, cfg.uv0, uv_next)
            still = np.where(restart, 0, still)
            jumped = jumped | restart

    targets = np.where(alive[:, None], targets, positions)
    moves = targets - positions
    steps = st.steps
    if cfg.adaptive_step:
        steps = adapt_steps(steps, own, st.last_move, moves, cfg)
    # Adaptive radius, part 2: a Bfly that heard nobody within its radius widens it for the next
    # iteration; the distance to the l-mate it steps toward is kept for the valley test.
    mate_d = np.zeros(n)
    if cfg.adapts_niches:
        alone = alive & ~(heard & (d <= radius[:, None])).any(axis=1)
        radius = np.where(alone, np.minimum(radius * RADIUS_GROW, reach), radius)
        radius = np.where(jumped, r, radius)
        reach = np.where(jumped, max(extent(space), r), reach)
        follow = alive & ~own & ~jumped
        if follow.any():
            mate_d[follow] = space.distance(positions[follow], mates[follow])
    new = NichingState(
        uv_next,
        steps,
        moves,
        home,
        home_fit,
        probe,
        still,
        st.t + 1,
        archive,
        gain,
        radius,
        reach,
        mate_d,
        shape,
        psucc,
        direction,
        jump,
        path,
    )
    return Plan(new, fitness, lmates, targets, moves, mates)
