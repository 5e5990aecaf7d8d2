"""Left-right mirroring of humanoid poses (reflection y -> -y of the world).

A hinge about axis ``a`` of a left bone maps to its right counterpart about ``M a``
(``M = diag(1, -1, 1)``) with the angle negated (a reflection reverses rotations): the
sign is -1 where the counterpart's axis equals ``M a`` and +1 where it equals ``-M a``.
The CMU mean skeleton is only nearly symmetric, so a mirrored pose is a pose of the
same character, not an exact reflection (differences of a few millimetres).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..character import Character


def _partner(name: str) -> str:
    if name[:1] == "l" and not name.startswith("lower"):
        return "r" + name[1:]
    if name[:1] == "r" and not name.startswith("root"):
        return "l" + name[1:]
    return name


class Mirror:
    """Precomputed index/sign maps; ``__call__`` mirrors (nq,) or (B, nq) poses."""

    def __init__(self, character: Character) -> None:
        m = character.model
        names = character.joint_names
        index = {n: i for i, n in enumerate(names)}
        src = np.arange(character.nq)
        sign = np.ones(character.nq)
        flip = np.array([1.0, -1.0, 1.0])
        for i, n in enumerate(names):
            p = _partner(n)
            if p not in index:
                raise ValueError(f"no mirror partner for hinge {n!r}")
            j = index[p]
            jid_i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
            jid_j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, p)
            dot = float((flip * m.jnt_axis[jid_i]) @ m.jnt_axis[jid_j])
            if abs(abs(dot) - 1.0) > 0.05:
                raise ValueError(f"hinges {n!r} and {p!r} are not mirror images")
            qi = character.hinge_qpos[i]
            src[qi] = character.hinge_qpos[j]
            sign[qi] = -1.0 if dot > 0 else 1.0
        # root: position y -> -y; quaternion (w, x, y, z) -> (w, -x, y, -z)
        sign[1] = -1.0
        sign[4] = -1.0
        sign[6] = -1.0
        self.src = src
        self.sign = sign

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        q = np.asarray(poses, dtype=float)
        return q[..., self.src] * self.sign
