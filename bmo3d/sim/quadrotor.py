"""X quadrotor (PX4 X500 class): cascaded position -> velocity -> attitude (geometric, Lee et al.) ->
torque controller, motor mixing with saturation, first-order motor lag and linear rotor drag.

The summed rotor wrench is written straight into the free joint's generalised force,
``data.qfrc_applied`` (force in the world frame, torque in the body frame: the body's inertial frame
sits at its origin, so this is exactly the wrench at the centre of mass, without the Jacobian products
MuJoCo spends on ``xfrc_applied``, ~28% of a bare step at 1 000 vehicles; per-rotor site actuators
make the step cost grow with the square of the swarm). Pure kernels take and return arrays with the
batch axis first; ``QuadrotorDriver`` is the thin stateful shell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmo3d.core.conventions import GRAVITY
from bmo3d.core.jit import kernel
from bmo3d.sim.mjcall import addresses, call_model_data, step_functions
from bmo3d.sim.state import RootState


@dataclass(frozen=True)
class QuadParams:
    """Physical constants (PX4 Gazebo x500, see models/quadrotor.xml) and controller gains."""

    mass: float = 2.0  # kg
    inertia: tuple[float, float, float] = (0.0216667, 0.0216667, 0.04)  # kg m^2
    rotor_xy: tuple = ((0.174, -0.174), (-0.174, 0.174), (0.174, 0.174), (-0.174, -0.174))  # m, body
    spin: tuple = (1.0, 1.0, -1.0, -1.0)  # +1 counter-clockwise seen from above
    kf: float = 8.54858e-06  # N / (rad/s)^2
    km_over_kf: float = 0.016  # m: yaw reaction torque per newton of thrust
    omega_max: float = 1000.0  # rad/s
    tau_up: float = 0.0125  # s, motor time constant spinning up
    tau_down: float = 0.025  # s, spinning down
    drag_b: tuple[float, float, float] = (0.25, 0.25, 0.10)  # N / (m/s), linear rotor drag, body axes
    rest_height: float = 0.12  # m, body origin above the ground when standing on the skids
    # controller
    kp_pos: float = 1.2  # 1/s
    kp_vel: float = 4.0  # 1/s
    v_max_xy: float = 2.0  # m/s
    v_max_z: float = 1.5  # m/s
    tilt_max: float = 0.5  # rad
    att_wn: float = 14.0  # rad/s, attitude loop natural frequency
    att_zeta: float = 0.8
    yaw_wn: float = 4.0  # rad/s
    outer_every: int = 5  # physics steps per position/velocity update (50 Hz at dt = 4 ms, as in PX4)
    ki_pos: float = 0.0  # 1/s^3, integral of the position error in the acceleration command (0: none)
    i_limit: float = 0.0  # m s, bound on each axis of that integral
    i_band: float = 0.0  # m, the integral grows only on axes whose error is within this (anti-windup)
    # attitude gains as torques (N m / rad, N m s / rad), as a firmware states them; None: from att_wn, att_zeta
    k_R: tuple[float, float, float] | None = None
    k_omega: tuple[float, float, float] | None = None

    @property
    def k_r(self) -> np.ndarray:
        if self.k_R is not None:
            return np.asarray(self.k_R) / np.asarray(self.inertia)
        return np.array([self.att_wn**2, self.att_wn**2, self.yaw_wn**2])

    @property
    def k_w(self) -> np.ndarray:
        if self.k_omega is not None:
            return np.asarray(self.k_omega) / np.asarray(self.inertia)
        return 2.0 * self.att_zeta * np.array([self.att_wn, self.att_wn, self.yaw_wn])

    @property
    def thrust_max(self) -> float:
        return self.kf * self.omega_max**2  # N per rotor

    def allocation(self) -> np.ndarray:
        """(4, 4) matrix mapping rotor thrusts to [T, tau_x, tau_y, tau_z] (body frame)."""
        xy = np.asarray(self.rotor_xy)
        return np.stack([np.ones(4), xy[:, 1], -xy[:, 0], -np.asarray(self.spin) * self.km_over_kf])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N, 3) arrays (np.cross is several times slower on small batches)."""
    return a.take(_C1, 1) * b.take(_C2, 1) - a.take(_C2, 1) * b.take(_C1, 1)


