"""Root state of every robot, read straight from qpos / qvel with index arrays resolved once.

Two root layouts: a free joint (:class:`RootIndex`), and a planar root (:class:`PlanarRootIndex`:
slides along world x and y, a hinge about z, qpos the world x, y and yaw). A free joint's qvel is
(linear velocity of the body origin in the WORLD frame, angular velocity in the BODY frame). Reading
it here avoids a per-robot ``mj_objectVelocity`` call; tests check it against
``mj_objectVelocity(..., mjOBJ_XBODY, ...)`` (``mjOBJ_BODY`` would be the inertial frame instead).
``read`` takes positions and orientations from ``xpos`` / ``xmat``: the World calls it between
``mj_step1`` and ``mj_step2``, when they are current (after a full ``mj_step`` they lag qpos by one step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmo3d.sim._rot import mat_from_quat, quat_from_yaw, yaw_from_quat


@dataclass
class RootState:
    pos_w: np.ndarray  # (N, 3)
    quat_wb: np.ndarray  # (N, 4) w first
    rot_wb: np.ndarray  # (N, 3, 3) body to world
    vel_w: np.ndarray  # (N, 3) velocity of the body origin
    omega_b: np.ndarray  # (N, 3) angular velocity, body frame


class LazyRootState:
    """The same fields as :class:`RootState`, each gathered from ``data`` the first time it is read
    (``np.take`` along rows: 3-4x faster than indexing the rows with an array).

    The World's step hands one to the drivers between ``mj_step1`` and ``mj_step2``: a quadrotor's inner
    loop reads the state in its compiled kernel and most steps need none of these gathers. Read it
    before ``mj_step2`` (which advances qvel); fields already read keep their values.
    """

    __slots__ = ("_data", "_idx", "_pos_w", "_quat_wb", "_rot_wb", "_vel_w", "_omega_b")

    def __init__(self, data, idx: RootIndex):
        self._data, self._idx = data, idx
        self._pos_w = self._quat_wb = self._rot_wb = self._vel_w = self._omega_b = None

    @property
    def pos_w(self) -> np.ndarray:
        if self._pos_w is None:
            self._pos_w = np.take(self._data.xpos, self._idx.body, axis=0)
        return self._pos_w

    @property
    def quat_wb(self) -> np.ndarray:
        if self._quat_wb is None:
            self._quat_wb = np.take(self._data.xquat, self._idx.body, axis=0)
        return self._quat_wb

    @property
    def rot_wb(self) -> np.ndarray:
        if self._rot_wb is None:
            self._rot_wb = np.take(self._data.xmat, self._idx.body, axis=0).reshape(-1, 3, 3)
        return self._rot_wb

    @property
    def vel_w(self) -> np.ndarray:
        if self._vel_w is None:
            self._vel_w = self._idx.velocities(self._data)
        return self._vel_w

    @property
    def omega_b(self) -> np.ndarray:
        if self._omega_b is None:
            self._omega_b = self._idx.omega_b(self._data)
        return self._omega_b


class LazyQposState(LazyRootState):
    """:class:`RootState`'s fields from qpos / qvel (valid at any time, as :meth:`RootIndex.read_qpos`),
    each read the first time it is used: checking arrivals needs positions and velocities, not the
    rotations of a thousand quaternions. Velocities are qvel's, as in :class:`LazyRootState`."""

    __slots__ = ()

    @property
    def pos_w(self) -> np.ndarray:
        if self._pos_w is None:
            self._pos_w = self._idx.positions(self._data)
        return self._pos_w

    def _orientation(self) -> None:
        if self._quat_wb is None:  # the quaternion normalised and its matrix, as read_qpos makes them
            full = self._idx.read_qpos(self._data)
            self._quat_wb, self._rot_wb = full.quat_wb, full.rot_wb

    @property
    def quat_wb(self) -> np.ndarray:
        self._orientation()
        return self._quat_wb

    @property
    def rot_wb(self) -> np.ndarray:
        self._orientation()
        return self._rot_wb


