"""The broadcast channel (the paper's ZigBee): range, per-link loss and latency.

Every iteration each working robot broadcasts a message; the channel decides, per link, whether
it arrives. A robot decides only from what it received. Messages are kept as (N, N) tables:
row i holds what robot i received from each j this iteration, with ``valid[i, j]`` marking arrival.
"""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass

import numpy as np


@dataclass
class Inbox:
    """What every robot received this round: ``valid`` (N, N) bool and per-field tables (N, N, ...)."""

    valid: np.ndarray
    tables: dict

    def __getitem__(self, key) -> np.ndarray:
        return self.tables[key]


class Channel:
    """A lossy broadcast channel with optional range and latency (in rounds)."""

    def __init__(self, n: int, cfg, rng: np.random.Generator):
        self.n = n
        self.cfg = cfg
        self.rng = rng
        self.extra_loss = 0.0  # faults add loss on top of cfg.loss
        self._queues: defaultdict[str, deque] = defaultdict(deque)  # one per kind of message
        self.sent = 0
        self.delivered = 0

    def broadcast(self, senders_alive: np.ndarray, positions_w: np.ndarray, kind: str = "message", **fields) -> Inbox:
        """Every alive robot sends a message of ``kind`` with ``fields`` (each (N, ...)); the inbox.

        Range is checked on true positions ``positions_w`` (radio physics). With latency L, the
        messages of a kind delivered now are those of that kind sent L iterations (calls) ago.
        """
        n = self.n
        queue = self._queues[kind]
        queue.append((senders_alive.copy(), {k: np.asarray(v).copy() for k, v in fields.items()}))
        if len(queue) <= self.cfg.latency:
            return Inbox(np.zeros((n, n), dtype=bool), {k: _table(np.asarray(v), n) for k, v in fields.items()})
        alive, sent = queue.popleft()
        valid = np.broadcast_to(alive[None, :], (n, n)).copy()
        np.fill_diagonal(valid, False)
        if self.cfg.range is not None:
            d = np.linalg.norm(positions_w[:, None, :] - positions_w[None, :, :], axis=2)
            valid &= d <= self.cfg.range
        loss = 1.0 - (1.0 - self.cfg.loss) * (1.0 - self.extra_loss)
        if loss > 0:
            valid &= self.rng.random((n, n)) >= loss
        self.sent += int(alive.sum()) * (n - 1)
        self.delivered += int(valid.sum())
        return Inbox(valid, {k: _table(v, n) for k, v in sent.items()})


def _table(values: np.ndarray, n: int) -> np.ndarray:
    """Row i of the result is what i would receive from every j: the senders' values repeated."""
    return np.broadcast_to(values[None, ...], (n,) + values.shape)
