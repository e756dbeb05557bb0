"""The niching variant (bmo3d.algorithm.niching): the default stays the paper's rule, probing and release, its
parameters, and the peak ratio it reports through optimize."""

from __future__ import annotations

import numpy as np
import pytest

from bmo3d.algorithm import scoring
from bmo3d.algorithm.niching import NichingState
from bmo3d.algorithm.optimize import optimize
from bmo3d.algorithm.planner import BMOCfg, PlanState, iterate
from bmo3d.algorithm.reference import iteration_loop
from bmo3d.algorithm.swarm import Swarm
from bmo3d.bench.coverage import Himmelblau, cases, run_case
from bmo3d.core.errors import BmoInputError
from bmo3d.fields.registry import get_field

# --- the default stays the paper's rule ----------------------------------------------------------


def test_default_config_is_the_paper_rule_bit_for_bit():
    assert BMOCfg().variant == "paper"
    field = get_field("three-peaks")
    swarm = Swarm(field, 25, BMOCfg(step_size=0.01), seed=3)
    x, uv = swarm.positions.copy(), swarm.uv.copy()
    for _ in range(5):
        f = field.value(x)
        uv, _, x = iteration_loop(uv, f, x, 0.3, 25.0, 0.01)
        swarm.step()
        assert np.array_equal(swarm.uv, uv)
        assert np.allclose(swarm.positions, x, rtol=0, atol=1e-15)
    assert type(swarm.state) is PlanState


# --- the variant ---------------------------------------------------------------------------------


def _run(seed, n=40, iters=60, **kw):
    s = Swarm(Himmelblau(), n, BMOCfg(step_size=0.01, variant="niching", **kw), seed=seed)
    s.run(iters)
    return s


def test_variant_is_deterministic_for_a_seed_and_differs_across_seeds():
    a, b, c = _run(1), _run(1), _run(2)
    assert isinstance(a.state, NichingState)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.uv, b.uv)
    assert not np.array_equal(a.positions, c.positions)
    d = _run(1, niche_seed=5)
    assert not np.array_equal(a.positions, d.positions)


def test_variant_beats_the_paper_rule_on_himmelblau_at_1e_3():
    case = [c for c in cases() if c.name == "himmelblau"][0]
    field = case.make()
    paper = [run_case(case, "paper", s, field=field)["peak_ratio"]["0.001"] for s in range(3)]
    nich = [run_case(case, "niching", s, field=field)["peak_ratio"]["0.001"] for s in range(3)]
    assert np.mean(nich) > np.mean(paper)
    assert min(nich) == 1.0


def test_an_isolated_bfly_climbs_on_its_own_readings():
    # Two Bflies far apart (beyond the niche radius): the paper's rule leaves the better one still;
    # the variant's polish takes both up their own hills.
    field = Himmelblau()
    start = np.array([[2.0, 1.0], [-3.0, -3.0]])
    s = Swarm(field, 2, BMOCfg(step_size=0.05, variant="niching", quota=0), positions=start)
    s.run(300)
    assert (
        scoring.peaks_found(
            s.positions, field.value(s.positions), field.peaks(), field.value(field.peaks()), 0.2, 1e-3
        ).sum()
        == 2
    )


