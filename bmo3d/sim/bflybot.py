"""Bflybot: turn in place to the bearing of the waypoint on IMU yaw (the paper's MPU6050), then drive
the distance (the paper's 10 cm step) on the two wheel velocity servos. One small state machine per
robot, held as arrays of modes and stepped for the whole swarm at once.

The wheels' traction is computed here too (models/bflybot.xml says why it is not a MuJoCo contact):
per wheel, the servo's force on the ground kv / r^2 (r w_cmd - v_fwd) (|torque| <= its limit) and a
sideways force -c_lat v_lat, both in the friction cone mu N of the wheel's static load, applied as
generalised forces on the planar root. Both are stiff (kv / r^2 = 46 N s/m on a 0.6 kg robot), so they
are treated implicitly: the forces are the ones that hold after the step, ``F = K (b - J u)`` with the
constant ``K = (I + dt C J M^-1 J^T)^-1 C`` of the robot's body-frame mass matrix ``M`` (constant: the
robot is rigid but for its turret, whose centre of mass is on its axis), then clipped to the limits."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np

from bmo3d.core.conventions import GRAVITY, wrap_angle
from bmo3d.core.jit import kernel
from bmo3d.safety.layer import point_to_unicycle, unicycle_point, unicycle_to_point
from bmo3d.sim._rot import wrap_angle_kernel, yaw_from_quat
from bmo3d.sim.scene import model_path
from bmo3d.sim.state import RootState

IDLE, TURN, DRIVE = 0, 1, 2  # modes
_OBJ = mujoco.mjtObj  # type: ignore[attr-defined]  # MuJoCo's stubs miss the enum the module has


@dataclass(frozen=True)
class BflybotParams:
    """Constants of models/bflybot.xml and the turn-then-drive controller."""

    wheel_radius: float = 0.033  # m
    track: float = 0.14  # m, wheel to wheel
    v_max: float = 0.15  # m/s driving
    wheel_speed_max: float = 12.0  # rad/s, the wheel servos' command range
    kv: float = 0.05  # N m s, wheel velocity servo gain
    torque_max: float = 0.3  # N m, wheel servo torque limit
    friction: float = 1.2  # the wheels on the floor
    # m/s, the sideways slip at which a wheel's full friction force acts: stiff, as a tyre is (implicit,
    # so any value is stable at dt; a 1.5 rad/s turn's centripetal pull, 0.024 N, slips 0.02 mm/s)
    slip_speed: float = 0.005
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
            p.wheel_speed_max,
            p.torque_max / p.wheel_radius,
        ]
    )


@dataclass(frozen=True)
class GroundModel:
    """The wheels' traction law at one timestep: gains ``K`` (2, 4, 4) for a robot with its motors on
    ([0]) and coasting ([1]), on the slips (left forward, left sideways, right forward, right sideways),
    and ``grip`` the friction force limit of one wheel (N)."""

    gain: np.ndarray
    grip: float


@cache
def _body_mass_matrix(xml: str) -> tuple[np.ndarray, float, float]:
    """(the (3, 3) mass matrix of a lone robot in its body frame's (v_x, v_y, yaw rate) about the axle
    centre, its mass, the caster's share of its weight) from the MJCF."""
    m = mujoco.MjModel.from_xml_path(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    root = mujoco.mj_name2id(m, _OBJ.mjOBJ_BODY, "bflybot")
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, _OBJ.mjOBJ_JOINT, j)] for j in ("root_x", "root_y", "root_yaw")]
    com_x = d.subtree_com[root, 0] - d.xpos[root, 0]
    caster_x = m.geom_pos[mujoco.mj_name2id(m, _OBJ.mjOBJ_GEOM, "caster"), 0]
    return full[np.ix_(dofs, dofs)], float(m.body_subtreemass[root]), float(com_x / caster_x)


def ground_model(p: BflybotParams, dt: float, xml: str) -> GroundModel:
    """The implicit traction gains of the robot in ``xml`` at timestep ``dt`` (s)."""
    mass_b, mass, caster_share = _body_mass_matrix(xml)
    h = 0.5 * p.track
    grip = p.friction * 0.5 * (1.0 - caster_share) * mass * GRAVITY
    jac = np.array([[1.0, 0.0, -h], [0.0, 1.0, 0.0], [1.0, 0.0, h], [0.0, 1.0, 0.0]])  # slips from (v_x, v_y, w)
    a = jac @ np.linalg.solve(mass_b, jac.T)
    c_fwd, c_lat = p.kv / p.wheel_radius**2, grip / p.slip_speed
    gains = []
    for c in (np.diag([c_fwd, c_lat, c_fwd, c_lat]), np.diag([0.0, c_lat, 0.0, c_lat])):
        gains.append(np.linalg.solve(np.eye(4) + dt * c @ a, c))
    return GroundModel(np.ascontiguousarray(gains), grip)


