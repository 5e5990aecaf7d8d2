"""editor/state.py: PostureEditor's logic without a window (drag, pin, undo, record, save)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import with_degrees

from topoik_robot._atomic import save_npz
from topoik_robot.audit import ContactAudit
from topoik_robot.character import END_EFFECTORS
from topoik_robot.editor import PostureEditor
from topoik_robot.errors import EditorError


def _drag(ed: PostureEditor, name: str, offset, frames: int = 20) -> None:
    start = ed.handles[name].position.copy()
    for k in range(frames):
        ed.drag(name, start + np.asarray(offset) * (k + 1) / frames)
        ed.step()
    ed.end_drag()


def test_defaults_feet_pinned_hands_free(editor):
    assert set(editor.targets()) == {"lfoot", "rfoot"}
    assert not editor.handles["rhand"].pinned


def test_drag_reaches_target_and_pins(editor):
    start = editor.handles["rhand"].position.copy()
    feet = {n: editor.handles[n].position.copy() for n in ("lfoot", "rfoot")}
    _drag(editor, "rhand", [0.25, 0.0, 0.45])
    for _ in range(10):
        info = editor.step()
    assert editor.handles["rhand"].pinned
    hand = editor.character.site_position(editor.pose, "rhand")
    np.testing.assert_allclose(hand, start + [0.25, 0.0, 0.45], atol=5e-3)
    for n, p in feet.items():
        np.testing.assert_allclose(editor.character.site_position(editor.pose, n), p, atol=5e-3)
    assert info.max_error < 5e-3
    assert info.penetrations == 0


def test_free_handles_follow_end_effectors(editor):
    _drag(editor, "rhand", [0.2, 0.0, 0.3])
    head = editor.character.site_position(editor.pose, "head")
    np.testing.assert_allclose(editor.handles["head"].position, head, atol=1e-9)


def test_idle_frames_skip_the_solver(editor):
    _drag(editor, "rhand", [0.1, 0.0, 0.2])
    infos = [editor.step() for _ in range(100)]
    assert not infos[-1].solved
    before = editor.pose.copy()
    editor.step()
    np.testing.assert_array_equal(editor.pose, before)


def test_undo_restores_state_before_the_drag(editor):
    pose0 = editor.pose.copy()
    _drag(editor, "lhand", [0.2, 0.1, 0.4])
    assert not np.allclose(editor.pose, pose0)
    assert editor.undo()
    np.testing.assert_array_equal(editor.pose, pose0)
    assert not editor.handles["lhand"].pinned
    assert not editor.undo()  # stack empty


def test_pin_release_toggle_and_reset(editor):
    assert editor.toggle_pin("head") is True
    assert "head" in editor.targets()
    editor.set_pinned("lfoot", False)
    assert "lfoot" not in editor.targets()
    _drag(editor, "rhand", [0.2, 0.0, 0.2])
    editor.reset()
    np.testing.assert_array_equal(editor.pose, editor.initial_pose)
    assert set(editor.targets()) == {"lfoot", "rfoot"}
    with pytest.raises(EditorError):
        editor.toggle_pin("tail")


def test_method_switch(editor):
    assert editor.toggle_method() == "kinematic"
    assert type(editor.solver).__name__ == "KinematicIK"
    _drag(editor, "rhand", [0.2, 0.0, 0.3])
    assert editor.last_info.method == "kinematic"
    editor.set_method("topology")
    with pytest.raises(EditorError):
        editor.set_method("magic")


def test_colliding_bodies_turn_red(editor):
    # Force a self-penetration: cross the thighs (and the hands) by swinging the legs in.
    ch = editor.character
    editor.pose = with_degrees(ch, editor.pose, lfemur_rz=40.0, rfemur_rz=-40.0)
    editor.set_pinned("lfoot", False)
    editor.set_pinned("rfoot", False)  # no targets: the solver leaves the pose alone
    info = editor.step()
    report = ContactAudit("basic").check(editor.scene_pose())
    assert info.penetrations == report.count
    assert report.count and {"lfemur", "rfemur"} <= report.bodies
    red = editor.model.geom_rgba
    for body in report.bodies:
        b = mujoco.mj_name2id(editor.model, mujoco.mjtObj.mjOBJ_BODY, body)
        for g in np.flatnonzero(editor.model.geom_bodyid == b):
            np.testing.assert_allclose(red[g], [0.9, 0.1, 0.1, 1.0])
    # a body that does not collide keeps its colour
    head = mujoco.mj_name2id(editor.model, mujoco.mjtObj.mjOBJ_BODY, "head")
    if "head" not in report.bodies:
        g = np.flatnonzero(editor.model.geom_bodyid == head)[0]
        np.testing.assert_allclose(red[g], editor.base_rgba[g])


def test_record_and_export_motion(editor, tmp_path):
    with pytest.raises(EditorError):
        editor.export_recording(tmp_path / "none.npz")
    editor.start_recording()
    _drag(editor, "rhand", [0.2, 0.0, 0.3], frames=30)
    editor.stop_recording()
    editor.step()  # not recorded
    assert editor.recorded_frames == 30 and editor.unexported
    out = editor.export_recording(tmp_path / "motion.npz")
    assert not editor.unexported
    with np.load(out, allow_pickle=False) as z:
        assert z["qpos"].shape == (30, editor.character.nq)
        assert float(z["fps"]) == editor.fps
    # resampling to half the rate keeps the duration
    assert editor.recorded_motion(editor.fps / 2).shape[0] == 15
    assert not list(tmp_path.glob("*.tmp"))


def test_save_posture_atomic(editor, tmp_path):
    out = editor.save_posture(tmp_path / "pose")
    assert out.name == "pose.npz"
    with np.load(out, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["qpos"][0], editor.pose)
        assert list(z["handle_names"]) == list(END_EFFECTORS)
    save_npz(out, qpos=np.zeros((1, 3)))  # replaces
    with np.load(out) as z:
        assert z["qpos"].shape == (1, 3)
    assert [p.name for p in tmp_path.iterdir()] == ["pose.npz"]


def test_toggle_keeps_the_paper_variant(editor, monkeypatch):
    from topoik_robot.editor import state as editor_module
    from topoik_robot.solver import SOLVERS

    methods = {**SOLVERS, "topology-paper": SOLVERS["topology"],
               "kinematic-paper": SOLVERS["kinematic"]}
    monkeypatch.setattr(editor_module, "SOLVERS", methods)
    editor.set_method("topology-paper")
    assert editor.toggle_method() == "kinematic-paper"
    assert editor.toggle_method() == "topology-paper"
