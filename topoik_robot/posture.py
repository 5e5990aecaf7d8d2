"""Posture vectors: a flat, linear-blendable coordinate for PCA over poses.

A pose (``qpos``, length nq) holds the root quaternion, which cannot be blended linearly.
The *posture vector* (length nv) replaces it by a rotation vector:
``x = [root position (3, m), root rotation vector (3, rad), hinge angles (nv - 6, rad)]``.
Its dimension equals MuJoCo's velocity space; only the root rotation differs, and
:func:`right_jacobian` maps a change of its rotation vector to MuJoCo's body-frame angular
velocity, so MuJoCo's Jacobians chain with the PCA basis.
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


def right_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """SO(3) right Jacobian (3, 3): body angular velocity = J_r(phi) @ d(phi)/dt.

    ``J_r = I - a [phi]x + b [phi]x^2`` with ``a = (1 - cos t) / t^2``,
    ``b = (t - sin t) / t^3``, t = |phi| (series near 0); scalar math, called every iteration.
    """
    x, y, z = (float(v) for v in rotvec)
    t2 = x * x + y * y + z * z
    if t2 < 1e-12:
        a, b = 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    else:
        t = math.sqrt(t2)
        a, b = (1.0 - math.cos(t)) / t2, (t - math.sin(t)) / (t2 * t)
    # [phi]x^2 = phi phi^T - t^2 I
    return np.array([
        [1.0 + b * (x * x - t2), a * z + b * x * y, -a * y + b * x * z],
        [-a * z + b * x * y, 1.0 + b * (y * y - t2), a * x + b * y * z],
        [a * y + b * x * z, -a * x + b * y * z, 1.0 + b * (z * z - t2)],
    ])
