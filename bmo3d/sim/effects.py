"""The aerodynamic effects of one world, chosen once at construction from its :class:`PhysicsCfg`.

:class:`Effects` hands each robot's driver one world-frame force, which the driver adds at every physics
step where it writes its own wrench; the force is recomputed every ``every`` steps (the kind's
position-loop period: 20 ms for quadrotors, 10 ms for Crazyflies), the wind every
:data:`WIND_PERIOD_S` (its turbulence and gusts change over seconds): the ground effect's
extra thrust along the body's z, the downwash from the drones above, the drag of the wind, a water
current's pull, and the battery's sag, which lowers each driver's top rotor thrust. Models:
:mod:`bmo3d.sim.aero`, :mod:`bmo3d.sim.wind`, :mod:`bmo3d.sim.battery`. Each robot's kind says
which effects it can feel (``Kind.effects``); the mission refuses the others.
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.cells import NearPairs
from bmo3d.core.conventions import GRAVITY
from bmo3d.sim.aero import downwash_cutoff, downwash_kernel, downwash_reach, rotor_kernel
from bmo3d.sim.battery import RHO_AIR, Battery
from bmo3d.sim.kinds import Kind
from bmo3d.sim.physics_cfg import PhysicsCfg, refused_effect
from bmo3d.sim.wind import WindField

#: How often the wind at each robot is drawn anew (s).
WIND_PERIOD_S = 0.1


def effects_rng(seed: int) -> np.random.Generator:
    """The wind's generator of a run: the next sibling of the run's four streams (mission_world.run_rngs)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(4,)))


class Effects:
    """The effects on N robots of one kind; :meth:`apply` before the controllers' step."""

    def __init__(self, cfg: PhysicsCfg, kind: Kind, driver, n: int, dt: float, seed: int = 0):
        refusal = refused_effect(cfg, kind)
        if refusal is not None:
            raise ValueError(refusal)
        self.cfg, self.kind, self.driver, self.n, self.dt = cfg, kind, driver, n, dt
        self.every = int(getattr(driver.p, "outer_every", 10))
        self.wind_every = max(self.every, int(round(WIND_PERIOD_S / dt / self.every)) * self.every)
        self._wind_f = np.zeros((n, 3))
        self.force_w = np.zeros((n, 3))  # (N, 3) the effects' summed force now
        self.ground_gain = np.zeros(n)  # (N,) T / T_free - 1
        self.downwash_n = np.zeros(n)  # (N,) downward push, newtons
        self.wind_w = np.zeros((n, 3))  # (N, 3) the air's velocity at each robot
        aero = kind.aero
        self._aero = aero
        self.wind = WindField(cfg.wind, effects_rng(seed)) if cfg.wind else None
        self.current_w = None
        if cfg.current:
            a = np.deg2rad(cfg.current.direction_deg)
            self.current_w = cfg.current.speed * np.array([np.cos(a), np.sin(a), 0.0])
        self.battery = None
        if cfg.battery and aero is not None:
            b, spec = cfg.battery, aero.battery
            self.battery = Battery(
                spec,
                n,
                cells=spec.cells if b.cells is None else b.cells,
                capacity_mah=spec.capacity_mah if b.capacity_mah is None else b.capacity_mah,
                resistance=spec.resistance_ohm if b.resistance_ohm is None else b.resistance_ohm,
                charge=b.charge,
            )
            self._f_nominal = float(driver.p.thrust_max)
        self._reach, self._cutoff = (0.0, 0.0), 0.0
        self._beside = NearPairs()  # the pairs within the downwash's horizontal reach, listed again as drones move
        if cfg.downwash and aero is not None:
            weight = float(np.min(driver.mass)) * GRAVITY if n else 1.0
            top = 4.0 * float(driver.p.thrust_max)
            self._reach = downwash_reach(aero.rotor_radius, aero.downwash, weight, top)
            self._cutoff = downwash_cutoff(weight, top)
        # the rotors' effects, one compiled pass (bmo3d.sim.aero.rotor_kernel) into these buffers
        self._rotors = aero is not None and (cfg.ground_effect or cfg.downwash or self.battery is not None)
        self._body = np.asarray(driver.scene.root_body_ids, dtype=np.int64) if self._rotors else None
        self._force = np.zeros((n, 3))  # (N, 3) the summed force being built
        self._total = np.zeros(n)  # (N,) each drone's rotor thrust, N
        self._power = np.zeros(n)  # (N,) the battery's draw, W
        self._power_k = (0.0, 0.0)  # induced power's factor and the avionics' draw
        self._pos, self._xy = np.zeros((n, 3)), np.zeros((n, 2))  # (N, 3), (N, 2) the positions, from that pass
        if self.battery is not None and aero is not None:
            spec = aero.battery
            momentum = np.sqrt(2.0 * RHO_AIR * np.pi * aero.rotor_radius**2)  # induced power = T^1.5 / this
            self._power_k = (1.0 / (momentum * spec.efficiency), spec.avionics_w)

    def apply(self, data, st, step: int) -> None:
        """Every ``every`` steps: the effects' force on every robot, handed to the driver."""
        if step % self.every == 0:
            self._update(data, st, step % self.wind_every == 0)
            self.driver.set_external_force(self.force_w)

    def _update(self, data, st, wind_now: bool) -> None:
        f = self._force
        aero, drv = self._aero, self.driver
        if aero is not None and self._rotors:
            xpos, xmat = data.xpos, data.xmat
            coeff = aero.ground_coeff if self.cfg.ground_effect else 0.0
            t, pw = self._total, self._power
            z_offset = aero.rotor_z - drv.ground_z
            rotor_kernel(
                drv.omega,
                drv.p.kf,
                xpos,
                xmat,
                self._body,
                z_offset,
                aero.rotor_radius,
                coeff,
                *self._power_k,
                t,
                self.ground_gain,
                pw,
                f,
                self._pos,
                self._xy,
            )
            pos = self._pos
            if self.battery is not None:
                self.battery.draw(pw, self.every * self.dt, self._f_nominal, drv.f_max)
            if self.cfg.downwash:
                c1, c2, c3 = aero.downwash
                dz_max, dxy_max = self._reach
                pairs = self._beside(self._xy, dxy_max)
                downwash_kernel(pos, pairs, t, aero.rotor_radius, c1, c2, c3, dz_max, self._cutoff, self.downwash_n, f)
        else:
            f[:] = 0.0
            pos = np.asarray(st.pos_w)
        if self.wind is not None:
            if wind_now:
                self.wind_w = self.wind.at(pos, float(data.time))
                self._wind_f = drv.wind_force_w(st, self.wind_w)
            f += self._wind_f
        if self.current_w is not None:
            f += drv.current_force_w(st, self.current_w)
        self.force_w = f

    def charge(self) -> np.ndarray | None:
        """(N,) each battery's remaining charge (fraction), or None without batteries."""
        return None if self.battery is None else self.battery.charge
