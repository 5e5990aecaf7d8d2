"""scenario/report.py: Table 2, and run_and_write's outputs (complete, or nothing at all)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from topoik_robot.scenario import audit_motion, run_and_write, table2


def test_table2_lists_every_report():
    rep = {"scenario": "x", "db_size": 5, "frames": 3,
           "methods": {"topology": {"frame_time_median_ms": 1.0, "penetrating_frames": 0,
                                    "max_depth": 0.0, "dragged_error_median": 0.001},
                       "kinematic": {"frame_time_median_ms": 0.5, "penetrating_frames": 2,
                                     "max_depth": 0.02, "dragged_error_median": 0.0}}}
    text = table2([rep])
    assert "x" in text and "20.0" in text
    assert "ours" in text and "CH05+contacts" in text  # one row per method
    md = table2([rep], markdown=True)
    assert md.count("\n") == 3 and md.startswith("| experiment")


def test_audit_of_an_editor_export_writes_the_report(tmp_path, character, editor_export):
    pose = character.standing_pose()
    inside = pose.copy()
    inside[character.hinge_qpos[character.joint_index("rhumerus_rz")]] = 0.3  # upper arm swung into the trunk
    motion = editor_export(tmp_path / "motion_001.npz", np.stack([pose, inside, pose]))
    out = tmp_path / "out"
    report = run_and_write(motion, out, pictures=True)
    assert report["kind"] == "motion" and report["scene"] == "basic"
    assert report["frames"] == 3 and report["fps"] == 60.0
    assert set(report["methods"]) == {"motion"}
    assert {"report.json", "frames.csv", "penetration.png"} <= {p.name for p in out.iterdir()}
    assert list((out / "frames").glob("frame_*.png"))
    assert not list(out.glob("motion_*.npz"))  # the motion is the input: not written again
    rows = list(csv.DictReader((out / "frames.csv").open()))
    assert [r["frame"] for r in rows] == ["0", "1", "2"]
    depths = audit_motion(motion).runs["motion"].audit.max_depth_per_frame
    assert [int(r["penetrating"]) for r in rows] == [int(d > 0) for d in depths]


def test_failed_outputs_leave_nothing_behind(tmp_path, monkeypatch, character, editor_export):
    from topoik_robot import render

    motion = editor_export(tmp_path / "m.npz", character.standing_pose()[None])

    def broken(*a, **k):
        raise render.RenderError("no GL here")

    monkeypatch.setattr(render, "plot_penetration", broken)
    out = tmp_path / "out"
    with pytest.raises(render.RenderError):
        run_and_write(motion, out)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]
    out.mkdir()
    (out / "report.json").write_text("old")
    with pytest.raises(render.RenderError):
        run_and_write(motion, out)
    assert [p.name for p in out.iterdir()] == ["report.json"]
    assert (out / "report.json").read_text() == "old"