_C1, _C2 = np.array([1, 2, 0]), np.array([2, 0, 1])
_VEE_P, _VEE_M = np.array([7, 2, 3]), np.array([5, 6, 1])  # vee(E - E^T) from a flattened 3 x 3 E


def velocity_command(p: QuadParams, st: RootState, target_w: np.ndarray) -> np.ndarray:
    """(N, 3) the position loop's velocity toward the waypoint, within the speed limits."""
    v_cmd = p.kp_pos * (target_w - st.pos_w)  # (N, 3)
    sp = np.sqrt(v_cmd[:, 0] ** 2 + v_cmd[:, 1] ** 2)
    v_cmd[:, :2] *= np.minimum(1.0, p.v_max_xy / np.maximum(sp, 1e-9))[:, None]
    np.clip(v_cmd[:, 2], -p.v_max_z, p.v_max_z, out=v_cmd[:, 2])
    return v_cmd


def outer_loop(
    p: QuadParams, mass: np.ndarray, st: RootState, v_cmd: np.ndarray, yaw_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity -> desired force: (f_w (N, 3) newtons, rot_d (N, 3, 3) desired attitude)."""
    a_cmd = p.kp_vel * (v_cmd - st.vel_w)  # (N, 3)
    an = np.sqrt(a_cmd[:, 0] ** 2 + a_cmd[:, 1] ** 2)
    a_cmd[:, :2] *= np.minimum(1.0, GRAVITY * np.tan(p.tilt_max) / np.maximum(an, 1e-9))[:, None]
    a_cmd[:, 2] = np.maximum(a_cmd[:, 2], -0.8 * GRAVITY) + GRAVITY
    f_w = mass[:, None] * a_cmd  # (N, 3) desired force
    b3 = f_w / np.linalg.norm(f_w, axis=1, keepdims=True)
    b1c = np.stack([np.cos(yaw_d), np.sin(yaw_d), np.zeros_like(yaw_d)], axis=1)
    b2 = _cross(b3, b1c)
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    rot_d = np.stack([_cross(b2, b3), b2, b3], axis=2)  # (N, 3, 3) columns b1 b2 b3
    return f_w, rot_d


def attitude_loop(p: QuadParams, st: RootState, f_w: np.ndarray, rot_d: np.ndarray) -> np.ndarray:
    """Geometric attitude control (Lee et al. 2010) -> (N, 4) [T, tau_b] with T = f_w . body z."""
    rot = st.rot_wb
    err = np.matmul(rot_d.transpose(0, 2, 1), rot).reshape(-1, 9)
    e_r = 0.5 * (err.take(_VEE_P, 1) - err.take(_VEE_M, 1))  # vee(Rd^T R - R^T Rd)
    inertia = np.asarray(p.inertia)
    w = st.omega_b
    u = np.empty((len(w), 4))
    u[:, 0] = (f_w * rot[:, :, 2]).sum(axis=1)
    u[:, 1:] = -(inertia * p.k_r) * e_r - (inertia * p.k_w) * w + _cross(w, inertia * w)
    return u


def mix(alloc_inv: np.ndarray, u: np.ndarray, f_max) -> np.ndarray:
    """[T, tau] (N, 4) -> (N, 4) rotor thrusts, clipped to [0, f_max] (a number or (N, 1))."""
    return np.clip(u @ alloc_inv.T, 0.0, f_max)


def motor_lag(omega: np.ndarray, omega_cmd: np.ndarray, a_up: float, a_down: float) -> np.ndarray:
    """Exact first-order step of the rotor speeds (N, 4) towards their commands."""
    return omega + np.where(omega_cmd > omega, a_up, a_down) * (omega_cmd - omega)


def body_wrench_q(alloc: np.ndarray, f_rot: np.ndarray, st: RootState, drag_b: np.ndarray) -> np.ndarray:
    """(N, 6) [force_w, torque_b], the free joint's generalised force, from rotor thrusts and linear drag."""
    u = f_rot @ alloc.T  # (N, 4): T, tau_b
    rot = st.rot_wb
    f_b = -drag_b * np.matmul(st.vel_w[:, None, :], rot)[:, 0, :]  # drag on v_b
    f_b[:, 2] += u[:, 0]
    return np.concatenate([np.matmul(rot, f_b[:, :, None])[:, :, 0], u[:, 1:]], axis=1)


# packed constants of the compiled inner loop (one float64 array: fewer arguments, cheaper calls)
_P_IKR, _P_IKW, _P_I, _P_ALLOC, _P_AINV, _P_DRAG = 0, 3, 6, 9, 25, 41
_P_FMAX, _P_KF, _P_AUP, _P_ADOWN, _P_EXT, _P_LEN = 44, 45, 46, 47, 48, 49


@kernel(inline="always")
def _rotor_speed(u0, u1, u2, u3, c0, c1, c2, c3, f_max, onf, kf, om, a_up, a_down):  # pragma: no cover
    """One rotor's next speed: its thrust from the mixer's row ``c``, clipped and masked, the speed that
    gives it, and the motor lag's step from ``om`` toward that."""
    f = ((u0 * c0 + u1 * c1) + u2 * c2) + u3 * c3
    f = min(max(f, 0.0), f_max) * onf
    cmd = np.sqrt(f / kf)
    gain = a_up if cmd > om else a_down
    return om + gain * (cmd - om)


@kernel(inline="always")
def _row4(f0, f1, f2, f3, c0, c1, c2, c3):  # pragma: no cover
    return ((f0 * c0 + f1 * c1) + f2 * c2) + f3 * c3


@kernel
def inner_step_kernel(xmat, qvel, qfrc, body, dof, f_w, rot_d, on, omega, prm, f_max_n, f_ext):  # pragma: no cover
    """One physics step of the inner loop for every vehicle, in place: :func:`attitude_loop`,
    :func:`mix`, the ``on`` mask, :func:`motor_lag` (updates ``omega``) and :func:`body_wrench_q`
    written into ``qfrc`` at dofs ``dof``. Same maths as the numpy functions, in the same order.
    ``f_max_n`` (N,) is each vehicle's top rotor thrust (N; lower as its battery sags); ``f_ext``
    (N, 3) world-frame forces added (the aerodynamic effects), when ``prm[_P_EXT]`` is set."""
    # constants in locals: the loop writes arrays numba cannot prove apart from prm, so it would reload
    # them; the mixer's matrices as scalars too, so the loop keeps everything in registers
    ikr0, ikr1, ikr2 = prm[_P_IKR], prm[_P_IKR + 1], prm[_P_IKR + 2]
    ikw0, ikw1, ikw2 = prm[_P_IKW], prm[_P_IKW + 1], prm[_P_IKW + 2]
    in0, in1, in2 = prm[_P_I], prm[_P_I + 1], prm[_P_I + 2]
    dr0, dr1, dr2 = prm[_P_DRAG], prm[_P_DRAG + 1], prm[_P_DRAG + 2]
    kf, a_up, a_down = prm[_P_KF], prm[_P_AUP], prm[_P_ADOWN]
    ext = prm[_P_EXT] != 0.0
    m = prm[_P_AINV : _P_AINV + 16]
    m00, m01, m02, m03, m10, m11, m12, m13 = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]
    m20, m21, m22, m23, m30, m31, m32, m33 = m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15]
    q = prm[_P_ALLOC : _P_ALLOC + 16]
    q00, q01, q02, q03, q10, q11, q12, q13 = q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]
    q20, q21, q22, q23, q30, q31, q32, q33 = q[8], q[9], q[10], q[11], q[12], q[13], q[14], q[15]
    for i in range(body.shape[0]):
        b = body[i]
        a = dof[i]
        w0, w1, w2 = qvel[a + 3], qvel[a + 4], qvel[a + 5]
        # the entries of E = Rd^T R (row-major, R = xmat[b]) that vee(E - E^T) needs
        e1 = (rot_d[i, 0, 0] * xmat[b, 1] + rot_d[i, 1, 0] * xmat[b, 4]) + rot_d[i, 2, 0] * xmat[b, 7]
        e2 = (rot_d[i, 0, 0] * xmat[b, 2] + rot_d[i, 1, 0] * xmat[b, 5]) + rot_d[i, 2, 0] * xmat[b, 8]
        e3 = (rot_d[i, 0, 1] * xmat[b, 0] + rot_d[i, 1, 1] * xmat[b, 3]) + rot_d[i, 2, 1] * xmat[b, 6]
        e5 = (rot_d[i, 0, 1] * xmat[b, 2] + rot_d[i, 1, 1] * xmat[b, 5]) + rot_d[i, 2, 1] * xmat[b, 8]
        e6 = (rot_d[i, 0, 2] * xmat[b, 0] + rot_d[i, 1, 2] * xmat[b, 3]) + rot_d[i, 2, 2] * xmat[b, 6]
        e7 = (rot_d[i, 0, 2] * xmat[b, 1] + rot_d[i, 1, 2] * xmat[b, 4]) + rot_d[i, 2, 2] * xmat[b, 7]
        er0 = 0.5 * (e7 - e5)
        er1 = 0.5 * (e2 - e6)
        er2 = 0.5 * (e3 - e1)
        iw0, iw1, iw2 = in0 * w0, in1 * w1, in2 * w2
        u0 = (f_w[i, 0] * xmat[b, 2] + f_w[i, 1] * xmat[b, 5]) + f_w[i, 2] * xmat[b, 8]
        u1 = (-ikr0 * er0 - ikw0 * w0) + (w1 * iw2 - w2 * iw1)
        u2 = (-ikr1 * er1 - ikw1 * w1) + (w2 * iw0 - w0 * iw2)
        u3 = (-ikr2 * er2 - ikw2 * w2) + (w0 * iw1 - w1 * iw0)
        onf = 1.0 if on[i] else 0.0
        f_max = f_max_n[i]
        o0 = _rotor_speed(u0, u1, u2, u3, m00, m01, m02, m03, f_max, onf, kf, omega[i, 0], a_up, a_down)
        o1 = _rotor_speed(u0, u1, u2, u3, m10, m11, m12, m13, f_max, onf, kf, omega[i, 1], a_up, a_down)
        o2 = _rotor_speed(u0, u1, u2, u3, m20, m21, m22, m23, f_max, onf, kf, omega[i, 2], a_up, a_down)
        o3 = _rotor_speed(u0, u1, u2, u3, m30, m31, m32, m33, f_max, onf, kf, omega[i, 3], a_up, a_down)
        omega[i, 0], omega[i, 1], omega[i, 2], omega[i, 3] = o0, o1, o2, o3
        f0, f1, f2, f3 = kf * (o0 * o0), kf * (o1 * o1), kf * (o2 * o2), kf * (o3 * o3)
        t = _row4(f0, f1, f2, f3, q00, q01, q02, q03)  # [T, tau_b] of the rotors' thrusts
        t1 = _row4(f0, f1, f2, f3, q10, q11, q12, q13)
        t2 = _row4(f0, f1, f2, f3, q20, q21, q22, q23)
        t3 = _row4(f0, f1, f2, f3, q30, q31, q32, q33)
        v0, v1, v2 = qvel[a], qvel[a + 1], qvel[a + 2]
        fb0 = -dr0 * ((v0 * xmat[b, 0] + v1 * xmat[b, 3]) + v2 * xmat[b, 6])
        fb1 = -dr1 * ((v0 * xmat[b, 1] + v1 * xmat[b, 4]) + v2 * xmat[b, 7])
        fb2 = -dr2 * ((v0 * xmat[b, 2] + v1 * xmat[b, 5]) + v2 * xmat[b, 8]) + t
        x0 = (xmat[b, 0] * fb0 + xmat[b, 1] * fb1) + xmat[b, 2] * fb2
        x1 = (xmat[b, 3] * fb0 + xmat[b, 4] * fb1) + xmat[b, 5] * fb2
        x2 = (xmat[b, 6] * fb0 + xmat[b, 7] * fb1) + xmat[b, 8] * fb2
        if ext:
            x0 += f_ext[i, 0]
            x1 += f_ext[i, 1]
            x2 += f_ext[i, 2]
        qfrc[a], qfrc[a + 1], qfrc[a + 2] = x0, x1, x2
        qfrc[a + 3], qfrc[a + 4], qfrc[a + 5] = t1, t2, t3


