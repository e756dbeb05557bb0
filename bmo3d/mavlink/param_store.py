"""Each simulated vehicle's own parameters: one row per vehicle, one column per parameter the simulator owns.

A PARAM_SET to system 3 changes row 2 only, as on a swarm of real autopilots. ``store[i]`` is vehicle
``i``'s parameters as a mapping (what :class:`~bmo3d.mavlink.profiles.Profile`'s rules read);
``store.column(name)`` is one parameter across the swarm; :attr:`ParamStore.dirty` lists the rows
changed since the autopilot last derived its per-vehicle limits from them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, MutableMapping

import numpy as np


class VehicleParams(MutableMapping[str, float]):
    """One vehicle's parameters, read and written through its row of a :class:`ParamStore`."""

    def __init__(self, store: ParamStore, i: int):
        self._store, self._i = store, i

    def __getitem__(self, name: str) -> float:
        return float(self._store.values[self._i, self._store.index[name]])

    def __setitem__(self, name: str, value: float) -> None:
        self._store.set(self._i, name, value)

    def __delitem__(self, name: str) -> None:
        raise TypeError("a vehicle's parameters cannot be removed")

    def __iter__(self) -> Iterator[str]:
        return iter(self._store.names)

    def __len__(self) -> int:
        return len(self._store.names)


class ParamStore:
    """(N, P) parameter values of ``n`` vehicles, all starting from ``initial``."""

    def __init__(self, n: int, initial: Mapping[str, float]):
        self.names = list(initial)
        self.index = {name: k for k, name in enumerate(self.names)}
        self.values = np.tile(np.array([float(initial[k]) for k in self.names]), (n, 1))  # (N, P)
        self.dirty: set[int] = set(range(n))  # rows whose derived limits are stale
        self._views = [VehicleParams(self, i) for i in range(n)]

    def __getitem__(self, i: int) -> VehicleParams:
        return self._views[i]

    def __len__(self) -> int:
        return len(self._views)

    def set(self, i: int, name: str, value: float) -> None:
        """Vehicle ``i``'s parameter ``name`` is ``value`` from now."""
        self.values[i, self.index[name]] = float(value)
        self.dirty.add(i)

    def column(self, name: str) -> np.ndarray:
        """(N,) parameter ``name`` of every vehicle (a view)."""
        return self.values[:, self.index[name]]
