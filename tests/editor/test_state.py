"""The posture editor (issue 7): logic without a window, and the viewer under Xvfb."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from conftest import REPO

from topoik_robot._atomic import save_npz
from topoik_robot.audit import ContactAudit
from topoik_robot.character import END_EFFECTORS
from topoik_robot.editor import (
    HANDLE_PREFIX,
    PostureEditor,
    ScriptPlayer,
    load_script,
    parse_script,
)
from topoik_robot.errors import EditorError


@pytest.fixture(scope="module")
def db_file(tmp_path_factory):
    from topoik_robot.database import MotionDatabase

    path = tmp_path_factory.mktemp("editor_db") / "basic.npz"
    MotionDatabase.default("basic").save(path)
    return path


@pytest.fixture(scope="module")
def db(db_file):
    from topoik_robot.database import MotionDatabase

    return MotionDatabase.load(db_file)


@pytest.fixture
def editor(db):
    return PostureEditor(db)


def _drag(ed: PostureEditor, name: str, offset, frames: int = 20) -> None:
    start = ed.handles[name].position.copy()
    for k in range(frames):
        ed.drag(name, start + np.asarray(offset) * (k + 1) / frames)
        ed.step()
    ed.end_drag()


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
    q = editor.pose.copy()
    for name, deg in (("lfemur_rz", 40.0), ("rfemur_rz", -40.0)):
        q[ch.hinge_qpos[ch.joint_index(name)]] = np.deg2rad(deg)
    editor.pose = q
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


def test_script_parse_errors(tmp_path):
    ok = parse_script({"record": True, "move": [
        {"handle": "rhand", "to": [0.3, -0.3, 1.3], "frames": 10}, {"frames": 5},
        {"action": "release", "handle": "lhand"}, {"action": "method", "method": "kinematic"}]})
    assert [e.kind for e in ok.events] == ["move", "wait", "action", "action"]
    assert ok.total_frames == 17
    for bad in ({"move": [{"handle": "tail", "to": [0, 0, 0]}]},
                {"move": [{"handle": "rhand", "to": [0, 0]}]},
                {"move": [{"handle": "rhand", "to": [0, 0, 1], "frames": 0}]},
                {"move": [{"action": "fly"}]},
                {"move": [{"action": "pin"}]},
                {"moves": []}):
        with pytest.raises(EditorError):
            parse_script(bad)
    f = tmp_path / "bad.toml"
    f.write_text("[[move]\n")
    with pytest.raises(EditorError, match="bad.toml"):
        load_script(f)
    with pytest.raises(EditorError, match="not found"):
        load_script(tmp_path / "missing.toml")


def test_script_player_moves_and_actions(editor, tmp_path):
    target = editor.handles["rhand"].position + [0.2, 0.0, 0.35]
    script = parse_script({"record": True, "move": [
        {"handle": "rhand", "to": target.tolist(), "frames": 20}, {"frames": 10},
        {"action": "save"}, {"action": "export"}]})
    player = ScriptPlayer(editor, script, tmp_path)
    frames = 0
    while not player.done:
        player.advance()
        editor.step()
        frames += 1
    assert frames == script.total_frames
    np.testing.assert_allclose(editor.character.site_position(editor.pose, "rhand"), target,
                               atol=5e-3)
    assert sorted(p.name for p in player.written) == ["motion_001.npz", "posture_001.npz"]
    assert editor.can_undo


def test_cli_help():
    from topoik_robot.cli import main as topoik

    with pytest.raises(SystemExit) as exc:
        topoik(["edit", "--help"])
    assert exc.value.code == 0


def test_cli_without_display(monkeypatch, capsys):
    from topoik_robot.cli import main as topoik

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("display detection is Linux-only")
    assert topoik(["edit", "--duration", "1"]) == 3
    assert "xvfb-run" in capsys.readouterr().err


def test_cli_bad_script(tmp_path, capsys):
    from topoik_robot.cli import main as topoik

    f = tmp_path / "s.toml"
    f.write_text('[[move]]\nhandle = "tail"\nto = [0, 0, 1]\n')
    assert topoik(["edit", "--script", str(f)]) == 1
    assert "tail" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run is not installed")
def test_viewer_runs_script_under_xvfb(db_file, tmp_path):
    script = tmp_path / "s.toml"
    script.write_text(
        'record = true\n'
        '[[move]]\nhandle = "rhand"\nby = [0.3, 0.0, 0.5]\nframes = 40\n'
        '[[move]]\nframes = 10\n'
        '[[move]]\nhandle = "lhand"\nby = [0.15, 0.1, 0.5]\nframes = 30\n'
        '[[move]]\naction = "save"\n')
    summary = tmp_path / "summary.json"
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-m",
         "topoik_robot.cli", "edit", "--db", str(db_file), "--script", str(script),
         "--duration", "6", "--out", str(tmp_path), "--summary", str(summary)],
        capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads(summary.read_text())
    assert s["exit_reason"] == "duration" and s["frames"] > 30
    motions = sorted(tmp_path.glob("motion_*.npz"))
    assert motions and (tmp_path / "posture_001.npz").exists()
    with np.load(motions[0], allow_pickle=False) as z:
        qpos = z["qpos"]
        assert qpos.ndim == 2 and qpos.shape[0] >= 30 and float(z["fps"]) > 0
    audit = ContactAudit("basic").check_many(qpos)
    assert audit.penetrating_frames == 0


def test_a_database_of_another_scene_is_refused(db):
    with pytest.raises(EditorError, match="built for scene 'basic', not 'chair'"):
        PostureEditor(db, "chair")


def test_toggle_keeps_the_paper_variant(editor, monkeypatch):
    from topoik_robot.editor import state as editor_module
    from topoik_robot.solver import SOLVERS

    methods = {**SOLVERS, "topology-paper": SOLVERS["topology"],
               "kinematic-paper": SOLVERS["kinematic"]}
    monkeypatch.setattr(editor_module, "SOLVERS", methods)
    editor.set_method("topology-paper")
    assert editor.toggle_method() == "kinematic-paper"
    assert editor.toggle_method() == "topology-paper"