def ground_forces(p: BflybotParams, g: GroundModel, yaw, vel_w, rate, wheel_cmd, enabled) -> np.ndarray:
    """(N, 3) generalised forces on the planar roots (x, y: N, world; yaw: N m) of the wheels'
    traction, for yaws (N,), root velocities ``vel_w`` (N, 2), yaw rates (N,), wheel commands (N, 2)
    rad/s [left, right] and ``enabled`` (N,) (a disabled robot's motors give no torque: it coasts)."""
    c, s = np.cos(yaw), np.sin(yaw)
    u0, u1 = c * vel_w[:, 0] + s * vel_w[:, 1], -s * vel_w[:, 0] + c * vel_w[:, 1]
    h, r = 0.5 * p.track, p.wheel_radius
    cmd = np.clip(wheel_cmd, -p.wheel_speed_max, p.wheel_speed_max)
    slip = np.stack([r * cmd[:, 0] - (u0 - h * rate), -u1, r * cmd[:, 1] - (u0 + h * rate), -u1], axis=1)
    gain = np.where(enabled[:, None, None], g.gain[0], g.gain[1])
    f = np.einsum("nij,nj->ni", gain, slip)
    f[:, [0, 2]] = np.clip(f[:, [0, 2]], -p.torque_max / r, p.torque_max / r)
    f = f.reshape(-1, 2, 2)
    norm = np.linalg.norm(f, axis=2, keepdims=True)
    f = f * np.minimum(1.0, g.grip / np.maximum(norm, 1e-300))
    fx, fy, tz = f[:, 0, 0] + f[:, 1, 0], f[:, 0, 1] + f[:, 1, 1], h * (f[:, 1, 0] - f[:, 0, 0])
    return np.stack([c * fx - s * fy, s * fx + c * fy, tz], axis=1)


@kernel
def _turn_drive1(prm, mode, yaw, rate, px, py, sx, sy, bearing, dist):  # pragma: no cover
    """:func:`turn_drive_step` for one robot -> (mode, v, w)."""
    e_yaw = wrap_angle_kernel(bearing - yaw)
    if mode == TURN and abs(e_yaw) < prm[0] and abs(rate) < prm[1]:
        mode = DRIVE
    remaining = dist - ((px - sx) * np.cos(bearing) + (py - sy) * np.sin(bearing))
    if mode == DRIVE and remaining < prm[2]:
        mode = IDLE
    v = min(max(prm[3] * remaining, 0.0), prm[4]) if mode == DRIVE else 0.0
    k = prm[5] if mode == DRIVE else prm[6]
    w = min(max(k * e_yaw, -prm[7]), prm[7]) if mode != IDLE else 0.0
    return mode, v, w


