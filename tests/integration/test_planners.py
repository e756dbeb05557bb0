"""The planner protocol and its registry: BMO, niching, GSO, PSO and a user's planner fly missions."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest

from bmo3d.algorithm import registry
from bmo3d.algorithm.gso import GSOCfg, GSOSwarm
from bmo3d.algorithm.optimize import PlannerSwarm, optimize
from bmo3d.algorithm.planner import BMOCfg
from bmo3d.algorithm.protocol import Planner
from bmo3d.algorithm.pso import PSOPlanner, ring
from bmo3d.algorithm.swarm import Swarm
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box
from bmo3d.fields.registry import get_field
from bmo3d.mission.load import load_mission
from bmo3d.mission.run import run_mission

SMALL = ["vehicles.count=4", "iterations=4"]


def test_builtins_follow_the_protocol():
    space = Box(np.zeros(2), np.ones(2))
    for name, cls in registry.BUILTIN.items():
        p = registry.make_planner(
            name, None, space=space, dim=2, n=5, rng=np.random.default_rng(0), step_size=0.1, bmo=BMOCfg()
        )
        assert isinstance(p, Planner), name
        plan = p.plan(space.sample(5, np.random.default_rng(1)), np.arange(5.0), np.ones(5, bool), None)
        assert plan.targets.shape == (5, 2) and np.all((plan.targets >= 0) & (plan.targets <= 1)), name
        assert cls is registry.planner_class(name)


def test_planner_swarm_is_bmo_and_gso_bit_for_bit():
    field = get_field("three-peaks")
    cfg = BMOCfg(step_size=0.05)
    a = Swarm(field, 20, cfg, seed=3).run(30)
    b = PlannerSwarm(field, 20, "bmo", bmo=cfg, seed=3).run(30)
    assert np.array_equal(a.positions, b.positions)
    g = GSOSwarm(field, 20, GSOCfg(step_size=0.05), seed=3).run(30)
    h = PlannerSwarm(field, 20, "gso", bmo=cfg, seed=3).run(30)
    assert np.array_equal(g.positions, h.positions) and np.array_equal(g.luciferin, h.uv)


def test_pso_on_a_ring_climbs_in_optimize():
    out = optimize("three-peaks", agents=30, iterations=300, algorithm="pso", step_size=0.1, seed=1)
    assert out.summary["algorithm"] == "pso" and out.summary["peaks_captured"] >= 1
    assert ring(5, 1).sum(axis=1).tolist() == [2] * 5 and not ring(5, 1).diagonal().any()


def test_pso_stays_inside_and_a_stopped_robot_stays():
    space = Box(np.zeros(2), np.ones(2))
    p = PSOPlanner(None, space=space, dim=2, n=6, rng=np.random.default_rng(0), step_size=0.3)
    x = space.sample(6, np.random.default_rng(2))
    alive = np.array([True] * 5 + [False])
    for _ in range(20):
        plan = p.plan(x, -np.sum((x - 0.9) ** 2, axis=1), alive, None)
        assert np.all(np.linalg.norm(plan.moves, axis=1) <= 0.3 + 1e-12)
        assert np.array_equal(plan.targets[5], x[5])
        x = plan.targets
    assert np.all((x >= 0) & (x <= 1))


@pytest.mark.parametrize("name", ["bmo", "niching", "gso", "pso"])
def test_every_planner_flies_a_bflybot_mission_without_contact(name):
    m = load_mission("bflybot_two_lamps", [*SMALL, f"planner.name={name}"])
    run = run_mission(m, seed=1)
    s = run.summary()
    assert s["collisions"] == 0 and s["iterations"] == 4
    assert np.all(np.isfinite(run.uv))
    moved = np.linalg.norm(run.records[-1].positions - run.records[0].positions, axis=1)
    assert moved.max() > 0.01


def _physical_missions() -> list[str]:
    from bmo3d.mission.load import builtin_missions
    from bmo3d.sim.kinds import kind_spec

    return [n for n in sorted(builtin_missions()) if kind_spec(load_mission(n).vehicles.type).physics]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bmo", "niching", "gso", "pso"])
@pytest.mark.parametrize("mission", _physical_missions())
def test_every_planner_flies_every_physical_mission_without_contact(mission, name):
    """The issue's promise: the four built-in planners each fly every built-in mission with MuJoCo
    physics (its own swarm, two iterations) through the safety layer, with no contact between robots
    and every robot inside the arena (5 cm: a body's overshoot past a target on the wall)."""
    m = load_mission(mission, ["iterations=2", f"planner.name={name}"])
    run = run_mission(m, seed=0)
    s = run.summary()
    assert s["iterations"] == 2 and s["collisions"] == 0, s
    assert s["min_separation_m"] > 0
    pos = run.records[-1].positions
    assert np.isfinite(pos).all()
    inside = pos[:, : run.planner.dim]
    assert np.abs(run.planner.space.contain(inside) - inside).max() < 0.05  # within 5 cm of the arena


def test_pso_table_is_validated_with_the_file_and_key():
    with pytest.raises(BmoInputError, match=r"planner\.chi: expected a number in \(0, 1\], got 2"):
        load_mission("bflybot_one_lamp", ["planner.name=pso", "planner.chi=2.0"])
    with pytest.raises(BmoInputError, match=r"planner\.nope: unknown key"):
        load_mission("bflybot_one_lamp", ["planner.name=pso", "planner.nope=1"])
    with pytest.raises(BmoInputError, match=r"planner\.b1: unknown key; the planner 'bmo' takes only name"):
        load_mission("bflybot_one_lamp", ["planner.b1=0.2"])
    with pytest.raises(BmoInputError, match=r"planner\.name: expected one of 'bmo', 'niching', 'gso', 'pso'"):
        load_mission("bflybot_one_lamp", ["planner.name=annealing"])
    with pytest.raises(BmoInputError, match=r"planner\.name: cannot load the planner 'no_such_mod:X'"):
        load_mission("bflybot_one_lamp", ["planner.name=no_such_mod:X"])
    m = load_mission("bflybot_one_lamp", ["planner.name=pso", "planner.c1=1.5"])
    assert m.planner.config.c1 == 1.5 and m.planner.config.c2 == 2.05


PLUGIN = '''
"""A tiny planner plugin: every robot steps toward the best reading it heard."""
from dataclasses import dataclass
import numpy as np
from bmo3d.algorithm.plan import Plan, PlanState


@dataclass(frozen=True)
class Cfg:
    gain: float = 0.5


class Greedy:
    Config = Cfg
    seen = []

    def __init__(self, config, *, space, dim, n, rng, step_size):
        self.config, self.space, self.step = config or Cfg(), space, step_size
        self.state = PlanState(np.zeros(n), np.full(n, step_size), np.zeros((n, dim)))

    def plan(self, estimates, fitness, alive, radio):
        n = len(estimates)
        inbox = radio.broadcast(alive, "greedy", pos=estimates, fit=fitness)
        rx = np.where(inbox.valid, inbox["fit"], -np.inf)
        j = np.argmax(rx, axis=1)
        follow = rx[np.arange(n), j] > fitness
        mates = np.where(follow[:, None], inbox["pos"][np.arange(n), j], estimates)
        targets = self.space.toward(estimates, mates, self.config.gain * self.step)
        type(self).seen.append((estimates.shape, radio))
        lm = np.where(follow, j, np.arange(n))
        self.state = PlanState(np.asarray(fitness, float), self.state.steps, targets - estimates)
        return Plan(self.state, fitness, lm, targets, targets - estimates, mates)
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A distribution ``greedy-planner`` on sys.path with its .dist-info and a ``bmo3d.planners`` entry point."""
    (tmp_path / "greedy_planner.py").write_text(textwrap.dedent(PLUGIN))
    info = tmp_path / "greedy_planner-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: greedy-planner\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bmo3d.planners]\ngreedy = greedy_planner:Greedy\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    sys.modules.pop("greedy_planner", None)


def test_an_installed_plugin_flies_a_mission(plugin):
    assert "greedy" in registry.names()
    m = load_mission("bflybot_two_lamps", [*SMALL, "planner.name=greedy", "planner.gain=0.8"])
    run = run_mission(m, seed=0)
    cls = registry.planner_class("greedy")
    assert cls.__module__ == "greedy_planner" and m.planner.config.gain == 0.8
    assert len(cls.seen) == 4 and cls.seen[0][0] == (4, 2)  # estimates in the planning dimension only
    assert run.summary()["collisions"] == 0
    with pytest.raises(BmoInputError, match=r"planner\.gain: expected a number"):
        load_mission("bflybot_two_lamps", ["planner.name=greedy", "planner.gain=true"])


def test_a_planner_by_module_and_class(plugin):
    m = load_mission("bflybot_one_lamp", [*SMALL, "planner.name=greedy_planner:Greedy"])
    assert run_mission(m, seed=0).summary()["collisions"] == 0
