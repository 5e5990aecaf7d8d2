"""editor/scene.py: the editor's model (non-colliding mocap handles) and the database fit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from topoik_robot.character import END_EFFECTORS
from topoik_robot.editor import HANDLE_PREFIX, PostureEditor
from topoik_robot.errors import EditorError


def test_model_has_non_colliding_handles_and_matches_scene(editor):
    m = editor.model
    assert m.nmocap == len(END_EFFECTORS)
    for n in END_EFFECTORS:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, HANDLE_PREFIX + n)
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
    # the audit's model has no handles; qpos maps onto both
    assert editor.audit.model.nmocap == 0
    assert editor.scene_pose().shape == (editor.audit.model.nq,)
    np.testing.assert_allclose(editor.data.site_xpos[
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "rhand")],
        editor.character.site_position(editor.pose, "rhand"), atol=1e-9)


def test_a_database_of_another_scene_is_refused(db):
    with pytest.raises(EditorError, match="built for scene 'basic', not 'chair'"):
        PostureEditor(db, "chair")
