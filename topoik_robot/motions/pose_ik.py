"""Small damped-least-squares IK for authoring and retargeting, not the paper's solver.

:meth:`PoseIK.solve` places named points of a :class:`~topoik_robot.character.Character`
(sites or body origins, e.g. ``"rhand"``, ``"rradius"`` (the elbow), ``"body:rhand"``
(the wrist)) at world targets (metres) by moving a chosen subset of hinges and,
optionally, the root; it authors the keyframes of the embedded motion library, one pose
at a time, and can push limbs out of contact in a scene (:class:`Clearance`).
:meth:`PoseIK.reach_hand` moves one arm's hand joint toward targets for a batch of
poses at once (analytic arm kinematics, vectorized over frames); retargeting uses it to
keep where a hand is relative to the body (:mod:`.hand_relations`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..character import Character
from ..kinematics import points_of
from ..rotations import axis_angle_matrix, axis_angle_product
from ..scenes import scene_path
from .conventions import Bone, bone_layout

#: hinges of each limb chain, by prefix (clavicle to hand, femur to toes)
ARM = ("clavicle_rz", "clavicle_ry", "humerus_rz", "humerus_ry", "humerus_rx", "radius_rx",
       "wrist_ry", "hand_rz", "hand_rx")
LEG = ("femur_rz", "femur_ry", "femur_rx", "tibia_rx", "foot_rz", "foot_rx")
SPINE = tuple(f"{b}_{a}" for b in ("lowerback", "upperback", "thorax") for a in ("rx", "ry", "rz"))


def chain(side: str, limb: Sequence[str]) -> list[str]:
    """Hinge names of a limb of one side, e.g. ``chain("r", ARM)``."""
    return [side + j for j in limb]


class Clearance:
    """Contacts of a scene (``basic``, ``chair``, ``ladder``) closer than a gap, with the
    Jacobian of their distance, so IK can push limbs apart (authoring aid, not the audit).

    The scene must put the humanoid first (same qpos/qvel layout as the character).
    """

    def __init__(self, scene: str, gap: float = 0.004, floor: bool = False) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(scene_path(scene)))
        self.model.geom_margin[:] = gap + 0.01
        self.data = mujoco.MjData(self.model)
        self.gap = gap
        self.floor = floor
        self._plane = self.model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE

    def rows(self, q: np.ndarray, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(J (n, len(dofs)), deficit (n,), deepest penetration (m, >= 0)) of contacts whose
        distance is below ``gap``; ``J dq = deficit`` removes them to first order."""
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_collision(m, d)
        jrows, defs, deepest = [], [], 0.0
        j1 = np.zeros((3, m.nv))
        j2 = np.zeros((3, m.nv))
        for c in d.contact[: d.ncon]:
            if c.dist >= self.gap:
                continue
            g1, g2 = int(c.geom1), int(c.geom2)
            if not self.floor and (self._plane[g1] or self._plane[g2]):
                continue
            deepest = max(deepest, -float(c.dist))
            n = np.array(c.frame[:3])
            b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
            j1[:] = 0.0
            j2[:] = 0.0
            if b1 > 0:
                mujoco.mj_jac(m, d, j1, None, c.pos, b1)
            if b2 > 0:
                mujoco.mj_jac(m, d, j2, None, c.pos, b2)
            jrows.append(n @ (j2 - j1)[:, dofs])
            defs.append(self.gap - float(c.dist))
        if not jrows:
            return np.zeros((0, dofs.size)), np.zeros(0), 0.0
        return np.array(jrows), np.array(defs), deepest


@dataclass(frozen=True)
class _Arm:
    """The bones of one arm, shoulder (humerus) to hand, and the humanoid's model."""

    humerus: Bone
    radius: Bone
    wrist: Bone
    hand: Bone
    body_pos: np.ndarray  # (nbody, 3) body origins in their parents' frames, metres


