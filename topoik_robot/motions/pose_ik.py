"""Small damped-least-squares IK used to author keyframes of the embedded motion library.

Places named points of a :class:`~topoik_robot.character.Character` (sites or body
origins, e.g. ``"rhand"``, ``"rradius"`` (the elbow), ``"body:rhand"`` (the wrist)) at
world targets (metres) by moving a chosen subset of hinges and, optionally, the root.
Not the paper's solver: a plain authoring tool, run once per keyframe.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from ..audit import scene_path
from ..character import Character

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
            pts = np.concatenate([d.xpos[1:], d.site_xpos])[idx]
            e = (tgt - pts).reshape(-1)
            err = float(np.max(np.linalg.norm((tgt - pts), axis=1), initial=0.0))
            crow, cdef, deep = (clearance.rows(q, dofs) if clearance is not None
                                else (None, None, 0.0))
            if err < tol and (crow is None or crow.shape[0] == 0):
                break
            mujoco.mj_comPos(c.model, d)  # mj_jac* need cdof / subtree_com, not only xpos
            jac = c.point_jacobian_idx(q, idx, fk_done=True).reshape(-1, c.nv)[:, dofs]
            jw = jac * w[:, None]
            a = jw.T @ jw + (damping ** 2 + stiffness) * np.eye(dofs.size)
            b = jw.T @ (e * w)
            if crow is not None and crow.shape[0]:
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