@kernel
def velocity_kernel(xpos, body, targets_w, prm, out):  # pragma: no cover
    """:func:`velocity_command` into ``out`` (N, 3) from the bodies' positions in ``xpos``, in the same
    operations (``prm`` as :func:`outer_step_kernel`'s)."""
    kp_pos, vxy, vz = prm[0], prm[1], prm[2]
    for i in range(body.shape[0]):
        b = body[i]
        c0 = kp_pos * (targets_w[i, 0] - xpos[b, 0])
        c1 = kp_pos * (targets_w[i, 1] - xpos[b, 1])
        c2 = kp_pos * (targets_w[i, 2] - xpos[b, 2])
        sc = min(1.0, vxy / max(np.sqrt(c0 * c0 + c1 * c1), 1e-9))
        out[i, 0], out[i, 1], out[i, 2] = c0 * sc, c1 * sc, min(max(c2, -vz), vz)


@kernel
def wind_drag_kernel(rot, wind_w, drag_b, out):  # pragma: no cover
    """``out`` (N, 3) = ``R (drag_b * (R^T wind))`` for body rotations ``rot`` (N, 3, 3): the linear
    rotor drag of the air's velocity, in the body frame and back."""
    for i in range(rot.shape[0]):
        f0, f1, f2 = 0.0, 0.0, 0.0
        for k in range(3):
            wb = (wind_w[i, 0] * rot[i, 0, k] + wind_w[i, 1] * rot[i, 1, k]) + wind_w[i, 2] * rot[i, 2, k]
            fb = drag_b[k] * wb
            f0 += rot[i, 0, k] * fb
            f1 += rot[i, 1, k] * fb
            f2 += rot[i, 2, k] * fb
        out[i, 0], out[i, 1], out[i, 2] = f0, f1, f2


