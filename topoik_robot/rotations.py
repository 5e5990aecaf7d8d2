"""Rotations: matrices, quaternions (w x y z), rotation vectors and Euler angles, in one place.

Angles are radians unless a name says degrees; quaternions are MuJoCo's (w, x, y, z).
Functions take arrays with leading batch dimensions where the shapes say ``(...)``; the
scalar (one pose) paths use plain floats, since the solver calls them every iteration.
"""

from __future__ import annotations

import math

import numpy as np

#: CMU (Y-up, facing +z) to MuJoCo (Z-up, facing +x): a CMU vector (x, y, z) is (z, x, y).
CMU_TO_MUJOCO = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


#: The skew (cross-product) matrix as a linear map of the axis: rows (e, c), columns d,
#: ``SKEW_BASIS[3 e + c, d] = epsilon_{c d e}``, so
#: ``(a x p)[c] = sum_e p[e] (SKEW_BASIS @ a)[3 e + c]`` (all axes' matrices in one product).
SKEW_BASIS = np.zeros((9, 3))
for _c, _d, _e in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    SKEW_BASIS[3 * _e + _c, _d] = 1.0
    SKEW_BASIS[3 * _d + _c, _e] = -1.0
del _c, _d, _e


# ----------------------------------------------------------------------------- angles
def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Wrap angles (degrees, any shape) into (-180, 180]."""
    return 180.0 - np.mod(180.0 - np.asarray(a, dtype=float), 360.0)


# ----------------------------------------------------------------------------- matrices
def axis_rotation(axis: str, angle: np.ndarray | float) -> np.ndarray:
    """Rotations about coordinate axis ``"X"``, ``"Y"`` or ``"Z"``: angle (...,) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    if axis == "X":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "Y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rot_x(a: float) -> np.ndarray:
    """Rotation (3, 3) about x by ``a``."""
    return axis_rotation("X", a)


def rot_y(a: float) -> np.ndarray:
    """Rotation (3, 3) about y by ``a``."""
    return axis_rotation("Y", a)


def rot_z(a: float) -> np.ndarray:
    """Rotation (3, 3) about z by ``a``."""
    return axis_rotation("Z", a)


def euler_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Fixed-axis Euler rotation: apply about ``order[0]`` first, then ``order[1]``, ...

    ``angles`` (..., len(order)) radians, ``order`` like "XYZ" -> (..., 3, 3); for "XYZ" this
    is ``Rz @ Ry @ Rx``, the Acclaim convention for both ``axis`` and AMC values.
    """
    angles = np.asarray(angles, dtype=float)
    out = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for k, ax in enumerate(order.upper()):
        out = axis_rotation(ax, angles[..., k]) @ out
    return out


def axis_angle_matrix(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rotations about a fixed unit axis (3,) by angles (T,) -> (T, 3, 3) (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def axis_angle_product(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``R(axes[0], angles[:, 0]) @ R(axes[1], angles[:, 1]) @ ...``: the rotation of a chain
    of hinges on one body. axes (k, 3) unit, angles (T, k) -> (T, 3, 3) (identity for k = 0)."""
    out = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    for i in range(angles.shape[1]):
        out = out @ axis_angle_matrix(axes[i], angles[:, i])
    return out


def nearest_axis_angle(target: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angles (T,) of the rotations about unit ``axis`` (3,) nearest (Frobenius) to the
    matrices ``target`` (T, 3, 3): ``atan2(w . a, tr R - a^T R a)``, w the skew part of R."""
    w = np.stack([target[:, 2, 1] - target[:, 1, 2], target[:, 0, 2] - target[:, 2, 0],
                  target[:, 1, 0] - target[:, 0, 1]], axis=1)
    tr = np.trace(target, axis1=1, axis2=2)
    eme = np.einsum("i,tij,j->t", axis, target, axis)
    return np.arctan2(w @ axis, tr - eme)


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) -> quaternions (T, 4) w x y z with w >= 0."""
    from scipy.spatial.transform import Rotation  # only the importers need scipy's start-up

    xyzw = Rotation.from_matrix(rot).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


# ----------------------------------------------------------------------------- quaternions
def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The product ``a b`` of two quaternions (4,) w x y z."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def euler_quat(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """q = qz(yaw) qy(pitch) qx(roll), degrees -> (w, x, y, z)."""
    y, p, r = np.deg2rad([yaw, pitch, roll]) / 2
    qz = np.array([np.cos(y), 0, 0, np.sin(y)])
    qy = np.array([np.cos(p), 0, np.sin(p), 0])
    qx = np.array([np.cos(r), np.sin(r), 0, 0])
    return quat_multiply(quat_multiply(qz, qy), qx)


def heading(quat: np.ndarray) -> np.ndarray | float:
    """Yaw (radians) of the forward axis of unit quaternions (..., 4) w x y z."""
    if quat.ndim == 1:  # the per-frame path: scalar math beats array overhead
        w, x, y, z = (float(v) for v in quat)
        return math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
    qw, qx, qy, qz = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.arctan2(2 * (qx * qy + qw * qz), 1 - 2 * (qy * qy + qz * qz))


def turn(quat: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """``q_z(yaw) * quat``: quaternions (..., 4) turned about the world vertical axis."""
    if quat.ndim == 1:
        w, x, y, z = (float(v) for v in quat)
        c, s = math.cos(yaw / 2), math.sin(yaw / 2)
        return np.array([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w])
    ca, sa = np.cos(np.divide(yaw, 2)), np.sin(np.divide(yaw, 2))
    qw, qx, qy, qz = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.stack([ca * qw - sa * qz, ca * qx - sa * qy, ca * qy + sa * qx, ca * qz + sa * qw],
                    axis=-1)


# ----------------------------------------------------------------------------- rotation vectors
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
