"""Cost that grows with the swarm, not its square: the radio's neighbour lists against its tables, memory
at 2N against N, and the shape of ``bmo3d bench scale``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from bmo3d.algorithm.planner import _choose_received
from bmo3d.algorithm.protocol import bind
from bmo3d.mission.schema import CommsCfg
from bmo3d.sim.comms import Channel


class _TablesOnly(Channel):
    """The same channel, always through its (N, N) tables."""

    def links(self, *args, **kwargs):
        return None


@pytest.mark.parametrize("seed", range(24))
def test_links_choose_the_same_lmates_as_the_tables(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    d = int(rng.integers(2, 4))
    est = rng.uniform(0, 10, (n, d))
    if seed % 4 == 0:
        est[1] = est[0]  # two estimates on one point
    true = np.column_stack([est[:, :2] + rng.normal(0, 0.1, (n, 2)), rng.normal(0, 0.1, n)])
    uv = rng.uniform(0, 5, n)
    uv[:3] = 0.0
    fit = rng.uniform(0, 1, n)
    alive = rng.random(n) > (0.2 if seed % 2 else 0.0)
    radius = None if seed % 3 == 0 else float(rng.uniform(0.5, 4.0))
    fast = Channel(n, CommsCfg(range=radius), np.random.default_rng(0))
    slow = _TablesOnly(n, CommsCfg(range=radius), np.random.default_rng(0))
    bound_fast, bound_slow = bind(fast, true), bind(slow, true)
    assert bound_fast is not None and bound_slow is not None
    got = _choose_received(bound_fast, uv, fit, est, alive)
    want = _choose_received(bound_slow, uv, fit, est, alive)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert (fast.sent, fast.delivered) == (slow.sent, slow.delivered)


def test_a_lossy_or_late_channel_keeps_its_tables():
    pos = np.zeros((5, 3))
    alive = np.ones(5, dtype=bool)
    assert Channel(5, CommsCfg(loss=0.1), np.random.default_rng(0)).links(alive, pos) is None
    assert Channel(5, CommsCfg(latency=1), np.random.default_rng(0)).links(alive, pos) is None
    faulty = Channel(5, CommsCfg(), np.random.default_rng(0))
    faulty.extra_loss = 0.5
    assert faulty.links(alive, pos) is None


def _memory(sizes: list[tuple[str, int]]) -> list[int]:
    code = (
        "import json; from bmo3d.bench.scale import memory_at; "
        f"print(json.dumps([memory_at(k, n)['bytes'] for k, n in {sizes!r}]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_memory_at_twice_the_swarm_is_at_most_2_2_times():
    """Every byte numpy, Python and MuJoCo hold for a run at N and at 2N (counted exactly, in a fresh
    process: tracemalloc and MuJoCo's buffer sizes), for point agents and Bflybots."""
    cases = [("point", 300), ("bflybot", 40)]
    got = _memory([c for kind, n in cases for c in ((kind, n), (kind, 2 * n))])
    for k, (kind, n) in enumerate(cases):
        small, large = got[2 * k], got[2 * k + 1]
        assert large <= 2.2 * small, (kind, n, small, large)


def test_bench_scale_reports_every_stage_and_its_exponent():
    from bmo3d.bench.scale import STAGES, bench_scale, format_table

    r = bench_scale(("point",), (20, 60))
    assert [x["robots"] for x in r["rows"]] == [20, 60]
    for x in r["rows"]:
        assert "error" not in x, x
        assert set(x["stage_s_per_sim_s"]) == set(STAGES)
        assert x["iterations"] > 0 and x["peak_rss_mb"] > 0 and x["setup_s"] >= 0
    e = r["exponents"]["point"]
    assert set(STAGES) <= set(e) and isinstance(e["loop"], float)
    assert "exponent" in format_table(r)