@kernel
def coast_kernel(
    step1, step2, model, data, k, xmat, qvel, qfrc, body, dof, f_w, rot_d, on, omega, prm, f_max_n, f_ext
):  # pragma: no cover
    """``k`` physics steps with the position loop's setpoints held: ``mj_step1``, :func:`inner_step_kernel`
    and ``mj_step2`` each time, as the World's step makes them between its events (the functions and
    the structures by address: :mod:`bmo3d.sim.mjcall`)."""
    for _ in range(k):
        call_model_data(step1, model, data)
        inner_step_kernel(xmat, qvel, qfrc, body, dof, f_w, rot_d, on, omega, prm, f_max_n, f_ext)
        call_model_data(step2, model, data)


@kernel
def outer_step_kernel(
    xpos, qvel, body, dof, targets_w, guard, v_safe_w, mass, yaw_d, enabled, prm, f_w, rot_d, on, i_err
):  # pragma: no cover
    """The 50 Hz loop for every vehicle, in place: :func:`velocity_command` (or ``v_safe_w`` for robots
    in ``guard``), :func:`outer_loop` into ``f_w`` / ``rot_d`` and :meth:`QuadrotorDriver.powered` into
    ``on``. ``prm`` = (kp_pos, v_max_xy, v_max_z, kp_vel, g tan(tilt_max), z_rest, ki_pos, i_limit,
    dt of this loop, i_band). With ki_pos > 0 the position error's integral ``i_err`` (N, 3) adds ki_pos i_err
    to the acceleration; it holds while the safety layer flies the robot and restarts on the ground."""
    kp_pos, vxy, vz, kp_vel, a_max, z_rest = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]
    ki, i_lim, dt_o, i_band = prm[6], prm[7], prm[8], prm[9]
    for i in range(body.shape[0]):
        b = body[i]
        a = dof[i]
        if guard[i]:
            c0, c1, c2 = v_safe_w[i, 0], v_safe_w[i, 1], v_safe_w[i, 2]
        else:
            c0 = kp_pos * (targets_w[i, 0] - xpos[b, 0])
            c1 = kp_pos * (targets_w[i, 1] - xpos[b, 1])
            c2 = kp_pos * (targets_w[i, 2] - xpos[b, 2])
            sc = min(1.0, vxy / max(np.sqrt(c0 * c0 + c1 * c1), 1e-9))
            c0 *= sc
            c1 *= sc
            c2 = min(max(c2, -vz), vz)
        a0 = kp_vel * (c0 - qvel[a])
        a1 = kp_vel * (c1 - qvel[a + 1])
        a2 = kp_vel * (c2 - qvel[a + 2])
        if ki != 0.0:  # the firmware's position integral (the X500's loop has none)
            if not (enabled[i] and (targets_w[i, 2] > z_rest or xpos[b, 2] > z_rest)):
                i_err[i, 0], i_err[i, 1], i_err[i, 2] = 0.0, 0.0, 0.0
            elif not guard[i]:
                for k in range(3):
                    e = targets_w[i, k] - xpos[b, k]
                    if abs(e) < i_band:
                        i_err[i, k] = min(max(i_err[i, k] + dt_o * e, -i_lim), i_lim)
            a0 += ki * i_err[i, 0]
            a1 += ki * i_err[i, 1]
            a2 += ki * i_err[i, 2]
        sc = min(1.0, a_max / max(np.sqrt(a0 * a0 + a1 * a1), 1e-9))
        a0 *= sc
        a1 *= sc
        a2 = max(a2, -0.8 * GRAVITY) + GRAVITY
        f0, f1, f2 = mass[i] * a0, mass[i] * a1, mass[i] * a2
        f_w[i, 0], f_w[i, 1], f_w[i, 2] = f0, f1, f2
        nf = np.sqrt((f0 * f0 + f1 * f1) + f2 * f2)
        b30, b31, b32 = f0 / nf, f1 / nf, f2 / nf
        y0, y1 = np.cos(yaw_d[i]), np.sin(yaw_d[i])
        b20 = b31 * 0.0 - b32 * y1  # cross(b3, (cos, sin, 0))
        b21 = b32 * y0 - b30 * 0.0
        b22 = b30 * y1 - b31 * y0
        nb = np.sqrt((b20 * b20 + b21 * b21) + b22 * b22)
        b20, b21, b22 = b20 / nb, b21 / nb, b22 / nb
        rot_d[i, 0, 0] = b21 * b32 - b22 * b31  # b1 = cross(b2, b3)
        rot_d[i, 1, 0] = b22 * b30 - b20 * b32
        rot_d[i, 2, 0] = b20 * b31 - b21 * b30
        rot_d[i, 0, 1], rot_d[i, 1, 1], rot_d[i, 2, 1] = b20, b21, b22
        rot_d[i, 0, 2], rot_d[i, 1, 2], rot_d[i, 2, 2] = b30, b31, b32
        on[i] = enabled[i] and (targets_w[i, 2] > z_rest or xpos[b, 2] > z_rest)


