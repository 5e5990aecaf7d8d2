"""Hinge angles of a bone: from a target rotation, and into the joint ranges.

A humanoid bone carries 1 to 3 hinges (:class:`~.conventions.Bone`). :func:`fit_hinges`
turns a target local rotation into its hinge angles: an exact Euler decomposition for a
z, y, x triple on an orthonormal axis frame, least squares (closed-form coordinate
descent on the Frobenius error) for 1- and 2-dof bones.

:func:`finish_angles` then makes the angles fit the joint: wrapped into (-180, 180]
degrees, or shifted by 360 where that lands inside the range; for 3-dof bones the
equivalent triple ``(a+180, 180-b, c+180)`` is taken when it lies inside the ranges and
the first does not, or, when both are inside, when it is nearer the previous frame. Then
angles are clamped to the ranges, and the clamps are counted per hinge.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..rotations import axis_angle_matrix, axis_angle_product, nearest_axis_angle, wrap_degrees
from .conventions import Bone


def _violation(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(lo - a, 0.0) + np.maximum(a - hi, 0.0)


def _into_range(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Wrapped angles (rad), shifted by +-2 pi where that reduces the range violation."""
    a = np.deg2rad(wrap_degrees(np.rad2deg(a)))
    best, vbest = a, _violation(a, lo, hi)
    for shift in (-2 * np.pi, 2 * np.pi):
        b = a + shift
        vb = _violation(b, lo, hi)
        better = vb < vbest - 1e-12
        best = np.where(better, b, best)
        vbest = np.where(better, vb, vbest)
    return best


def _wrapdist(x: float, y: float) -> float:
    d = (x - y + np.pi) % (2 * np.pi) - np.pi
    return d * d


def _choose_triple(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """For (T, 3) Euler angles (rad, declared order) pick (a, b, c) or (a+pi, pi-b, c+pi)."""
    alt = np.stack([a[:, 0] + np.pi, np.pi - a[:, 1], a[:, 2] + np.pi], axis=1)
    a = _into_range(a, lo, hi)
    alt = _into_range(alt, lo, hi)
    va = _violation(a, lo, hi).sum(axis=1)
    vb = _violation(alt, lo, hi).sum(axis=1)
    use_alt = vb < va - 1e-9
    tie = np.abs(vb - va) <= 1e-9
    out = np.where(use_alt[:, None], alt, a)
    if np.any(tie):
        # nearest the previous frame (the rest pose for frame 0), sequentially
        prev = np.zeros(3)
        a_l, alt_l = a.tolist(), alt.tolist()
        tie_l, out_l = tie.tolist(), out.tolist()
        for t in range(a.shape[0]):
            if tie_l[t]:
                da = sum(_wrapdist(x, y) for x, y in zip(a_l[t], prev, strict=True))
                db = sum(_wrapdist(x, y) for x, y in zip(alt_l[t], prev, strict=True))
                out_l[t] = alt_l[t] if db < da else a_l[t]
            prev = out_l[t]
        out = np.asarray(out_l)
    return out


def finish_angles(bone: Bone, ang: np.ndarray, clamped: dict[str, int]) -> np.ndarray:
    """Hinge angles (T, k) radians of ``bone`` made to fit its ranges: the Euler triple
    chosen, wrapped, clamped. ``clamped`` (hinge name -> frames) counts the clamps."""
    if ang.shape[1] == 3:
        ang = _choose_triple(ang, bone.lo, bone.hi)
    else:
        ang = _into_range(ang, bone.lo, bone.hi)
    out = np.clip(ang, bone.lo, bone.hi)
    hit = np.abs(out - ang) > 1e-9
    for k, dof in enumerate(bone.dofs):
        n = int(hit[:, k].sum())
        if n:
            clamped[f"{bone.name}_{dof}"] = clamped.get(f"{bone.name}_{dof}", 0) + n
    return out


def hinge_frame(bone: Bone) -> np.ndarray | None:
    """C = [x y z] axis frame (3, 3) of a 3-dof bone (columns), or None when the bone has
    other hinges or its axes are not orthonormal."""
    if set(bone.dofs) != {"rx", "ry", "rz"}:
        return None
    c = np.stack([bone.axes[bone.dofs.index(d)] for d in ("rx", "ry", "rz")], axis=1)
    if abs(np.linalg.det(c) - 1.0) > 1e-3 or np.abs(c.T @ c - np.eye(3)).max() > 1e-3:
        return None
    return c


def bone_rotation(bone: Bone, ang: np.ndarray) -> np.ndarray:
    """Local rotations (T, 3, 3) of ``bone`` for hinge angles ``ang`` (T, k), radians."""
    return axis_angle_product(bone.axes, ang)


def fit_hinges(bone: Bone, target: np.ndarray, iterations: int = 25) -> np.ndarray:
    """Hinge angles (T, k), radians, whose product of rotations best matches ``target``
    (T, 3, 3), the bone's local rotation.

    Exact Euler decomposition for a z, y, x triple on an orthonormal frame; otherwise
    coordinate descent, each step the closed-form best angle about one axis.
    """
    k = len(bone.dofs)
    t = target.shape[0]
    if k == 0:
        return np.zeros((t, 0))
    c = hinge_frame(bone)
    if c is not None and bone.dofs == ("rz", "ry", "rx"):
        m = np.einsum("ji,tjk,kl->til", c, target, c)  # C^T L C
        zyx: np.ndarray = Rotation.from_matrix(m).as_euler("ZYX")  # R = Rz Ry Rx
        return zyx
    ang = np.zeros((t, k))
    mats = [np.broadcast_to(np.eye(3), (t, 3, 3)).copy() for _ in range(k)]
    for _ in range(iterations if k > 1 else 1):
        for i in range(k):
            pre = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
            for j in range(i):
                pre = pre @ mats[j]
            post = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
            for j in range(i + 1, k):
                post = post @ mats[j]
            sub = np.swapaxes(pre, 1, 2) @ target @ np.swapaxes(post, 1, 2)
            ang[:, i] = nearest_axis_angle(sub, bone.axes[i])
            mats[i] = axis_angle_matrix(bone.axes[i], ang[:, i])
    return ang
