"""The radio (bmo3d.sim.comms): loss, range, latency and stopped robots."""

import numpy as np

from bmo3d.mission.schema import CommsCfg
from bmo3d.sim.comms import Channel


def test_channel_loss_range_and_latency():
    n = 50
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 10, (n, 3))
    alive = np.ones(n, dtype=bool)
    lossy = Channel(n, CommsCfg(loss=0.3), np.random.default_rng(0))
    box = lossy.broadcast(alive, pos, uv=np.arange(n, dtype=float))
    assert box.valid.diagonal().sum() == 0
    assert 0.25 < 1 - box.valid.sum() / (n * (n - 1)) < 0.35
    ranged = Channel(n, CommsCfg(range=3.0), np.random.default_rng(0)).broadcast(alive, pos, uv=np.zeros(n))
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    assert (d[ranged.valid] <= 3.0).all() and ranged.valid.sum() > 0
    late = Channel(n, CommsCfg(latency=2), np.random.default_rng(0))
    got = [late.broadcast(alive, pos, uv=np.full(n, float(k))) for k in range(4)]
    assert not got[0].valid.any() and not got[1].valid.any()
    assert got[2]["uv"][0, 0] == 0.0 and got[3]["uv"][0, 0] == 1.0  # two rounds late
    dead = alive.copy()
    dead[7] = False
    box = Channel(n, CommsCfg(), np.random.default_rng(0)).broadcast(dead, pos, uv=np.zeros(n))
    assert not box.valid[:, 7].any()  # a stopped robot sends nothing
