"""Posture vectors: a flat, linear-blendable coordinate for PCA over poses.

A pose (``qpos``, length nq) holds the root quaternion, which cannot be blended linearly.
The *posture vector* (length nv) replaces it by a rotation vector:
``x = [root position (3, m), root rotation vector (3, rad), hinge angles (nv - 6, rad)]``.
Its dimension equals MuJoCo's velocity space; only the root rotation differs, and
:func:`~topoik_robot.rotations.right_jacobian` maps a change of its rotation vector to
MuJoCo's body-frame angular velocity, so MuJoCo's Jacobians chain with the PCA basis.
"""

from __future__ import annotations

import numpy as np

from .rotations import quat_to_rotvec, rotvec_to_quat


def pose_to_vector(poses: np.ndarray) -> np.ndarray:
    """Poses (..., nq) -> posture vectors (..., nq - 1)."""
    q = np.asarray(poses, dtype=float)
    return np.concatenate([q[..., :3], quat_to_rotvec(q[..., 3:7]), q[..., 7:]], axis=-1)


def vector_to_pose(vectors: np.ndarray) -> np.ndarray:
    """Posture vectors (..., nv) -> poses (..., nv + 1)."""
    x = np.asarray(vectors, dtype=float)
    return np.concatenate([x[..., :3], rotvec_to_quat(x[..., 3:6]), x[..., 6:]], axis=-1)
