"""Crazyflie 2.x (Bitcraze): the quadrotor's dynamics and kernels with the Crazyflie's identified
constants and its firmware's Lee controller (``controller_lee.c``: geometric tracking on SE(3), Lee,
Leok and McClamroch, CDC 2010; a position PID and an attitude PD on SO(3), both at 500 Hz on board).

Where each constant comes from:

- mass 0.027 kg, inertia diag(1.4e-5, 1.4e-5, 2.17e-5) kg m^2, arm 0.0397 m, kf 3.16e-10 N/rpm^2,
  km 7.94e-12 N m/rpm^2, thrust-to-weight 2.25, prop radius 0.0231 m: gym-pybullet-drones'
  ``assets/cf2x.urdf`` (utiasDSL; it cites Foerster, "System identification of the Crazyflie 2.0 nano
  quadrocopter", ETH Zurich 2015, and Landry, MIT 2015). kf in (rad/s)^2: 3.16e-10 x (60 / 2 pi)^2.
- motor time constant 0.01 s: PyFlyt's ``models/vehicles/cf2x/cf2x.yaml`` (``tau``).
- linear drag: gym-pybullet-drones' ``drag_coeff_xy`` 9.1785e-7 and ``drag_coeff_z`` 10.311e-7
  N / (m/s) per rad/s of summed rotor speed, taken at hover (4 x 1 517 rad/s): 5.57e-3 and 6.26e-3 N/(m/s).
- controller: ``bitcraze/crazyflie-firmware src/modules/src/controller/controller_lee.c``: Kpos_P 9,
  Kpos_D 7, Kpos_I 5 (1/s^2, 1/s, 1/s^3 on acceleration), KR (0.0055, 0.0055, 0.01) N m/rad, Komega
  (0.0013, 0.0013, 0.002) N m s/rad. Our cascade ``a = kp_vel (clip(kp_pos e) - v) + ki int(e)`` is that
  PID with Kp = kp_vel kp_pos, Kd = kp_vel for a waypoint (zero desired velocity), the velocity clipped
  (the high-level commander's trajectories keep a Crazyswarm's drones slow). A waypoint jump is not
  the smooth trajectory the firmware tracks, so the integral winds up only where the error is under
  0.1 m (conditional integration), and holds at most 0.125 m s: an authority of 0.625 m/s^2, that of
  ``controller_mellinger.c``'s height integral (ki_z 0.05 x i_range_z 0.4 / mass 0.032). Left out:
  the attitude integral (KI), which trims a real airframe's asymmetry that this model does not have.
  The physics step is 2 ms: the firmware's 500 Hz attitude rate; the position loop runs every 5 steps
  (100 Hz, the rate of a Crazyswarm's motion-capture updates).
- payload: Bitcraze gives 15 g (the Crazyflie 2.1 product page); :data:`bmo3d.sim.kinds.KINDS` holds it.
"""

from __future__ import annotations

import numpy as np

from bmo3d.sim.quadrotor import QuadParams, QuadrotorDriver

_RPM2_TO_RAD2 = (60.0 / (2.0 * np.pi)) ** 2  # (rpm / (rad/s))^2
_KF = 3.16e-10 * _RPM2_TO_RAD2  # N / (rad/s)^2
_MASS = 0.027
_OMEGA_MAX = float(np.sqrt(2.25 * _MASS * 9.81 / 4.0 / _KF))  # thrust-to-weight 2.25
_OMEGA_HOVER = float(np.sqrt(_MASS * 9.81 / 4.0 / _KF))
_XY = 0.0397 / np.sqrt(2.0)

#: The Crazyflie 2.x's constants and its firmware's Lee gains (sources in the module docstring).
CRAZYFLIE = QuadParams(
    mass=_MASS,
    inertia=(1.4e-5, 1.4e-5, 2.17e-5),
    rotor_xy=((_XY, -_XY), (-_XY, _XY), (_XY, _XY), (-_XY, -_XY)),
    kf=_KF,
    km_over_kf=7.94e-12 / 3.16e-10,
    omega_max=_OMEGA_MAX,
    tau_up=0.01,
    tau_down=0.01,
    drag_b=(9.1785e-7 * 4 * _OMEGA_HOVER, 9.1785e-7 * 4 * _OMEGA_HOVER, 10.311e-7 * 4 * _OMEGA_HOVER),
    rest_height=0.015,
    kp_pos=9.0 / 7.0,
    kp_vel=7.0,
    v_max_xy=1.0,
    v_max_z=0.5,
    tilt_max=0.5,
    outer_every=5,
    ki_pos=5.0,
    i_limit=0.125,
    i_band=0.1,
    k_R=(0.0055, 0.0055, 0.01),
    k_omega=(0.0013, 0.0013, 0.002),
)


class CrazyflieDriver(QuadrotorDriver):
    """N Crazyflies: :class:`~bmo3d.sim.quadrotor.QuadrotorDriver` with :data:`CRAZYFLIE`."""

    kind = "crazyflie"
    params = CRAZYFLIE
