"""Root (free-joint) state of every robot, read straight from qpos / qvel with index arrays resolved once.

A free joint's qvel is (linear velocity of the body origin in the WORLD frame, angular velocity in the
BODY frame). Reading it here avoids a per-robot ``mj_objectVelocity`` call; tests check it against
``mj_objectVelocity(..., mjOBJ_XBODY, ...)`` (``mjOBJ_BODY`` would be the inertial frame instead).
``read`` takes positions and orientations from ``xpos`` / ``xmat``: the World calls it between
``mj_step1`` and ``mj_step2``, when they are current (after a full ``mj_step`` they lag qpos by one step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmo3d.sim._rot import mat_from_quat


@dataclass
class RootState:
    pos_w: np.ndarray  # (N, 3)
    quat_wb: np.ndarray  # (N, 4) w first
    rot_wb: np.ndarray  # (N, 3, 3) body to world
    vel_w: np.ndarray  # (N, 3) velocity of the body origin
    omega_b: np.ndarray  # (N, 3) angular velocity, body frame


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

    def read(self, data) -> RootState:
        """Current state, valid after ``mj_step1`` (or ``mj_forward``)."""
        return RootState(pos_w=data.xpos[self.body], quat_wb=data.xquat[self.body],
                         rot_wb=data.xmat[self.body].reshape(-1, 3, 3),
                         vel_w=data.qvel[self.vel], omega_b=data.qvel[self.omega])

    def read_qpos(self, data) -> RootState:
        """Current state straight from qpos (valid at any time; costs a quaternion-to-matrix)."""
        quat = data.qpos[self.quat]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        return RootState(pos_w=data.qpos[self.pos], quat_wb=quat, rot_wb=mat_from_quat(quat),
                         vel_w=data.qvel[self.vel], omega_b=data.qvel[self.omega])
