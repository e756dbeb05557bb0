"""Flight batteries: a LiPo pack whose voltage sags as it drains, lowering the rotors' top thrust.

Each cell follows Tremblay and Dessaint's battery model (World Electric Vehicle Journal 3, 2009; the
model of MATLAB's ``Battery`` block): open-circuit voltage ``E0 - K Q / (Q - q) + A exp(-B q)`` at
charge drawn q of capacity Q, its parameters fitted, as the paper does, to three points of a
discharge curve: full (4.2 V), the end of the exponential zone (3.95 V at 10 % drawn) and the end of
the nominal zone (3.7 V at 80 % drawn), a generic LiPo cell's. The pack's terminal voltage is
``cells * (E(q) - R i)`` with the current i that delivers the power drawn; the rotors' top speed is
proportional to it, so the top thrust scales as ``(V / V_full)^2``. The power is the rotors' ideal
induced power (momentum theory, ``T^1.5 / sqrt(2 rho A)`` each) over an efficiency, plus the avionics.
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.jit import kernel
from bmo3d.sim.kinds import BatterySpec

RHO_AIR = 1.225  # kg/m^3, sea level
V_FULL, V_EXP, V_NOM = 4.2, 3.95, 3.7  # V per cell
Q_EXP, Q_NOM = 0.1, 0.8  # fractions of the capacity drawn at the two knees


def cell_params(capacity_ah: float) -> tuple[float, float, float, float]:
    """(E0 V, K V, A V, B 1/Ah) of a cell of ``capacity_ah`` from the three points above."""
    q_exp, q_nom = Q_EXP * capacity_ah, Q_NOM * capacity_ah
    a = V_FULL - V_EXP
    b = 3.0 / q_exp
    k = (V_FULL - V_NOM + a * (np.exp(-b * q_nom) - 1.0)) * (capacity_ah - q_nom) / q_nom
    return V_FULL + k - a, k, a, b


def open_circuit_voltage(drawn_ah, capacity_ah: float) -> np.ndarray:
    """Per-cell open-circuit voltage (V, >= 0) after ``drawn_ah`` of ``capacity_ah``."""
    e0, k, a, b = cell_params(capacity_ah)
    q = np.minimum(np.asarray(drawn_ah, dtype=float), capacity_ah * (1.0 - 1e-9))
    return np.maximum(e0 - k * capacity_ah / (capacity_ah - q) + a * np.exp(-b * q), 0.0)


def induced_power(thrust: np.ndarray, rotor_radius: float) -> np.ndarray:
    """(N,) ideal induced power (W) of rotors giving ``thrust`` (N, 4) newtons (momentum theory)."""
    area = np.pi * rotor_radius**2
    return (np.maximum(thrust, 0.0) ** 1.5).sum(axis=1) / np.sqrt(2.0 * RHO_AIR * area)


@kernel
def draw_kernel(
    drawn, power, dt, cells, capacity, resistance, e0, k, a, b, current, voltage, f_nominal, f_max
):  # pragma: no cover
    """:meth:`Battery.draw` for N packs in place: ``drawn`` (Ah), ``current`` (A) and ``voltage`` (V)
    after delivering ``power`` (N,; W) for ``dt`` s; and, unless ``f_max`` is empty, ``f_max = f_nominal
    (V / V_full)^2``. The open-circuit voltage is :func:`open_circuit_voltage`'s with :func:`cell_params`'
    ``(e0, k, a, b)``."""
    r = cells * resistance
    v_full = cells * V_FULL
    q_top = capacity * (1.0 - 1e-9)
    for i in range(drawn.shape[0]):
        q = min(drawn[i], q_top)
        e = cells * max(e0 - k * capacity / (capacity - q) + a * np.exp(-b * q), 0.0)
        p = max(power[i], 0.0)
        if r > 0.0:
            amps = (e - np.sqrt(max(e * e - 4.0 * r * p, 0.0))) / (2.0 * r)
        else:
            amps = p / max(e, 1e-9)
        current[i] = amps
        v = max(e - r * amps, 0.0)
        voltage[i] = v
        drawn[i] = min(drawn[i] + amps * dt / 3600.0, capacity)
        if f_max.shape[0]:
            f_max[i] = f_nominal * (v / v_full) ** 2


class Battery:
    """N packs of one kind: charge drawn, voltage and current, stepped by :meth:`draw`."""

    def __init__(self, spec: BatterySpec, n: int, cells: int, capacity_mah: float, resistance: float, charge: float):
        self.spec = spec
        self.cells = int(cells)
        self.capacity_ah = float(capacity_mah) / 1000.0
        self.resistance = float(resistance)
        self._cell = cell_params(self.capacity_ah)  # (E0, K, A, B) of one cell
        self.drawn_ah = np.full(n, (1.0 - float(charge)) * self.capacity_ah)  # (N,)
        self.drawn_at_start_ah = self.drawn_ah.copy()  # (N,) a pack may start part-charged
        self.current = np.zeros(n)  # (N,) A
        self.voltage = self.cells * open_circuit_voltage(self.drawn_ah, self.capacity_ah)  # (N,) V

    @property
    def charge(self) -> np.ndarray:
        """(N,) remaining charge, a fraction of the capacity."""
        return np.clip(1.0 - self.drawn_ah / self.capacity_ah, 0.0, 1.0)

    @property
    def consumed_mah(self) -> np.ndarray:
        """(N,) charge drawn since the start, mAh (MAVLink's BATTERY_STATUS ``current_consumed``)."""
        return (self.drawn_ah - self.drawn_at_start_ah) * 1000.0

    @property
    def v_full(self) -> float:
        return self.cells * V_FULL

    def draw(self, power_w: np.ndarray, dt: float, f_nominal: float = 0.0, f_max: np.ndarray | None = None) -> None:
        """Deliver ``power_w`` (N,) for ``dt`` s: the current from ``P = i (n E - n R i)`` (capped where
        the pack cannot deliver it), the sagged voltage, the charge drawn (:func:`draw_kernel`). With
        ``f_max`` (N,), it is set to ``f_nominal`` times :meth:`thrust_scale` in the same pass."""
        e0, k, a, b = self._cell
        out = np.empty(0) if f_max is None else f_max
        p = np.ascontiguousarray(power_w, dtype=float)
        draw_kernel(
            self.drawn_ah,
            p,
            dt,
            self.cells,
            self.capacity_ah,
            self.resistance,
            e0,
            k,
            a,
            b,
            self.current,
            self.voltage,
            f_nominal,
            out,
        )

    def thrust_scale(self) -> np.ndarray:
        """(N,) top thrust over the nominal one: (V / V_full)^2."""
        return (self.voltage / self.v_full) ** 2
