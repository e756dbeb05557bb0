"""Wildfire CA (Alexandridis et al. 2008), its heat field and the fire-search metrics."""

import numpy as np
import pytest

from bmo3d.algorithm.bmo import move, select_lmates, update_uv
from bmo3d.core.errors import BmoInputError
from bmo3d.fields.fire import BURNING, BURNT, FUEL, AlexandridisModel, Landscape, Wildfire
from bmo3d.fields.fire_heat import (
    FireHeatField,
    clusters_with_drone,
    coverage_over_time,
    false_detections,
    time_to_detection,
)


def _fire(seed=0, wind=0.0, direction=0.0, **kw):
    ls = Landscape.flat(400, 400, 10.0, **kw)
    return Wildfire(ls, [[200, 200]], wind_speed=wind, wind_direction=direction, seed=seed)


def _scar(fire, t):
    s = fire.state(t)
    return (s == BURNING) | (s == BURNT)


def test_downwind_spreads_faster_than_upwind():
    down = up = 0
    for seed in range(3):
        fire = _fire(seed, wind=8.0, direction=0.0)  # blowing toward +x (east)
        cols = np.nonzero(_scar(fire, 12 * 60))[1]
        c0 = fire.ignition_cells[0, 1]
        down += cols.max() - c0
        up += c0 - cols.min()
    assert down > 2 * up


def test_upslope_spreads_faster_than_downslope():
    h = w = 40
    elev = np.tile(np.arange(w) * 3.0, (h, 1))  # rising toward +x, ~17 degrees
    fire = Wildfire(Landscape(elev, 10.0), [[200, 200]], seed=1)
    cols = np.nonzero(_scar(fire, 10 * 60))[1]
    c0 = fire.ignition_cells[0, 1]
    assert cols.max() - c0 > c0 - cols.min()


def test_firebreak_holds():
    fuel = np.ones((40, 40), bool)
    fuel[:, 24:26] = False  # a 20 m strip without fuel at x = 240..260 m
    ls = Landscape(np.zeros((40, 40)), 10.0, fuel=fuel)
    fire = Wildfire(ls, [[100, 200]], wind_speed=10.0, wind_direction=0.0, seed=0)
    s = fire.state(60 * 60)
    assert _scar(fire, 60 * 60)[:, 23].any()  # the fire reached the break
    assert not _scar(fire, 60 * 60)[:, 24:].any()
    assert (s[:, 26:] == FUEL).all()


def test_burning_cells_burn_out():
    fire = Wildfire(Landscape.flat(300, 300, 10.0), [[150, 150]], seed=0, model=AlexandridisModel(burn_steps=2))
    assert fire.burning(0).sum() == 1
    for k in range(1, 30):
        prev, now = fire.state((k - 1) * 60), fire.state(k * 60)
        assert not ((prev == BURNT) & (now != BURNT)).any()  # burnt stays burnt
        if k >= 2:  # a cell burning now was not burning two steps ago
            assert not (now == BURNING)[fire.state((k - 2) * 60) == BURNING].any()
    late = fire.state(200 * 60)
    assert not (late == BURNING).any() and (late == BURNT).sum() > 100


def test_same_seed_same_fire_any_query_order():
    a, b = _fire(5, wind=4.0), _fire(5, wind=4.0)
    late = a.state(900).copy()
    for t in range(0, 901, 60):
        b.state(t)
    assert np.array_equal(late, b.state(900))
    assert not np.array_equal(late, _fire(6, wind=4.0).state(900))


def test_heat_maximum_lies_over_active_fire():
    fire = _fire(2, wind=3.0, direction=np.pi / 2)
    field = FireHeatField(fire, survey_altitude=0.0)
    t = 8 * 60
    xs = np.arange(0, 400, 5.0) + 2.5
    gx, gy = np.meshgrid(xs, xs)
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    v = field.value(pts, t)
    best = pts[np.argmax(v), :2]
    rows, cols = np.nonzero(fire.burning(t))
    cells = fire.cell_centers(rows, cols)
    assert np.linalg.norm(cells - best, axis=1).min() <= 15.0
    assert v.max() > 1.0 and field.value(np.array([[5.0, 5.0, 0.0]]), t)[0] < 1e-3
    # Heat falls with height and the plume leans downwind (+y here).
    above = np.column_stack([np.tile(best, (3, 1)), [0.0, 40.0, 80.0]])
    assert np.all(np.diff(field.value(above, t)) < 0)
    lean = 80.0 * 3.0 / field.plume.updraft  # metres downwind at 80 m
    north, south = field.value(np.array([[best[0], best[1] + lean, 80.0], [best[0], best[1] - lean, 80.0]]), t)
    assert north > 2 * south


def test_bad_parameters_name_the_key():
    with pytest.raises(BmoInputError, match="fire.wind_speed: expected a number >= 0"):
        _fire(wind=-3)
    with pytest.raises(BmoInputError, match="fire.ignitions"):
        Wildfire(Landscape.flat(100, 100), [[500, 0]])
    with pytest.raises(BmoInputError, match="fire.p_den"):
        Wildfire(Landscape.flat(100, 100, p_den=2.0), [[5, 5]])
    with pytest.raises(BmoInputError, match="fire.burn_steps"):
        Wildfire(Landscape.flat(100, 100), [[5, 5]], model=AlexandridisModel(burn_steps=0))


def _swarm_over_two_fires(seed):
    ls = Landscape.flat(500, 500, 10.0, p_den=-0.4)
    fire = Wildfire(
        ls,
        [[120, 130], [380, 360]],
        wind_speed=3.0,
        wind_direction=np.pi / 4,
        seed=seed,
        model=AlexandridisModel(burn_steps=3),
    )
    field = FireHeatField(fire, survey_altitude=30.0)
    rng = np.random.default_rng(seed)
    n = 40
    xy = rng.uniform(0, 500, (n, 2))
    uv = np.full(n, 10.0)
    times, traj = [], []
    for it in range(120):  # drones arrive 5 min after ignition, 2 s per BMO iteration, 4 m per step
        t = 300.0 + 2.0 * it
        pos = np.column_stack([xy, np.full(n, 30.0)])
        f = field.value(pos, t)
        uv = update_uv(uv, f, 0.3, 25.0)
        xy = move(xy, select_lmates(uv, f, xy), 4.0)
        times.append(t)
        traj.append(pos)
    return field, np.array(times), np.array(traj)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_swarm_detects_both_ignitions(seed):
    field, times, traj = _swarm_over_two_fires(seed)
    first = time_to_detection(field, times, traj, radius=30.0)
    assert np.all(np.isfinite(first)), first
    # Later the drones ride the spreading fronts, off the clusters' centroids: still within 60 m.
    cov = coverage_over_time(field, times, traj, 60.0)
    assert cov["clusters"][-1] == 2 and np.all(cov["covered"][-40:] == 2)
    assert clusters_with_drone(field, traj[-1], times[-1], 60.0).all()
    assert false_detections(field, traj[-1], times[-1], 30.0) == 0


def test_false_detection_counts_a_cluster_over_no_fire():
    field, times, traj = _swarm_over_two_fires(0)
    decoys = np.column_stack([np.full(5, 480.0) + np.arange(5), np.full(5, 20.0), np.full(5, 30.0)])
    assert false_detections(field, np.vstack([traj[-1], decoys]), times[-1], 30.0) == 1
