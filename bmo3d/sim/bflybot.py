"""Bflybot: turn in place to the bearing of the waypoint on IMU yaw (the paper's MPU6050), then drive
the distance (the paper's 10 cm step) on the two wheel velocity servos. One small state machine per
robot, held as arrays of modes and stepped for the whole swarm at once."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numba
import numpy as np

from bmo3d.conventions import wrap_angle
from bmo3d.safety import point_to_unicycle, unicycle_point, unicycle_to_point
from bmo3d.sim._rot import yaw_from_quat
from bmo3d.sim.state import RootState

IDLE, TURN, DRIVE = 0, 1, 2  # modes
_wrap_angle_nb = numba.njit(cache=True, fastmath=False)(wrap_angle)
_OBJ = mujoco.mjtObj  # type: ignore[attr-defined]  # MuJoCo's stubs miss the enum the module has


@dataclass(frozen=True)
class BflybotParams:
    """Constants of models/bflybot.xml and the turn-then-drive controller."""

    wheel_radius: float = 0.033  # m
    track: float = 0.14  # m, wheel to wheel
    v_max: float = 0.15  # m/s driving
    wheel_speed_max: float = 12.0  # rad/s, the wheel servos' ctrlrange (models/bflybot.xml)
    turn_rate_max: float = 1.5  # rad/s turning in place
    k_turn: float = 4.0  # 1/s, yaw error -> turn rate
    k_drive: float = 3.0  # 1/s, remaining distance -> speed
    k_heading: float = 4.0  # 1/s, heading correction while driving
    turn_tol: float = np.radians(0.5)  # rad, turn finished below this error ...
    turn_rate_tol: float = 0.05  # rad/s ... and this yaw rate
    drive_tol: float = 0.001  # m, drive finished below this remaining distance
    min_move: float = 0.002  # m, waypoints closer than this are not driven to
    # m, the safety layer's control point along the heading from the axle (near-identity diffeomorphism,
    # its velocity maps to (v, omega) exactly): 2 cm behind, the centre of the footprint, so a disc of
    # 0.106 m about it holds the whole robot, wheels included, whatever its heading
    control_offset: float = -0.02


def turn_drive_step(p: BflybotParams, mode, yaw, yaw_rate, pos_xy, start_xy, bearing, dist):
    """One step of the swarm's state machines -> (new mode (N,), forward speed v (N,), turn rate (N,))."""
    mode = mode.copy()
    e_yaw = wrap_angle(bearing - yaw)
    turned = (mode == TURN) & (np.abs(e_yaw) < p.turn_tol) & (np.abs(yaw_rate) < p.turn_rate_tol)
    mode[turned] = DRIVE
    u = np.stack([np.cos(bearing), np.sin(bearing)], axis=1)
    remaining = dist - ((pos_xy - start_xy) * u).sum(axis=1)
    mode[(mode == DRIVE) & (remaining < p.drive_tol)] = IDLE
    turning, driving = mode == TURN, mode == DRIVE
    v = np.where(driving, np.clip(p.k_drive * remaining, 0.0, p.v_max), 0.0)
    k = np.where(driving, p.k_heading, p.k_turn)
    w = np.where(turning | driving, np.clip(k * e_yaw, -p.turn_rate_max, p.turn_rate_max), 0.0)
    return mode, v, w