class RootIndex:
    """Index arrays into qpos / qvel for the N root free joints, and their body ids."""

    def __init__(self, body_ids: np.ndarray, qpos_adr: np.ndarray, dof_adr: np.ndarray):
        self.body = np.asarray(body_ids, dtype=int)
        q = np.asarray(qpos_adr, dtype=int)[:, None]
        d = np.asarray(dof_adr, dtype=int)[:, None]
        self.pos = q + np.arange(3)  # (N, 3)
        self.quat = q + 3 + np.arange(4)  # (N, 4)
        self.vel = d + np.arange(3)  # (N, 3)
        self.omega = d + 3 + np.arange(3)  # (N, 3)

    def positions(self, data) -> np.ndarray:
        """(N, 3) root positions from qpos, world frame."""
        return data.qpos[self.pos]

    def yaws(self, data) -> np.ndarray:
        """(N,) yaw of each root body's x axis, from qpos."""
        return yaw_from_quat(data.qpos[self.quat])

    def velocities(self, data) -> np.ndarray:
        """(N, 3) world-frame velocities of the root bodies' origins."""
        return data.qvel[self.vel]

    def omega_b(self, data) -> np.ndarray:
        """(N, 3) angular velocities, body frame."""
        return data.qvel[self.omega]

    def read(self, data) -> RootState:
        """Current state, valid after ``mj_step1`` (or ``mj_forward``)."""
        return RootState(
            pos_w=np.take(data.xpos, self.body, axis=0),
            quat_wb=np.take(data.xquat, self.body, axis=0),
            rot_wb=np.take(data.xmat, self.body, axis=0).reshape(-1, 3, 3),
            vel_w=self.velocities(data),
            omega_b=self.omega_b(data),
        )

    def read_lazy(self, data) -> LazyRootState:
        """Like :meth:`read`, each field gathered only when first used (read it before ``mj_step2``)."""
        return LazyRootState(data, self)

    def read_qpos_lazy(self, data) -> LazyQposState:
        """Like :meth:`read_qpos`, each field read only when first used."""
        return LazyQposState(data, self)

    def read_qpos(self, data) -> RootState:
        """Current state straight from qpos (valid at any time; costs a quaternion-to-matrix)."""
        quat = data.qpos[self.quat]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        return RootState(
            pos_w=self.positions(data),
            quat_wb=quat,
            rot_wb=mat_from_quat(quat),
            vel_w=self.velocities(data),
            omega_b=self.omega_b(data),
        )


class PlanarRootIndex(RootIndex):
    """Index arrays for N planar roots: qpos (x, y, yaw) in the world frame, qvel their rates, and each
    root's constant height ``z`` (N,)."""

    def __init__(self, body_ids: np.ndarray, qpos_adr: np.ndarray, dof_adr: np.ndarray, z: np.ndarray):
        self.body = np.asarray(body_ids, dtype=int)
        q = np.asarray(qpos_adr, dtype=int)
        d = np.asarray(dof_adr, dtype=int)
        self.xy, self.yaw = q[:, None] + np.arange(2), q + 2  # (N, 2), (N,) into qpos
        self.vel_xy, self.rate = d[:, None] + np.arange(2), d + 2  # (N, 2), (N,) into qvel
        self.z = np.asarray(z, dtype=float)

    def positions(self, data) -> np.ndarray:
        return np.column_stack([data.qpos[self.xy], self.z])

    def yaws(self, data) -> np.ndarray:
        return data.qpos[self.yaw]

    def velocities(self, data) -> np.ndarray:
        return np.column_stack([data.qvel[self.vel_xy], np.zeros(len(self.z))])

    def omega_b(self, data) -> np.ndarray:
        return np.column_stack([np.zeros((len(self.z), 2)), data.qvel[self.rate]])

    def read_qpos(self, data) -> RootState:
        quat = quat_from_yaw(data.qpos[self.yaw])
        return RootState(
            pos_w=self.positions(data),
            quat_wb=quat,
            rot_wb=mat_from_quat(quat),
            vel_w=self.velocities(data),
            omega_b=self.omega_b(data),
        )
