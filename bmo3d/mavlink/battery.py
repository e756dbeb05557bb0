"""The simulated vehicles' batteries: a 4S LiPo per vehicle that drains with the current it draws, or,
when the mission models batteries in the physics (``[physics.battery]``), the world's own (:func:`from_physics`).

The current is a constant per state (flying, armed on the ground, disarmed), so a flight of a few
minutes takes a few percent: enough for a ground station to show a battery going down, without a
model of the motors. Arrays are one entry per vehicle.
"""

from __future__ import annotations

import numpy as np

CELLS = 4
CELL_FULL_V, CELL_EMPTY_V = 4.2, 3.5
CAPACITY_MAH = 5000.0
#: Current (A) flying, armed on the ground (or driving), and disarmed (the electronics).
CURRENT_A = {"flying": 15.0, "armed": 2.0, "idle": 0.5}


class Batteries:
    """Charge used by each of ``n`` batteries; :meth:`drain` integrates, :meth:`state` reports."""

    def __init__(self, n: int):
        self.used_mah = np.zeros(n)  # (N,)
        self.last_t: float | None = None

    def current_a(self, armed: np.ndarray, in_air: np.ndarray) -> np.ndarray:
        return np.where(in_air, CURRENT_A["flying"], np.where(armed, CURRENT_A["armed"], CURRENT_A["idle"]))

    def drain(self, now: float, armed: np.ndarray, in_air: np.ndarray) -> None:
        if self.last_t is not None and now > self.last_t:
            amps = self.current_a(armed, in_air)
            self.used_mah = np.minimum(self.used_mah + amps * (now - self.last_t) / 3.6, CAPACITY_MAH)
        self.last_t = now

    def state(self, armed: np.ndarray, in_air: np.ndarray) -> dict:
        """Voltage (mV), current (cA), consumed (mAh), remaining (%) and cell voltage (mV) per vehicle."""
        left = 1.0 - self.used_mah / CAPACITY_MAH  # (N,) 0..1
        cell_v = CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * left
        return {
            "cells": CELLS,
            "cell_mv": np.round(cell_v * 1000),
            "voltage_mv": np.round(cell_v * CELLS * 1000),
            "current_ca": np.round(self.current_a(armed, in_air) * 100),
            "consumed_mah": np.round(self.used_mah),
            "remaining": np.clip(np.round(100 * left), 0, 100),
        }


def from_physics(
    charge: np.ndarray, volts: np.ndarray, amps: np.ndarray, cells: int, consumed_mah: np.ndarray | None = None
) -> dict:
    """The world's batteries (``[physics.battery]``: (N,) charge 0-1, volts, amps, mAh drawn since the start) in
    :meth:`Batteries.state`'s form; without ``consumed_mah`` it is -1, as MAVLink says an unknown one."""
    n_cells = min(int(cells), 10)
    return {
        "cells": n_cells,
        "cell_mv": np.minimum(np.round(np.asarray(volts, float) / cells * 1000), 65534),
        "voltage_mv": np.minimum(np.round(np.asarray(volts, float) * 1000), 65534),
        "current_ca": np.round(np.asarray(amps, float) * 100),
        "consumed_mah": np.full(len(charge), -1.0) if consumed_mah is None else np.round(consumed_mah),
        "remaining": np.clip(np.round(100 * np.asarray(charge, float)), 0, 100),
    }
