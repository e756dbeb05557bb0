"""The broadcast channel (the paper's ZigBee): range, per-link loss and latency.

Every iteration each working robot broadcasts a message; the channel decides, per link, whether
it arrives. A robot decides only from what it received. Messages are kept as (N, N) tables:
row i holds what robot i received from each j this iteration, with ``valid[i, j]`` marking arrival.

A channel that loses nothing and delays nothing says who hears whom without those tables
(:meth:`Channel.links`): everyone, or neighbour lists within its range, O(N k) in time and memory.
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

    @property
    def ideal(self) -> bool:
        """Nothing lost, nothing late: every message a robot in range sends arrives this round."""
        return self.cfg.latency == 0 and self.cfg.loss == 0 and self.extra_loss == 0 and not any(self._queues.values())

    def links(self, senders_alive: np.ndarray, positions_w: np.ndarray, rounds: int = 1) -> Links | None:
        """Who hears whom this round when the channel is :attr:`ideal` (else ``None``: use
        :meth:`broadcast`), counted as ``rounds`` broadcasts of every working robot. What every
        message carries is then what its sender holds now, so no table is needed."""
        if not self.ideal:
            return None
        n = self.n
        alive = np.asarray(senders_alive, dtype=bool)
        if self.cfg.range is None:
            links, delivered = Links(), int(alive.sum()) * (n - 1)
        else:
            links, delivered = _links_in_range(alive, positions_w, self.cfg.range)
        self.sent += rounds * int(alive.sum()) * (n - 1)
        self.delivered += rounds * delivered
        return links


@dataclass
class Links:
    """Who hears whom on an ideal channel: every working robot hears every other working one
    (``indptr`` is None), or robot i hears the working ``indices[indptr[i]:indptr[i + 1]]`` (sorted)."""

    indptr: np.ndarray | None = None
    indices: np.ndarray | None = None


def _links_in_range(alive: np.ndarray, positions_w: np.ndarray, radius: float) -> tuple[Links, int]:
    """Neighbour lists of the pairs within ``radius`` (the same test as the tables': norm <= radius),
    working senders only, and how many links that is counting dead receivers (the tables' ``valid``)."""
    n = len(positions_w)
    p = np.ascontiguousarray(positions_w, dtype=float)
    from scipy.spatial import KDTree  # here, not at import: scipy.spatial costs ~40 MB

    pairs = KDTree(p).query_pairs(float(radius) * (1.0 + 1e-9) + 1e-300, output_type="ndarray")  # then exactly
    keep = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1) <= radius
    i, j = pairs[keep, 0], pairs[keep, 1]
    rows, cols = np.concatenate([i, j]), np.concatenate([j, i])  # both directions of each link
    live = alive[cols]
    delivered = int(np.count_nonzero(live))
    codes = np.sort(rows[live].astype(np.int64) * n + cols[live])  # by receiver, then by sender
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(codes // n, minlength=n), out=indptr[1:])
    return Links(indptr, codes % n), delivered


def _table(values: np.ndarray, n: int) -> np.ndarray:
    """Row i of the result is what i would receive from every j: the senders' values repeated."""
    return np.broadcast_to(values[None, ...], (n,) + values.shape)
