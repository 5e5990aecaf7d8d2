"""Posture vectors: a flat, linear-blendable coordinate for PCA over poses.

A pose (``qpos``, length nq) holds the root quaternion, which cannot be blended linearly.
The *posture vector* (length nv) replaces it by a rotation vector:
``x = [root position (3, m), root rotation vector (3, rad), hinge angles (nv - 6, rad)]``.
Its dimension equals MuJoCo's velocity space, and :func:`velocity_jacobian` maps a change of
``x`` to the change of ``qvel`` so MuJoCo's Jacobians chain with the PCA basis.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_rotvec(quat: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) w x y z -> rotation vectors (..., 3), radians."""
    q = np.asarray(quat, dtype=float)
    if q.ndim == 1:  # per-frame path
        w, x, y, z = (float(v) for v in (-q if q[0] < 0 else q))
        s = math.sqrt(x * x + y * y + z * z)
        k = 2.0 * math.atan2(s, w) / s if s > 1e-12 else 2.0 / max(w, 1e-12)
        return np.array([x * k, y * k, z * k])
    q = np.where(q[..., :1] < 0, -q, q)  # shortest rotation
    w = np.clip(q[..., 0], -1.0, 1.0)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    # angle / s -> 2 / w as s -> 0
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0 / np.maximum(w, 1e-12))
    return v * scale[..., None]


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) radians -> unit quaternions (..., 4) w x y z."""
    r = np.asarray(rotvec, dtype=float)
    if r.ndim == 1:  # per-frame path
        x, y, z = (float(v) for v in r)
        a = math.sqrt(x * x + y * y + z * z)
        k = math.sin(0.5 * a) / a if a > 1e-12 else 0.5 - a * a / 48.0
        return np.array([math.cos(0.5 * a), x * k, y * k, z * k])
    angle = np.linalg.norm(r, axis=-1)
    half = 0.5 * angle
    # sin(half) / angle -> 1/2 as angle -> 0
    k = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half)[..., None], r * k[..., None]], axis=-1)


def pose_to_vector(poses: np.ndarray) -> np.ndarray:
    """Poses (..., nq) -> posture vectors (..., nq - 1)."""
    q = np.asarray(poses, dtype=float)
    return np.concatenate([q[..., :3], quat_to_rotvec(q[..., 3:7]), q[..., 7:]], axis=-1)


def vector_to_pose(vectors: np.ndarray) -> np.ndarray:
    """Posture vectors (..., nv) -> poses (..., nv + 1)."""
    x = np.asarray(vectors, dtype=float)
    return np.concatenate([x[..., :3], rotvec_to_quat(x[..., 3:6]), x[..., 6:]], axis=-1)


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def right_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """SO(3) right Jacobian (3, 3): body angular velocity = J_r(phi) @ d(phi)/dt."""
    phi = np.asarray(rotvec, dtype=float)
    theta = float(np.linalg.norm(phi))
    k = _skew(phi)
    if theta < 1e-6:
        return np.eye(3) - 0.5 * k + k @ k / 6.0
    return (np.eye(3) - (1 - np.cos(theta)) / theta**2 * k
            + (theta - np.sin(theta)) / theta**3 * (k @ k))


def velocity_jacobian(vector: np.ndarray) -> np.ndarray:
    """d(qvel)/d(x) at a posture vector, (nv, nv): identity but the root-rotation block.

    MuJoCo's free-joint angular velocity is in the body frame, hence the right Jacobian.
    """
    nv = vector.shape[-1]
    d = np.eye(nv)
    d[3:6, 3:6] = right_jacobian(vector[3:6])
    return d