def pack_inner_params(
    p: QuadParams, alloc: np.ndarray, alloc_inv: np.ndarray, a_up: float, a_down: float
) -> np.ndarray:
    """The constants :func:`inner_step_kernel` reads, packed into one array."""
    inertia = np.asarray(p.inertia, dtype=float)
    prm = np.zeros(_P_LEN)
    prm[_P_IKR : _P_IKR + 3] = inertia * p.k_r
    prm[_P_IKW : _P_IKW + 3] = inertia * p.k_w
    prm[_P_I : _P_I + 3] = inertia
    prm[_P_ALLOC : _P_ALLOC + 16] = np.asarray(alloc, dtype=float).ravel()
    prm[_P_AINV : _P_AINV + 16] = np.asarray(alloc_inv, dtype=float).ravel()
    prm[_P_DRAG : _P_DRAG + 3] = p.drag_b
    prm[_P_FMAX], prm[_P_KF], prm[_P_AUP], prm[_P_ADOWN] = p.thrust_max, p.kf, a_up, a_down
    return prm


class QuadrotorDriver:
    """Per-swarm quadrotor state (rotor speeds, yaw setpoints) and the control step."""

    kind = "quadrotor"
    params = QuadParams()  # the airframe's constants (a kind with other constants subclasses the driver)
    use_kernel = True  # the compiled inner loop; False runs the numpy reference (same maths, no integral)

    def __init__(self, scene, dt: float, params: QuadParams | None = None):
        self.p = params or self.params
        self.scene = scene
        self.n = scene.n
        self.mass = scene.model.body_subtreemass[scene.root_body_ids].copy()  # (N,)
        if np.any(scene.model.body_ipos[scene.root_body_ids] != 0.0):
            raise ValueError(f"{self.kind}.xml: the inertial frame must sit at the body origin (see qfrc_applied)")
        self.alloc = self.p.allocation()
        self.alloc_inv = np.linalg.inv(self.alloc)
        self.a_up = 1.0 - np.exp(-dt / self.p.tau_up)
        self.a_down = 1.0 - np.exp(-dt / self.p.tau_down)
        self.drag_b = np.asarray(self.p.drag_b)
        self.omega = np.zeros((self.n, 4))  # rotor speeds, rad/s
        self.yaw_d = np.zeros(self.n)
        self.ground_z = 0.0
        self.f_w = np.zeros((self.n, 3))  # outer-loop force setpoint, world
        self.rot_d = np.tile(np.eye(3), (self.n, 1, 1))
        self.on = np.zeros(self.n, dtype=bool)
        self.i_err = np.zeros((self.n, 3))  # the position loop's integral (kinds whose firmware has one)
        self.f_max = np.full(self.n, self.p.thrust_max)  # (N,) top rotor thrust now (a battery lowers it)
        self.f_ext = np.zeros((self.n, 3))  # (N, 3) world forces of the aerodynamic effects, added each step
        self._bound = None  # the MjData the kernels last ran on ...
        self._views: tuple[np.ndarray, ...] = ()  # ... and its xpos, xmat, qvel, qfrc_applied
        self._body = np.asarray(scene.root_body_ids, dtype=np.int64)
        self._dof = np.asarray(scene.dof_adr, dtype=np.int64)
        self._prm = pack_inner_params(self.p, self.alloc, self.alloc_inv, self.a_up, self.a_down)
        self._prm_outer = np.array(
            [
                self.p.kp_pos,
                self.p.v_max_xy,
                self.p.v_max_z,
                self.p.kp_vel,
                GRAVITY * np.tan(self.p.tilt_max),
                self.ground_z + self.p.rest_height + 0.05,
                self.p.ki_pos,
                self.p.i_limit,
                self.p.outer_every * dt,
                self.p.i_band,
            ]
        )

    @property
    def period(self) -> int:
        """Physics steps between the position loop's updates."""
        return int(self.p.outer_every)

    def reset(self, st: RootState, yaw: np.ndarray) -> None:
        self.yaw_d = np.asarray(yaw, dtype=float).copy()
        airborne = st.pos_w[:, 2] > self.ground_z + self.p.rest_height + 0.05
        hover_omega = np.sqrt(self.mass * GRAVITY / 4.0 / self.p.kf)
        self.omega = np.where(airborne[:, None], hover_omega[:, None], 0.0) * np.ones((1, 4))

    def powered(self, st: RootState, targets_w: np.ndarray, enabled: np.ndarray) -> np.ndarray:
        """Motors spin when enabled and either the target or the vehicle is above the ground."""
        z_rest = self.ground_z + self.p.rest_height + 0.05
        return enabled & ((targets_w[:, 2] > z_rest) | (st.pos_w[:, 2] > z_rest))

    def control_points(self, st: RootState) -> np.ndarray:
        """(N, 3) the points the safety layer keeps apart: the vehicles' centres."""
        return st.pos_w

    def point_speed_limit(self) -> float:
        """Per-axis velocity bound the position loop can always fly."""
        return min(self.p.v_max_xy / np.sqrt(2.0), self.p.v_max_z)

    def accel_bound(self) -> float:
        """m/s^2, twice a bound on any vehicle's acceleration without contacts (full thrust, gravity,
        rotor drag up to 10 m/s): the contact filter's motion bound."""
        m = float(self.mass.min()) if self.n else self.p.mass
        return 2.0 * ((4.0 * self.p.thrust_max + 10.0 * max(self.p.drag_b)) / m + GRAVITY)

    def nominal_velocity(self, data, st: RootState, targets_w) -> np.ndarray:
        """(N, 3) the velocity each vehicle would fly toward its waypoint (:func:`velocity_command`)."""
        if not self.use_kernel:
            return velocity_command(self.p, st, targets_w)
        out = np.empty((self.n, 3))
        velocity_kernel(data.xpos, self._body, np.asarray(targets_w, dtype=float), self._prm_outer, out)
        return out

    def control(self, data, st: RootState, targets_w, enabled, guard, v_safe_w, step: int) -> None:
        """One physics step of control; robots in ``guard`` fly the safety layer's ``v_safe_w``."""
        outer = step % self.p.outer_every == 0
        if not self.use_kernel:
            if outer:
                v_cmd = velocity_command(self.p, st, targets_w)
                v_cmd[guard] = v_safe_w[guard]
                self.f_w, self.rot_d = outer_loop(self.p, self.mass, st, v_cmd, self.yaw_d)
                self.on = self.powered(st, targets_w, enabled)
            self.control_inner_numpy(data, st)
            return
        if data is not self._bound:  # MjData's arrays fetched once: every attribute read makes a new view
            self._bound, self._views = data, (data.xpos, data.xmat, data.qvel, data.qfrc_applied)
        xpos, xmat, qvel, qfrc = self._views
        if outer:
            self._prm_outer[5] = self.ground_z + self.p.rest_height + 0.05
            outer_step_kernel(  # writes every vehicle's f_w, rot_d and on
                xpos,
                qvel,
                self._body,
                self._dof,
                np.asarray(targets_w, dtype=float),
                np.asarray(guard, dtype=bool),
                np.asarray(v_safe_w, dtype=float),
                self.mass,
                np.asarray(self.yaw_d, dtype=float),
                np.asarray(enabled, dtype=bool),
                self._prm_outer,
                self.f_w,
                self.rot_d,
                self.on,
                self.i_err,
            )
        inner_step_kernel(*self._inner_args())

    def _inner_args(self) -> tuple:
        """The compiled inner loop's arguments now (the numpy reference makes new setpoint arrays)."""
        _, xmat, qvel, qfrc = self._views
        return (
            xmat, qvel, qfrc, self._body, self._dof, self.f_w, self.rot_d, self.on, self.omega, self._prm,
            self.f_max, self.f_ext,
        )  # fmt: skip

    def coasts(self, data) -> bool:
        """Whether :meth:`coast` can step ``data`` (the compiled loop, bound to it by a step of :meth:`control`)."""
        return self.use_kernel and data is self._bound and step_functions() is not None

    def coast(self, model, data, k: int) -> bool:
        """``k`` physics steps between the position loop's updates in one compiled call (``mj_step1``,
        the inner loop, ``mj_step2``: what :meth:`control` and the World's step do there); False, with
        nothing done, where that call is not available (the numpy reference, no MuJoCo library found)."""
        fns = step_functions()
        if fns is None or not self.coasts(data):
            return False
        coast_kernel(*fns, *addresses(model, data), int(k), *self._inner_args())
        return True

    def control_inner_numpy(self, data, st: RootState) -> None:
        """The inner loop (attitude, mixing, motor lag, wrench) as numpy: the kernel's reference."""
        f_cmd = mix(self.alloc_inv, attitude_loop(self.p, st, self.f_w, self.rot_d), self.f_max[:, None])
        f_cmd *= self.on[:, None]
        self.omega = motor_lag(self.omega, np.sqrt(f_cmd / self.p.kf), self.a_up, self.a_down)
        dof = self._dof[:, None] + np.arange(6)
        data.qfrc_applied[dof] = body_wrench_q(self.alloc, self.rotor_thrust(), st, self.drag_b)
        if self._prm[_P_EXT]:
            data.qfrc_applied[dof[:, :3]] += self.f_ext

    def set_external_force(self, f_w: np.ndarray) -> None:
        """(N, 3) world-frame forces at the centres of mass, added at every step from now on (the
        compiled inner loop adds them where it writes the wrench)."""
        self.f_ext[:] = f_w
        self._prm[_P_EXT] = 1.0

    def wind_force_w(self, st: RootState, wind_w: np.ndarray) -> np.ndarray:
        """(N, 3) the extra rotor drag of wind ``wind_w`` (N, 3): the linear drag acts on the airspeed."""
        rot = np.ascontiguousarray(st.rot_wb, dtype=float)
        out = np.empty((len(rot), 3))
        wind_drag_kernel(rot, np.ascontiguousarray(wind_w, dtype=float), self.drag_b, out)
        return out

    def rotor_thrust(self) -> np.ndarray:
        """(N, 4) current rotor thrusts, N."""
        return self.p.kf * self.omega**2

    def arrived(self, st: RootState, targets_w, tol: float) -> np.ndarray:
        near = np.linalg.norm(st.pos_w - targets_w, axis=1) < tol
        return near & (np.linalg.norm(st.vel_w, axis=1) < 0.1)

    @classmethod
    def frame_z(cls, z: np.ndarray) -> np.ndarray:
        """Attachment-frame height for a requested root height (the MJCF puts the root ``rest_height`` up)."""
        return np.maximum(np.asarray(z, dtype=float) - cls.params.rest_height, 0.0)

    def on_targets(self, st: RootState, targets_w: np.ndarray) -> None:
        pass