def test_variant_through_the_radio_path_hears_only_received_messages():
    from bmo3d.core.spaces import Box

    class Deaf:  # a radio on which nothing arrives
        def broadcast(self, alive, positions, kind, **fields):
            from bmo3d.sim.comms import Inbox, _table

            n = len(alive)
            return Inbox(np.zeros((n, n), dtype=bool), {k: _table(np.asarray(v), n) for k, v in fields.items()})

    cfg = BMOCfg(step_size=0.05, variant="niching", polish=False)
    x = np.array([[0.0, 0.0], [0.01, 0.0], [0.02, 0.0]])
    f = np.array([1.0, 2.0, 3.0])
    box = Box(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    plan = iterate(cfg, box, PlanState.initial(3, 2, cfg), x, f, radio=Deaf())
    assert np.array_equal(plan.lmates, [0, 1, 2]) and np.array_equal(plan.targets, x)
    direct = iterate(cfg, box, PlanState.initial(3, 2, cfg), x, f)
    assert direct.lmates[0] != 0 and direct.lmates[1] == 2 and direct.lmates[2] == 2


def test_a_probing_bfly_reports_its_home_so_followers_step_toward_the_peak():
    # Bfly 0 probes around its home (0.5, 0), read 5.0; it now stands at (0.3, 0) reading 1.0. Bfly 1
    # at (0, 0) reads 2.0: its l-mate is 0, and it steps toward 0's home, not toward 0 itself (robots
    # chasing a prober pushed it off its lamp), directly and through a radio.
    from bmo3d.core.spaces import Box
    from bmo3d.sim.comms import Inbox, _table

    class Perfect:  # every message arrives
        def broadcast(self, alive, positions, kind, **fields):
            n = len(alive)
            valid = ~np.eye(n, dtype=bool)
            return Inbox(valid, {k: _table(np.asarray(v), n) for k, v in fields.items()})

    cfg = BMOCfg(step_size=0.05, variant="niching", niche_radius=1.0, quota=0)
    box = Box(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    x, f = np.array([[0.3, 0.0], [0.0, 0.0]]), np.array([1.0, 2.0])
    st = NichingState(
        np.array([100.0, 10.0]),
        np.full(2, 0.05),
        np.zeros((2, 2)),
        np.array([[0.5, 0.0], [0.0, 0.0]]),
        np.array([5.0, 2.0]),
        np.full(2, 0.01),
        np.array([3, 0]),
    )
    for radio in (None, Perfect()):
        plan = iterate(cfg, box, st, x, f, radio=radio)
        assert plan.lmates[1] == 0 and np.allclose(plan.mates[1], [0.5, 0.0])
        assert np.allclose(plan.targets[1], [0.05, 0.0])
        assert plan.fitness[0] == 5.0


def test_flying_swarms_release_bflies_in_a_box_unbounded_in_height():
    """Quadrotors plan in a box unbounded in z: extra Bflies released from a crowded niche go to
    unexplored x, y (was a traceback from sampling an infinite box); the mission flies them at its altitude."""
    from bmo3d.algorithm.niching import extent
    from bmo3d.core.spaces import Box

    space = Box(np.array([0.0, 0.0, -np.inf]), np.array([100.0, 60.0, np.inf]))
    assert extent(space) == 100.0
    cfg = BMOCfg(step_size=2.0, variant="niching", niche_radius=20.0, quota=1)
    rng = np.random.default_rng(0)
    pos = np.column_stack([rng.normal(10.0, 1.0, (12, 2)), np.full(12, 10.0)])  # all in one niche, z = 10
    state = PlanState.initial(len(pos), 3, cfg)
    for _ in range(40):
        plan = iterate(cfg, space, state, pos, -np.linalg.norm(pos[:, :2] - 10.0, axis=1))  # one peak at (10, 10)
        state, pos = plan.state, plan.targets
        assert np.isfinite(pos).all() and np.all((pos[:, :2] >= 0.0) & (pos[:, :2] <= [100.0, 60.0]))
    assert pos[:, 0].max() > 30.0  # some were released away from the crowded niche


@pytest.mark.parametrize(
    "kw, key",
    [
        (dict(variant="nich"), "variant"),
        (dict(niche_radius=0.0), "niche_radius"),
        (dict(niche_fraction=2.0), "niche_fraction"),
        (dict(quota=1.5), "quota"),
        (dict(polish=1), "polish"),
        (dict(settle_iterations=0), "settle_iterations"),
        (dict(probe_shrink=0.0), "probe_shrink"),
        (dict(probe_grow=0.5), "probe_grow"),
        (dict(probe_min=1.0), "probe_min"),
        (dict(niche_seed=-1), "niche_seed"),
        (dict(archive=1), "archive"),
        (dict(niche_adapt=1), "niche_adapt"),
        (dict(polish_tol=0.0), "polish_tol"),
        (dict(restart_candidates=0), "restart_candidates"),
        (dict(probe_start=0.0), "probe_start"),
        (dict(probe_start=float("inf")), "probe_start"),
        (dict(restart_candidates=2.0), "restart_candidates"),
        (dict(probe_shape="anisotropic"), "probe_shape"),
        (dict(probe_shape=None), "probe_shape"),
        (dict(probe_shape="CMA"), "probe_shape"),
        (dict(probe_jumps=0.0), "probe_jumps"),
        (dict(probe_jumps=1.0), "probe_jumps"),
        (dict(probe_jumps=float("nan")), "probe_jumps"),
        (dict(polish_gap=0.0), "polish_gap"),
        (dict(polish_gap=float("inf")), "polish_gap"),
        (dict(polish_gap="0.001"), "polish_gap"),
    ],
)
def test_bad_variant_parameters_are_one_clear_error(kw, key):
    with pytest.raises(BmoInputError, match=f"^{key}: expected"):
        BMOCfg(**kw)


def test_optimize_reports_peak_ratio_for_the_variant():
    s = optimize("three-peaks", agents=30, iterations=150, variant="niching", seed=0).summary
    assert s["variant"] == "niching"
    assert set(s["peak_ratio"]) == {"0.1", "0.01", "0.001", "0.0001"}
    assert 0.0 <= s["peak_ratio"]["0.0001"] <= s["peak_ratio"]["0.1"] <= 1.0
    assert optimize("three-peaks", agents=10, iterations=2).summary["variant"] == "paper"


# --- the peak ratio ------------------------------------------------------------------------------


# --- bench coverage --------------------------------------------------------------------------------


# --- the archive of settled sources ----------------------------------------------------------------


def test_filing_a_source_keeps_the_better_reading_of_one_place_and_adds_new_places():
    from bmo3d.algorithm.niching import file_sources

    a = file_sources(np.zeros((0, 3)), np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([1.0, 2.0]), 0.1)
    assert a.shape == (2, 3)
    a = file_sources(a, np.array([[0.05, 0.0], [0.0, 0.05], [3.0, 3.0]]), np.array([0.5, 1.5, 0.1]), 0.1)
    assert a.shape == (3, 3)
    rows = {tuple(np.round(r, 3)) for r in a}
    assert rows == {(1.0, 0.0, 2.0), (0.0, 0.05, 1.5), (3.0, 3.0, 0.1)}  # 1.5 replaced 1.0 at the origin; 0.5 did not


def test_with_the_archive_eight_bflies_file_more_sources_than_they_are():
    from bmo3d.studies.niching_scaling import make_field

    field, cell = make_field(16, 2, 1.0, 0)
    peaks = field.peaks()
    found = {}
    for archive in (False, True):
        cfg = BMOCfg(step_size=0.005, variant="niching", archive=archive, probe_min=5e-7, probe_shrink=0.9)
        s = Swarm(field, 8, cfg, seed=1)
        s.run(600)
        pts, fit = s.positions, field.value(s.positions)
        if archive:
            assert isinstance(s.state, NichingState) and s.state.archive.shape[1] == 3
            pts = np.vstack([pts, s.state.archive[:, :2]])
            fit = np.concatenate([fit, s.state.archive[:, 2]])
        found[archive] = scoring.peaks_found(pts, fit, peaks, field.value(peaks), cell / 4, 1e-3).sum()
    assert found[False] <= 8 and found[True] >= 14  # measured: 7 and 16 of the 16


def test_the_archive_is_refused_through_a_radio_in_one_line():
    from bmo3d.core.spaces import Box
    from bmo3d.sim.comms import Inbox, _table

    class Perfect:
        def broadcast(self, alive, positions, kind, **fields):
            n = len(alive)
            return Inbox(~np.eye(n, dtype=bool), {k: _table(np.asarray(v), n) for k, v in fields.items()})

    cfg = BMOCfg(step_size=0.05, variant="niching", archive=True)
    box = Box(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    x = np.array([[0.0, 0.0], [0.5, 0.0]])
    with pytest.raises(BmoInputError, match="^bmo.archive: "):
        iterate(cfg, box, PlanState.initial(2, 2, cfg), x, np.ones(2), radio=Perfect())


def test_the_scaling_studys_field_has_every_source_a_peak_of_height_one_and_the_widths_asked():
    from scipy.spatial.distance import pdist

    from bmo3d.studies.niching_scaling import make_field

    field, cell = make_field(64, 2, 100.0, 0)
    peaks = field.peaks()
    assert peaks.shape == (64, 2) and pdist(peaks).min() >= cell / 2
    assert np.allclose(field.value(peaks), 1.0)
    assert 30 < field.w.max() / field.w.min() <= 100  # log-uniform over a factor of 100
    same, _ = make_field(64, 2, 100.0, 0)
    assert np.array_equal(same.peaks(), peaks)  # the same seed, the same field


# --- niche radii that adapt per Bfly -------------------------------------------------------------


def test_a_lone_bfly_widens_its_radius_until_it_hears_a_better_one_and_follows_it():
    # Four Bflies on one bump, each beyond the default radius (2.5 % of the side) of every other:
    # with a fixed radius each climbs alone; adapting, they widen their radii, hear the best one and
    # step toward it (followers, l-mate not themselves), and their radii grew.
    from bmo3d.studies.niching_scaling import make_field

    field, _ = make_field(4, 2, 1.0, 0)
    start = np.array([[0.1, 0.1], [0.9, 0.1], [0.1, 0.9], [0.9, 0.9]])
    cfg = BMOCfg(step_size=0.005, variant="niching", quota=0)
    assert cfg.adapts_niches and not BMOCfg(niche_radius=0.5).adapts_niches
    s = Swarm(field, 4, cfg, seed=0, positions=start, record=True)
    s.run(30)
    assert s.history is not None
    lmates = np.asarray(s.history.lmates)
    followed = (lmates != np.arange(4)[None, :]).any(axis=0)
    assert isinstance(s.state, NichingState) and followed.sum() >= 1
    assert s.state.radius.min() > 0.025  # from 2.5 % of the side, to where they hear each other
    fixed = Swarm(
        field,
        4,
        BMOCfg(step_size=0.005, variant="niching", quota=0, niche_adapt=False),
        seed=0,
        positions=start,
        record=True,
    )
    fixed.run(30)
    assert fixed.history is not None
    assert (np.asarray(fixed.history.lmates) == np.arange(4)[None, :]).all()


def test_a_bfly_that_reads_lower_stepping_toward_its_l_mate_cuts_its_radius_below_that_distance():
    # Himmelblau's two peaks 5 apart, the lower Bfly on its own hill: once the radii reach across,
    # it follows the better one, reads lower in the valley, and cuts its reach below the distance:
    # both peaks are still held (as with a fixed radius).
    field = Himmelblau()
    start = np.array([[3.0, 2.0], [-2.7, 3.0]])
    s = Swarm(field, 2, BMOCfg(step_size=0.05, variant="niching", quota=0), positions=start)
    s.run(300)
    st = s.state
    assert isinstance(st, NichingState)
    assert st.reach.min() < np.linalg.norm(start[0] - start[1])
    found = scoring.peaks_found(
        s.positions, field.value(s.positions), field.peaks(), field.value(field.peaks()), 0.2, 1e-3
    )
    assert found.sum() == 2


def test_a_polish_tolerance_files_settled_sources_sooner():
    from bmo3d.studies.niching_scaling import make_field

    field, _ = make_field(16, 2, 1.0, 0)
    filed = {}
    for tol in (None, 1e-6):
        cfg = BMOCfg(step_size=0.005, variant="niching", archive=True, probe_min=5e-7, probe_shrink=0.9, polish_tol=tol)
        s = Swarm(field, 8, cfg, seed=1)
        s.run(300)
        assert isinstance(s.state, NichingState)
        filed[tol] = len(s.state.archive)
    assert filed[1e-6] > filed[None]


def test_a_polish_gap_files_lower_peaks_sooner_and_the_best_as_before():
    # Shubert 2-D: 18 global peaks among some 760 lower ones. With the gap rule a settled Bfly on a
    # peak reading far below the best filed one is filed once its gains are below a thousandth of
    # the shortfall, not polished on to 1e-8: more restarts and more peaks filed in the same readings;
    # the sources filed within 1e-3 of the best read as well as without the rule.
    from bmo3d.fields.cec2013 import CEC2013Field

    field = CEC2013Field(6)
    filed, best = {}, {}
    for gap in (None, 1e-3):
        cfg = BMOCfg(
            step_size=0.1,
            variant="niching",
            archive=True,
            probe_min=1e-12,
            probe_shrink=0.9,
            polish_tol=1e-8,
            polish_gap=gap,
        )
        s = Swarm(field, 40, cfg, seed=0)
        s.run(300)
        assert isinstance(s.state, NichingState)
        filed[gap], best[gap] = len(s.state.archive), s.state.archive[:, -1].max()
    assert filed[1e-3] > 1.5 * filed[None]
    assert best[1e-3] > 186.7309088310239 - 1e-6 and best[None] > 186.7309088310239 - 1e-6


def test_fewer_restart_candidates_land_restarts_nearer_the_filed_sources():
    # Twenty settled Bflies, polished (probe at its floor), all restart; the archive fills the left
    # half of the box: with 64 candidates each restart goes to the far right, with one it lands anywhere.
    from bmo3d.core.spaces import Box

    box = Box(np.zeros(2), np.ones(2))
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (20, 2))
    filed = np.column_stack([rng.uniform([0, 0], [0.5, 1], (200, 2)), np.ones(200)])
    mean_x = {}
    for k in (1, 64):
        cfg = BMOCfg(step_size=0.01, variant="niching", archive=True, niche_radius=1e-3, restart_candidates=k)
        n = len(x)
        st = NichingState.from_plan_state(PlanState.initial(n, 2, cfg), x, np.zeros(n))
        st = NichingState(
            st.uv, st.steps, st.last_move, x, np.zeros(n), np.full(n, cfg.probe_floor), np.full(n, 30), 1, filed
        )
        plan = iterate(cfg, box, st, x, np.zeros(n))
        mean_x[k] = plan.targets[:, 0].mean()
    assert mean_x[64] > 0.85 and mean_x[1] < 0.7  # measured: 0.93 and 0.55


def test_a_probe_start_draws_first_probes_between_the_step_and_it():
    # Twenty lone Bflies start polishing (each its own l-mate): by default the first probe is the step;
    # with probe_start = 100 steps it is drawn log-uniformly between the two (spread over both ends).
    from bmo3d.core.spaces import Box

    box = Box(np.zeros(2), np.ones(2))
    x = np.random.default_rng(0).uniform(0.2, 0.8, (20, 2))
    probes = {}
    for start in (None, 1.0):
        cfg = BMOCfg(step_size=0.01, variant="niching", niche_radius=1e-3, quota=0, probe_start=start)
        state = iterate(cfg, box, PlanState.initial(20, 2, cfg), x, np.zeros(20)).state
        assert isinstance(state, NichingState)
        probes[start] = state.probe
    assert np.all(probes[None] == 0.01)
    assert np.all((probes[1.0] >= 0.01) & (probes[1.0] <= 1.0))
    assert probes[1.0].min() < 0.05 and probes[1.0].max() > 0.2


def _lone_climbers(x, field, iters, seed, probe_min, **options) -> NichingState:
    """The state of lone Bflies (each its own l-mate) started at ``x`` (N, D) in the box [-5, 5]^D after
    ``iters`` iterations on ``field``, with the niching variant's probe ``options``."""
    from bmo3d.core.spaces import Box

    n, dim = x.shape
    box = Box(np.full(dim, -5.0), np.full(dim, 5.0))
    cfg = BMOCfg(
        step_size=0.05,
        variant="niching",
        niche_radius=1e-6,
        quota=0,
        probe_shrink=0.9,
        probe_min=probe_min,
        probe_start=2.0,
        niche_seed=seed,
        **options,
    )
    state = PlanState.initial(n, dim, cfg)
    for _ in range(iters):
        plan = iterate(cfg, box, state, x, field(x))
        state, x = plan.state, plan.targets
    assert isinstance(state, NichingState)
    return state


def _climb_rotated_ellipsoid(shape, seed, dim=5, iters=2000):
    """Median reading of eight lone Bflies (each its own l-mate) after ``iters`` iterations on a rotated
    ellipsoid of condition 1e4 in ``dim`` dimensions (peak 0 at the origin)."""
    q, _ = np.linalg.qr(np.random.default_rng(42).normal(size=(dim, dim)))
    h = q @ np.diag(np.logspace(0, 4, dim)) @ q.T
    x = np.random.default_rng(seed).uniform(-4, 4, (8, dim))
    state = _lone_climbers(x, lambda p: -np.einsum("ni,ij,nj->n", p, h, p), iters, seed, 1e-12, probe_shape=shape)
    return float(np.median(state.home_fit))


@pytest.mark.parametrize("seed", [0, 1])
def test_a_cma_probe_climbs_a_rotated_ellipsoid_far_faster_than_the_isotropic_probe(seed):
    # The isotropic (1+1) probe crawls along the ellipsoid's long valley; each Bfly's own covariance
    # (the (1+1)-CMA-ES update of its successful probes) learns the valley, faster with the evolution
    # path. Measured after 2000 iterations (seeds 0, 1): isotropic -5.3 / -6.8, cma -1e-18 / -6e-22; after 1000,
    # cma-path -3e-9 / -5e-10 where the isotropic probe is at -16 / -12.
    iso, cma = _climb_rotated_ellipsoid("isotropic", seed), _climb_rotated_ellipsoid("cma", seed)
    assert iso < -3.0 and cma > -1e-6
    assert _climb_rotated_ellipsoid("cma-path", seed, iters=1000) > -1e-6


def test_the_cma_probe_keeps_each_shapes_trace_and_is_deterministic():
    from bmo3d.algorithm import local_search

    rng = np.random.default_rng(0)
    shape = local_search.identity(6, 3)
    psucc, path = np.full(6, local_search.P_TARGET), np.zeros((6, 3))
    for _ in range(50):
        d = local_search.draw(shape, rng)
        ok = rng.random(6) < 0.3
        shape, psucc, path = local_search.update(shape, psucc, path, d, np.ones(6, dtype=bool), ok, active=True)
    assert np.allclose(np.einsum("nij,nij->n", shape, shape), 3.0)
    assert np.all(np.linalg.det(shape) != 0)
    for shape_name in ("cma", "cma-path", "cma-active"):
        a = _climb_rotated_ellipsoid(shape_name, 3, dim=3, iters=50)
        assert a == _climb_rotated_ellipsoid(shape_name, 3, dim=3, iters=50)


def _lone_climbers_on_rastrigin(jumps, seed, n=32, iters=400):
    """The median distance from the global peak of a 2-D Rastrigin (local peaks a unit apart) of the
    homes of ``n`` lone Bflies (each its own l-mate), started 1.5-2.5 from it, after ``iters`` iterations."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    x = rng.uniform(1.5, 2.5, n)[:, None] * np.column_stack([np.cos(a), np.sin(a)])
    field = lambda p: -np.sum(p**2 - 10 * np.cos(2 * np.pi * p) + 10, axis=1)  # noqa: E731
    state = _lone_climbers(x, field, iters, seed, 1e-9, probe_jumps=jumps)
    return float(np.median(np.linalg.norm(state.home, axis=1)))


@pytest.mark.parametrize("seed", [0, 1])
def test_long_probe_jumps_take_lone_climbers_past_local_peaks(seed):
    # Without jumps a (1+1) climber stops on the first local peak it polishes (two peaks out: median
    # distance 1.99); with half its probes jumping (log-uniform up to the cap) it hops to higher peaks.
    # Measured (seeds 0, 1): 1.99 -> 1.03 and 1.99 -> 1.41 (a fifth of the probes: 1.41 and 1.99, slower).
    plain, jumping = _lone_climbers_on_rastrigin(None, seed), _lone_climbers_on_rastrigin(0.5, seed)
    assert jumping < 0.8 * plain