def wheel_speeds(p: BflybotParams, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(N, 2) wheel speeds, rad/s [left, right], for forward speed ``v`` and turn rate ``w``."""
    half = 0.5 * p.track
    return np.stack([v - w * half, v + w * half], axis=1) / p.wheel_radius


def pack_params(p: BflybotParams) -> np.ndarray:
    """The constants :func:`control_kernel` and :func:`nominal_kernel` read, in their order."""
    return np.array(
        [
            p.turn_tol,
            p.turn_rate_tol,
            p.drive_tol,
            p.k_drive,
            p.v_max,
            p.k_heading,
            p.k_turn,
            p.turn_rate_max,
            0.5 * p.track,
            p.wheel_radius,
            p.control_offset,
        ]
    )


@numba.njit(cache=True, fastmath=False)
def _turn_drive1(prm, mode, yaw, rate, px, py, sx, sy, bearing, dist):  # pragma: no cover
    """:func:`turn_drive_step` for one robot -> (mode, v, w)."""
    e_yaw = _wrap_angle_nb(bearing - yaw)
    if mode == TURN and abs(e_yaw) < prm[0] and abs(rate) < prm[1]:
        mode = DRIVE
    remaining = dist - ((px - sx) * np.cos(bearing) + (py - sy) * np.sin(bearing))
    if mode == DRIVE and remaining < prm[2]:
        mode = IDLE
    v = min(max(prm[3] * remaining, 0.0), prm[4]) if mode == DRIVE else 0.0
    k = prm[5] if mode == DRIVE else prm[6]
    w = min(max(k * e_yaw, -prm[7]), prm[7]) if mode != IDLE else 0.0
    return mode, v, w


@numba.njit(cache=True, fastmath=False)
def _imu_yaw1(sensordata, q):  # pragma: no cover
    w, x, y, z = sensordata[q], sensordata[q + 1], sensordata[q + 2], sensordata[q + 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@numba.njit(cache=True, fastmath=False)
def control_kernel(
    sensordata,
    xpos,
    qvel,
    ctrl,
    quat_adr,
    gyro_z,
    body,
    wheel_dof,
    act_wheels,
    act_turret,
    mode,
    start_xy,
    bearing,
    dist,
    turret_cmd,
    guard,
    v_safe_w,
    enabled,
    prm,
):  # pragma: no cover
    """One physics step of :meth:`BflybotDriver.control` for every robot, in place: ``mode`` advanced,
    the wheel and turret servos' targets written into ``ctrl``."""
    half, radius, offset = prm[8], prm[9], prm[10]
    for i in range(body.shape[0]):
        yaw = _imu_yaw1(sensordata, quat_adr[i])
        b = body[i]
        m, v, w = _turn_drive1(
            prm, mode[i], yaw, sensordata[gyro_z[i]], xpos[b, 0], xpos[b, 1], start_xy[i, 0], start_xy[i, 1],
            bearing[i], dist[i],
        )  # fmt: skip
        mode[i] = m
        if guard[i]:
            c, s = np.cos(yaw), np.sin(yaw)
            u0, u1 = v_safe_w[i, 0], v_safe_w[i, 1]
            v, w = u0 * c + u1 * s, (-u0 * s + u1 * c) / offset
        if enabled[i]:
            ctrl[act_wheels[i, 0]] = (v - w * half) / radius
            ctrl[act_wheels[i, 1]] = (v + w * half) / radius
        else:  # the servos track the wheels' own speed: no torque, it coasts
            ctrl[act_wheels[i, 0]] = qvel[wheel_dof[i, 0]]
            ctrl[act_wheels[i, 1]] = qvel[wheel_dof[i, 1]]
        ctrl[act_turret[i]] = turret_cmd[i]


@numba.njit(cache=True, fastmath=False)
def nominal_kernel(
    sensordata, xpos, quat_adr, gyro_z, body, mode, start_xy, bearing, dist, prm, out
):  # pragma: no cover
    """:meth:`BflybotDriver.nominal_velocity` into ``out`` (N, 3): the control points' velocities under
    the state machines, ``mode`` left as it is."""
    offset = prm[10]
    for i in range(body.shape[0]):
        yaw = _imu_yaw1(sensordata, quat_adr[i])
        b = body[i]
        _, v, w = _turn_drive1(
            prm, mode[i], yaw, sensordata[gyro_z[i]], xpos[b, 0], xpos[b, 1], start_xy[i, 0], start_xy[i, 1],
            bearing[i], dist[i],
        )  # fmt: skip
        c, s = np.cos(yaw), np.sin(yaw)
        out[i, 0] = v * c - offset * w * s
        out[i, 1] = v * s + offset * w * c
        out[i, 2] = 0.0


@numba.njit(cache=True, fastmath=False)
def control_points_kernel(pos_w, quat_wb, offset, out):  # pragma: no cover
    """:func:`bmo3d.safety.unicycle_point` of each robot's axle centre and yaw into ``out`` (N, 2)."""
    for i in range(pos_w.shape[0]):
        w, x, y, z = quat_wb[i, 0], quat_wb[i, 1], quat_wb[i, 2], quat_wb[i, 3]
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        out[i, 0] = pos_w[i, 0] + offset * np.cos(yaw)
        out[i, 1] = pos_w[i, 1] + offset * np.sin(yaw)


class BflybotDriver:
    """Arrays of modes, bearings and drive lengths; IMU read from the MuJoCo sensors."""

    kind = "bflybot"
    use_kernel = True  # the compiled step; False runs the numpy reference (same maths)

    def __init__(self, scene, dt: float, params: BflybotParams | None = None):
        self.p = params or BflybotParams()
        self.scene = scene
        m, n = scene.model, scene.n
        sensor = lambda name: m.sensor_adr[scene.name_ids(_OBJ.mjOBJ_SENSOR, name)]  # noqa: E731
        self.quat_idx = sensor("imu_quat")[:, None] + np.arange(4)  # (N, 4) into sensordata
        self.gyro_z_idx = sensor("imu_gyro") + 2  # (N,)
        self.turret_angle_idx = sensor("turret_angle")  # (N,)
        self.act_wheels = np.stack(
            [
                scene.name_ids(_OBJ.mjOBJ_ACTUATOR, "wheel_l"),
                scene.name_ids(_OBJ.mjOBJ_ACTUATOR, "wheel_r"),
            ],
            axis=1,
        )
        self.act_turret = scene.name_ids(_OBJ.mjOBJ_ACTUATOR, "turret")
        self.ldr_site = scene.name_ids(_OBJ.mjOBJ_SITE, "ldr")
        jl = scene.name_ids(_OBJ.mjOBJ_JOINT, "wheel_l")
        jr = scene.name_ids(_OBJ.mjOBJ_JOINT, "wheel_r")
        self.wheel_dof = np.stack([m.jnt_dofadr[jl], m.jnt_dofadr[jr]], axis=1)  # (N, 2)
        self.mode = np.full(n, IDLE)
        self.bearing = np.zeros(n)
        self.dist = np.zeros(n)
        self.start_xy = np.zeros((n, 2))
        self.turret_cmd = np.zeros(n)  # rad, the stepper's target angle (relative to the chassis)
        self._prm = pack_params(self.p)
        self._k_body = np.asarray(scene.root_body_ids, dtype=np.int64)
        self._k_quat = np.asarray(self.quat_idx[:, 0], dtype=np.int64)
        self._k_gyro = np.asarray(self.gyro_z_idx, dtype=np.int64)
        self._k_wheel_dof = np.ascontiguousarray(self.wheel_dof, dtype=np.int64)
        self._k_act_wheels = np.ascontiguousarray(self.act_wheels, dtype=np.int64)
        self._k_act_turret = np.asarray(self.act_turret, dtype=np.int64)

    @staticmethod
    def frame_z(z: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(z))  # stands on the floor whatever z is asked

    def imu_yaw(self, data) -> np.ndarray:
        return yaw_from_quat(data.sensordata[self.quat_idx])

    def ldr_pose_w(self, data) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3) positions, (N, 3) viewing directions = the site's x axis) of the LDRs."""
        return data.site_xpos[self.ldr_site].copy(), data.site_xmat[self.ldr_site][:, [0, 3, 6]].copy()

    def turret_angles(self, data) -> np.ndarray:
        return data.sensordata[self.turret_angle_idx]

    def reset(self, st: RootState, yaw) -> None:
        self.bearing = np.asarray(yaw, dtype=float).copy()

    def on_targets(self, st: RootState, targets_w) -> None:
        d = targets_w[:, :2] - st.pos_w[:, :2]
        dist = np.linalg.norm(d, axis=1)
        move = dist > self.p.min_move
        self.bearing = np.where(move, np.arctan2(d[:, 1], d[:, 0]), self.bearing)
        self.dist = np.where(move, dist, 0.0)
        self.start_xy = st.pos_w[:, :2].copy()
        self.mode = np.where(move, TURN, IDLE).astype(np.int64)

    def control_points(self, st: RootState) -> np.ndarray:
        """(N, 2) the safety layer's control points: the centres of the robots' footprints."""
        if self.use_kernel:
            out = np.empty((len(st.pos_w), 2))
            control_points_kernel(st.pos_w, st.quat_wb, self.p.control_offset, out)
            return out
        return unicycle_point(st.pos_w[:, :2], yaw_from_quat(st.quat_wb), self.p.control_offset)

    def point_speed_limit(self) -> float:
        """Per-axis bound on a control point's velocity that the wheels can always realise: a point
        speed U asks at most U (1 + track / 2 / |offset|) of a wheel's rim."""
        rim = self.p.wheel_speed_max * self.p.wheel_radius
        return rim / (1.0 + 0.5 * self.p.track / abs(self.p.control_offset)) / np.sqrt(2.0)

    def nominal_velocity(self, data, st: RootState, targets_w) -> np.ndarray:
        """(N, 3) the control points' velocities under the turn-then-drive state machines (z = 0).
        ``st`` is the World's state between ``mj_step1`` and ``mj_step2`` (positions are ``data.xpos``)."""
        if self.use_kernel:
            out = np.empty((self.scene.n, 3))
            nominal_kernel(
                data.sensordata, data.xpos, self._k_quat, self._k_gyro, self._k_body, self.mode, self.start_xy,
                self.bearing, self.dist, self._prm, out,
            )  # fmt: skip
            return out
        yaw = self.imu_yaw(data)
        _, v, w = turn_drive_step(
            self.p,
            self.mode,
            yaw,
            data.sensordata[self.gyro_z_idx],
            st.pos_w[:, :2],
            self.start_xy,
            self.bearing,
            self.dist,
        )
        out = np.zeros((len(v), 3))
        out[:, :2] = unicycle_to_point(v, w, yaw, self.p.control_offset)
        return out

    def control(self, data, st: RootState, targets_w, enabled, guard, v_safe_w, step: int) -> None:
        """One physics step; robots in ``guard`` drive their control point at the safety layer's ``v_safe_w``."""
        # sensordata is from the previous step's mj_step2: the IMU reads one physics step late, like a real one
        if self.use_kernel:
            control_kernel(
                data.sensordata, data.xpos, data.qvel, data.ctrl, self._k_quat, self._k_gyro, self._k_body,
                self._k_wheel_dof, self._k_act_wheels, self._k_act_turret, self.mode, self.start_xy, self.bearing,
                self.dist, self.turret_cmd, guard, v_safe_w, enabled, self._prm,
            )  # fmt: skip
            return
        yaw = self.imu_yaw(data)
        rate = data.sensordata[self.gyro_z_idx]
        self.mode, v, w = turn_drive_step(
            self.p, self.mode, yaw, rate, st.pos_w[:, :2], self.start_xy, self.bearing, self.dist
        )
        if guard.any():
            v_s, w_s = point_to_unicycle(v_safe_w[:, :2], yaw, self.p.control_offset)
            v, w = np.where(guard, v_s, v), np.where(guard, w_s, w)
        wheels = wheel_speeds(self.p, v, w)
        # a disabled robot's servos track the wheels' own speed: no torque, it coasts
        wheels = np.where(enabled[:, None], wheels, data.qvel[self.wheel_dof])
        data.ctrl[self.act_wheels] = wheels
        data.ctrl[self.act_turret] = self.turret_cmd

    def arrived(self, st: RootState, targets_w, tol: float) -> np.ndarray:
        near = np.linalg.norm(st.pos_w[:, :2] - targets_w[:, :2], axis=1) < tol
        return near & (self.mode == IDLE) & (np.linalg.norm(st.vel_w[:, :2], axis=1) < 0.01)