def _arm_fk(arm: _Arm, r_clav: np.ndarray, p_sh: np.ndarray,
            ang: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand-joint position (T, 3) for humerus (3) + radius (1) + wrist angles ``ang``
    (T, 4 + k), given the clavicle's world rotation (T, 3, 3) and the shoulder (humerus
    origin) (T, 3); and its Jacobian (T, 3, 4) in the humerus and radius angles."""
    hum, rad = arm.humerus, arm.radius
    r = r_clav
    axes, pivots = [], []
    for i in range(3):
        axes.append(r @ hum.axes[i])
        pivots.append(p_sh)
        r = r @ axis_angle_matrix(hum.axes[i], ang[:, i])
    p_el = p_sh + r @ arm.body_pos[rad.body]
    axes.append(r @ rad.axes[0])
    pivots.append(p_el)
    r = r @ axis_angle_matrix(rad.axes[0], ang[:, 3])
    p_wr = p_el + r @ arm.body_pos[arm.wrist.body]
    r = r @ axis_angle_product(arm.wrist.axes, ang[:, 4:])
    p_hand = p_wr + r @ arm.body_pos[arm.hand.body]
    jac = np.stack([np.cross(ax, p_hand - pv) for ax, pv in zip(axes, pivots, strict=True)],
                   axis=2)
    return p_hand, jac


class PoseIK:
    """Damped least squares on ``Character.point_jacobian`` with joint-limit clamping."""

    def __init__(self, character: Character) -> None:
        self.char = character
        self._dof_of_joint = {n: int(character.hinge_dof[i])
                              for i, n in enumerate(character.joint_names)}

    def dofs(self, joints: Sequence[str], root: str = "fixed") -> np.ndarray:
        """Velocity indices of the given hinges plus the root (``fixed``, ``translate``,
        ``height`` (z only) or ``free``)."""
        extra = {"fixed": [], "height": [2], "translate": [0, 1, 2],
                 "free": [0, 1, 2, 3, 4, 5]}[root]
        return np.array(extra + [self._dof_of_joint[j] for j in joints], dtype=int)

    def solve(
        self,
        pose: np.ndarray,
        targets: Mapping[str, np.ndarray],
        joints: Sequence[str],
        *,
        root: str = "fixed",
        weights: Mapping[str, float] | None = None,
        iterations: int = 60,
        damping: float = 0.03,
        stiffness: float = 0.0,
        tol: float = 2e-4,
        clearance: Clearance | None = None,
        clearance_weight: float = 3.0,
    ) -> tuple[np.ndarray, float]:
        """Pose (nq,) with the named points moved toward their world targets (3,), metres.

        ``weights`` scale each target's error (default 1). ``stiffness`` pulls the moved
        joints back toward their starting angles (a soft preference, radians).
        With ``clearance``, contacts closer than its gap are pushed apart too (weighted
        ``clearance_weight`` against the targets). Returns the pose and the largest
        remaining target error (m).
        """
        c = self.char
        names = list(targets)
        idx = np.array([c.point_index(n) for n in names], dtype=int)
        tgt = np.array([np.asarray(targets[n], float) for n in names]).reshape(-1, 3)
        w = np.repeat(np.array([(weights or {}).get(n, 1.0) for n in names]), 3)
        dofs = self.dofs(joints, root)
        q = c.clip_to_ranges(np.array(pose, float))
        q_start = q.copy()
        hinge_q = np.full(c.nv, -1)
        hinge_q[c.hinge_dof] = c.hinge_qpos
        dof_q = hinge_q[dofs]
        err = np.inf
        for _ in range(iterations):
            d = c.kinematics(q)
            pts = points_of(d)[idx]
            e = (tgt - pts).reshape(-1)
            err = float(np.max(np.linalg.norm((tgt - pts), axis=1), initial=0.0))
            if clearance is not None:
                crow, cdef, _ = clearance.rows(q, dofs)
            else:
                crow, cdef = np.zeros((0, dofs.size)), np.zeros(0)
            if err < tol and crow.shape[0] == 0:
                break
            mujoco.mj_comPos(c.model, d)  # mj_jac* need cdof / subtree_com, not only xpos
            jac = c.point_jacobian_idx(q, idx, fk_done=True).reshape(-1, c.nv)[:, dofs]
            jw = jac * w[:, None]
            a = jw.T @ jw + (damping ** 2 + stiffness) * np.eye(dofs.size)
            b = jw.T @ (e * w)
            if crow.shape[0]:
                a += clearance_weight ** 2 * crow.T @ crow
                b += clearance_weight ** 2 * crow.T @ cdef
            if stiffness > 0:
                at = np.maximum(dof_q, 0)
                pull = np.where(dof_q >= 0, q_start[at] - q[at], 0.0)
                b += stiffness * pull
            step = np.linalg.solve(a, b)
            dq = np.zeros(c.nv)
            dq[dofs] = step
            q = c.clip_to_ranges(c.integrate(q, dq))
        return q, err

    def reach_hand(self, poses: np.ndarray, side: str, goal: np.ndarray, *,
                   iterations: int = 12, damping: float = 0.03) -> np.ndarray:
        """Poses (B, nq) with the humerus (3) and radius (1) hinges of arm ``side``
        (``"l"``/``"r"``) moved so its hand joint (the origin of body ``<side>hand``)
        approaches ``goal`` (B, 3), metres.

        Damped least squares (``dq = J^T (J J^T + damping^2 I)^-1 e``) on the analytic
        arm chain, all poses at once, hinge ranges kept each step; the clavicle, wrist and
        hand keep their angles. Purely kinematic: no collision geometry.
        """
        lay = bone_layout(self.char)
        hum, rad, wri, hand = (lay.by_name[f"{side}{n}"]
                               for n in ("humerus", "radius", "wrist", "hand"))
        arm = _Arm(hum, rad, wri, hand, self.char.model.body_pos)
        clavicle = lay.by_name[f"{side}clavicle"].body
        q = np.array(poses, dtype=float)
        r_clav, p_sh = np.empty((len(q), 3, 3)), np.empty((len(q), 3))
        for i, x in enumerate(q):
            d = self.char.kinematics(x)
            r_clav[i] = d.xmat[clavicle].reshape(3, 3)
            p_sh[i] = d.xpos[hum.body]
        cols = np.concatenate([hum.qpos, rad.qpos, wri.qpos])
        lo = np.concatenate([hum.lo, rad.lo, wri.lo])[:4]
        hi = np.concatenate([hum.hi, rad.hi, wri.hi])[:4]
        ang = q[:, cols]
        for _ in range(iterations):
            p, jac = _arm_fk(arm, r_clav, p_sh, ang)
            err = goal - p
            jjt = jac @ np.swapaxes(jac, 1, 2) + damping ** 2 * np.eye(3)
            step = np.einsum("tji,tj->ti", jac, np.linalg.solve(jjt, err[..., None])[..., 0])
            ang[:, :4] = np.clip(ang[:, :4] + step, lo, hi)
        q[:, cols] = ang
        return q
