"""The editor's scene: the audit scene's model plus one mocap handle per end effector.

The model is generated with :class:`mujoco.MjSpec` (no duplicated XML). Handle geoms have
contype/conaffinity 0, so they never collide, and the audit runs on
:class:`~topoik_robot.audit.ContactAudit`'s own scene model, which has no handles. Poses
are mapped between the character, the audit scene and the editor model by joint name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..audit import ContactAudit
from ..errors import EditorError
from ..scenes import SCENES

if TYPE_CHECKING:
    from ..database import MotionDatabase

HANDLE_PREFIX = "handle_"
HANDLE_RADIUS = 0.045

#: RGBA colours of the editor.
COLLIDING_RGBA = np.array([0.9, 0.1, 0.1, 1.0])
PINNED_RGBA = np.array([0.1, 0.8, 0.25, 0.75])  # pinned and reached
STRAINED_RGBA = np.array([1.0, 0.75, 0.0, 0.85])  # pinned, not reached (> reach_tolerance)
FREE_RGBA = np.array([0.6, 0.6, 0.65, 0.35])
DRAGGED_RGBA = np.array([0.2, 0.5, 1.0, 0.85])


def check_database_fits(db: MotionDatabase, scene: str | Path, source: object = "the database",
                        audit: ContactAudit | None = None) -> None:
    """Refuse a database built for another scene (its poses sit relative to another object:
    a basic database in the chair scene starts 10 cm inside the chair) or another humanoid.

    Raises :class:`EditorError` naming the database, its scene and the scene asked for.
    """
    scene = str(scene)
    if scene in SCENES and db.scene != scene:
        raise EditorError(f"{source} was built for scene {db.scene!r}, not {scene!r}: its "
                          f"postures would not fit the {scene} scene; use the {scene} "
                          f"database (default) or --scene {db.scene}")
    audit_nq = (audit or ContactAudit(scene)).nq
    if db.nq != audit_nq:
        raise EditorError(f"{source} has poses of {db.nq} values, scene {scene!r} needs "
                          f"{audit_nq}")



def qpos_map(src: mujoco.MjModel, dst: mujoco.MjModel) -> np.ndarray:
    """Index array ``idx`` with ``dst_qpos[idx] = src_qpos`` by joint name.

    Raises :class:`EditorError` when a joint of ``src`` is missing in ``dst``.
    """
    idx = np.empty(src.nq, dtype=int)
    for j in range(src.njnt):
        name = mujoco.mj_id2name(src, mujoco.mjtObj.mjOBJ_JOINT, j)
        k = mujoco.mj_name2id(dst, mujoco.mjtObj.mjOBJ_JOINT, name) if name else -1
        if k < 0:
            raise EditorError(f"joint {name!r} of the character is missing in the scene model")
        width = {mujoco.mjtJoint.mjJNT_FREE: 7, mujoco.mjtJoint.mjJNT_BALL: 4}.get(
            int(src.jnt_type[j]), 1)
        a, b = int(src.jnt_qposadr[j]), int(dst.jnt_qposadr[k])
        idx[a:a + width] = np.arange(b, b + width)
    return idx


def build_editor_model(scene_path: str | Path,
                       positions: Mapping[str, Sequence[float] | np.ndarray]
                       ) -> mujoco.MjModel:
    """The scene's model plus one non-colliding mocap sphere per handle (via MjSpec)."""
    spec = mujoco.MjSpec.from_file(str(scene_path))
    for name, pos in positions.items():
        body = spec.worldbody.add_body(name=HANDLE_PREFIX + name, mocap=True,
                                       pos=[float(x) for x in pos])
        body.add_geom(name=HANDLE_PREFIX + name, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[HANDLE_RADIUS, 0, 0], contype=0, conaffinity=0,
                      rgba=FREE_RGBA.tolist(), mass=0.001)
    return spec.compile()
