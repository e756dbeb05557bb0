"""Batch rotation helpers. Quaternions are MuJoCo's, w first; matrices map body to world (R @ v_b = v_w)."""

from __future__ import annotations

import numpy as np

from bmo3d.core.conventions import wrap_angle
from bmo3d.core.jit import kernel

#: :func:`bmo3d.core.conventions.wrap_angle`, compiled for the drivers' kernels (the same arithmetic).
wrap_angle_kernel = kernel(wrap_angle)


def yaw_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) w-first quaternions -> (N,) yaw about world z (ZYX convention)."""
    w, x, y, z = quat_wxyz[:, 0], quat_wxyz[:, 1], quat_wxyz[:, 2], quat_wxyz[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_from_mat(rot_wb: np.ndarray) -> np.ndarray:
    """(N, 3, 3) body-to-world matrices -> (N,) yaw of the body x axis."""
    return np.arctan2(rot_wb[:, 1, 0], rot_wb[:, 0, 0])


def quat_from_yaw(yaw: np.ndarray) -> np.ndarray:
    """(N,) yaw -> (N, 4) w-first quaternions."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    q = np.zeros((half.shape[0], 4))
    q[:, 0] = np.cos(half)
    q[:, 3] = np.sin(half)
    return q


def mat_from_quat(q: np.ndarray) -> np.ndarray:
    """(N, 4) w-first unit quaternions -> (N, 3, 3) body-to-world rotation matrices."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r = np.empty((q.shape[0], 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r