@kernel
def _imu_yaw1(sensordata, q):  # pragma: no cover
    w, x, y, z = sensordata[q], sensordata[q + 1], sensordata[q + 2], sensordata[q + 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@kernel
def _grip1(f_fwd, f_lat, grip):  # pragma: no cover
    """One wheel's force (forward, sideways) scaled into its friction cone of radius ``grip``."""
    norm = np.sqrt(f_fwd * f_fwd + f_lat * f_lat)
    if norm > grip:
        return f_fwd * (grip / norm), f_lat * (grip / norm)
    return f_fwd, f_lat


@kernel
def _traction1(gain, prm, grip, yaw, vx, vy, rate, cmd_l, cmd_r):  # pragma: no cover
    """:func:`ground_forces` for one robot, ``gain`` its (4, 4) -> (force x, force y, torque z)."""
    half, radius, w_max, f_max = prm[8], prm[9], prm[11], prm[12]
    c, s = np.cos(yaw), np.sin(yaw)
    u0, u1 = c * vx + s * vy, -s * vx + c * vy
    cmd_l, cmd_r = min(max(cmd_l, -w_max), w_max), min(max(cmd_r, -w_max), w_max)
    e0, e1, e2 = radius * cmd_l - (u0 - half * rate), -u1, radius * cmd_r - (u0 + half * rate)
    f0 = gain[0, 0] * e0 + (gain[0, 1] + gain[0, 3]) * e1 + gain[0, 2] * e2
    f1 = gain[1, 0] * e0 + (gain[1, 1] + gain[1, 3]) * e1 + gain[1, 2] * e2
    f2 = gain[2, 0] * e0 + (gain[2, 1] + gain[2, 3]) * e1 + gain[2, 2] * e2
    f3 = gain[3, 0] * e0 + (gain[3, 1] + gain[3, 3]) * e1 + gain[3, 2] * e2
    f0, f1 = _grip1(min(max(f0, -f_max), f_max), f1, grip)  # the servo's torque limit, the friction cone
    f2, f3 = _grip1(min(max(f2, -f_max), f_max), f3, grip)
    fx, fy = f0 + f2, f1 + f3
    return c * fx - s * fy, s * fx + c * fy, half * (f2 - f0)


@kernel
def control_kernel(
    sensordata,
    xpos,
    qpos,
    qvel,
    qfrc_applied,
    ctrl,
    quat_adr,
    gyro_z,
    body,
    root_q,
    root_d,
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
    gain,
    grip,
    wheel_cmd,
):  # pragma: no cover
    """One physics step of :meth:`BflybotDriver.control` for every robot, in place: ``mode`` advanced,
    the wheel commands written into ``wheel_cmd``, the turret servos' targets into ``ctrl`` and the
    wheels' traction into ``qfrc_applied``."""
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
        wheel_cmd[i, 0] = (v - w * half) / radius
        wheel_cmd[i, 1] = (v + w * half) / radius
        ctrl[act_turret[i]] = turret_cmd[i]
        q, d = root_q[i], root_d[i]
        fx, fy, tz = _traction1(
            gain[0 if enabled[i] else 1], prm, grip, qpos[q + 2], qvel[d], qvel[d + 1], qvel[d + 2],
            wheel_cmd[i, 0], wheel_cmd[i, 1],
        )  # fmt: skip
        qfrc_applied[d], qfrc_applied[d + 1], qfrc_applied[d + 2] = fx, fy, tz


@kernel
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


@kernel
def control_points_kernel(pos_w, quat_wb, offset, out):  # pragma: no cover
    """:func:`bmo3d.safety.layer.unicycle_point` of each robot's axle centre and yaw into ``out`` (N, 2)."""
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
        self.act_turret = scene.name_ids(_OBJ.mjOBJ_ACTUATOR, "turret")
        self.ldr_site = scene.name_ids(_OBJ.mjOBJ_SITE, "ldr")
        self.ground = ground_model(self.p, dt, str(model_path("bflybot")))
        self.mode = np.full(n, IDLE)
        self.bearing = np.zeros(n)
        self.dist = np.zeros(n)
        self.start_xy = np.zeros((n, 2))
        self.turret_cmd = np.zeros(n)  # rad, the stepper's target angle (relative to the chassis)
        self.wheel_cmd = np.zeros((n, 2))  # rad/s, the wheel servos' targets [left, right]
        self._prm = pack_params(self.p)
        self._k_body = np.asarray(scene.root_body_ids, dtype=np.int64)
        self._k_quat = np.asarray(self.quat_idx[:, 0], dtype=np.int64)
        self._k_gyro = np.asarray(self.gyro_z_idx, dtype=np.int64)
        self._k_root_q = np.asarray(scene.qpos_adr, dtype=np.int64)  # (N,) qpos of x, y, yaw
        self._k_root_d = np.asarray(scene.dof_adr, dtype=np.int64)  # (N,) their dofs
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

    #: MuJoCo's broad phase is not filtered (:class:`~bmo3d.sim.separation.ContactFilter`): at mission
    #: densities every robot stayed live while moving (3 000 of them: 1.01 / 0.97 of the unfiltered
    #: time, Bflybots / waterbots) and the filter's upkeep cost ~10% at 100 (docs/scale.md). The bound
    #: below still bounds the shards' contact search (:mod:`bmo3d.sim.shards`).
    contact_filter = False

    def accel_bound(self) -> float:
        """m/s^2, twice a bound on a chassis' acceleration without robot contacts (the wheels' traction
        stays in its friction cones: at most mu g): the contact filter's motion bound (and the shards')."""
        return 2.0 * self.p.friction * GRAVITY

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
                data.sensordata, data.xpos, data.qpos, data.qvel, data.qfrc_applied, data.ctrl, self._k_quat,
                self._k_gyro, self._k_body, self._k_root_q, self._k_root_d, self._k_act_turret, self.mode,
                self.start_xy, self.bearing, self.dist, self.turret_cmd, guard, v_safe_w, enabled, self._prm,
                self.ground.gain, self.ground.grip, self.wheel_cmd,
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
        self.wheel_cmd = wheel_speeds(self.p, v, w)
        data.ctrl[self.act_turret] = self.turret_cmd
        q, d = self._k_root_q, self._k_root_d
        data.qfrc_applied[d[:, None] + np.arange(3)] = ground_forces(
            self.p, self.ground, data.qpos[q + 2], data.qvel[d[:, None] + np.arange(2)], data.qvel[d + 2],
            self.wheel_cmd, enabled,
        )  # fmt: skip

    def arrived(self, st: RootState, targets_w, tol: float) -> np.ndarray:
        near = np.linalg.norm(st.pos_w[:, :2] - targets_w[:, :2], axis=1) < tol
        return near & (self.mode == IDLE) & (np.linalg.norm(st.vel_w[:, :2], axis=1) < 0.01)
