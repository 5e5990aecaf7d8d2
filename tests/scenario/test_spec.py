"""Scenario files: parsing, validation with key and line, and short end-to-end audits."""

from __future__ import annotations

import argparse
import csv
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from topoik_robot.cli import audit as audit_cli
from topoik_robot.errors import MotionError, ScenarioError, SolverError, UsageError
from topoik_robot.scenario import (
    audit_motion,
    list_scenarios,
    load_scenario,
    motion_label,
    parse_scenario,
    resolve_methods,
    run_and_write,
    run_scenario,
    table2,
)
from topoik_robot.solver import SOLVERS

SHIPPED = {"basic", "ladder", "chair_setup1", "chair_setup2"}

GOOD = """\
name = "t"
scene = "basic"
database = "basic"
frames = 200
hold = ["lfoot", "rfoot"]
start = { pose = "standing" }

[solver]
k = 40

[[drag]]
joint = "rhand"
keys = [
  [0.0, 0.0, 0.0, 0.0],
  [1.0, 0.1, 0.2, 0.3],
]
"""


def test_shipped_scenarios_parse_and_are_long_enough():
    paths = list_scenarios()
    assert {p.stem for p in paths} == SHIPPED
    for p in paths:
        sc = load_scenario(p)
        assert sc.frames >= 200, p
        assert sc.drags, p
        for d in sc.drags:
            assert d.keys.shape[1] == 4 and d.keys[0, 0] == 0.0 and d.keys[-1, 0] == 1.0
    ladder = load_scenario([p for p in paths if p.stem == "ladder"][0])
    assert len(ladder.hold) == 4 and len(ladder.drags) == 1  # one of five end effectors dragged


def test_good_scenario_and_paths():
    sc = parse_scenario(GOOD, "good.toml")
    assert sc.solver == {"k": 40}
    assert sc.joints == ["lfoot", "rfoot", "rhand"]
    path = sc.drags[0].path(np.array([0.0, 0.5, 1.0]), np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(path[0], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(path[-1], [1.1, 1.2, 1.3])
    np.testing.assert_allclose(path[1], [1.05, 1.1, 1.15])  # clamped spline, symmetric


def _error(text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.toml")
    return str(info.value)


@pytest.mark.parametrize("old,new,key,line", [
    ('frames = 200', 'frames = 200\nspeed = 3', "speed", 5),            # unknown key
    ('scene = "basic"', 'scene = "kitchen"', "scene", 2),               # unknown scene
    ('database = "basic"', 'database = "nope"', "database", 3),         # unknown database
    ('joint = "rhand"', 'joint = "rpaw"', "drag.joint", 12),            # unknown joint
    ('"lfoot", "rfoot"', '"lfoot", "tail"', "hold", 5),                 # unknown held joint
    ('frames = 200', 'frames = -5', "frames", 4),                       # bad number
    ('frames = 200', 'frames = 2.5', "frames", 4),                      # not an integer
    ('k = 40', 'k = nan', "solver.k", 9),                               # not finite
    ('k = 40', 'kk = 40', "solver.kk", 9),                              # unknown solver key
    ('[1.0, 0.1, 0.2, 0.3]', '[0.0, 0.1, 0.2, 0.3]', "drag.keys", 13),  # times not increasing
    ('[1.0, 0.1, 0.2, 0.3]', '[1.0, 0.1, 0.2]', "drag.keys", 13),       # short key
    ('pose = "standing"', 'record = -1', "start.record", 6),            # bad record
])
def test_malformed_scenarios_name_key_and_line(old, new, key, line):
    assert old in GOOD
    msg = _error(GOOD.replace(old, new, 1))
    assert f"bad.toml:{line}:" in msg, msg
    assert repr(key) in msg, msg


def test_invalid_toml_and_missing_key():
    assert "invalid TOML" in _error(GOOD + "\nfoo = [1,\n")
    assert "'scene'" in _error(GOOD.replace('scene = "basic"\n', ""))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="topoik")
    audit_cli.add_subcommands(parser.add_subparsers(dest="command"))
    return parser


@pytest.mark.parametrize("name", ["basic", "ladder", "chair_setup1", "chair_setup2"])
def test_short_audit_end_to_end(name, tmp_path, capsys):
    path = [p for p in list_scenarios() if p.stem == name][0]
    out = tmp_path / name
    args = _parser().parse_args(["audit", str(path), "--out", str(out), "--frames", "120",
                                 "--json"])
    assert args.func(args) == 0
    printed = json.loads(capsys.readouterr().out)
    report = json.loads((out / "report.json").read_text())
    assert printed["methods"].keys() == report["methods"].keys() == set(SOLVERS)
    assert report["frames"] == 120 and report["db_size"] > 0
    for m in SOLVERS:
        s = report["methods"][m]
        for key in ("frames", "penetrating_frames", "max_depth", "mean_depth", "worst_pairs",
                    "dragged_error_median", "dragged_error_p90", "frame_time_median_ms",
                    "frame_time_p90_ms", "db_size", "floor_frames"):
            assert key in s, key
        assert s["frames"] == 120
        motion = np.load(out / f"motion_{m}.npz", allow_pickle=False)
        assert motion["qpos"].shape == (120, 57) and float(motion["fps"]) > 0
        assert np.all(np.isfinite(motion["qpos"]))
    rows = list(csv.DictReader((out / "frames.csv").open()))
    assert len(rows) == 120 * len(SOLVERS) and {r["method"] for r in rows} == set(SOLVERS)
    assert (out / "penetration.png").stat().st_size > 1000
    assert list((out / "frames").glob("frame_*.png"))
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temp files
    # Acceptance, on any machine and at any frame count: with contact constraints neither
    # method penetrates deeper than 1 cm, and the dragged joint follows its target.
    for m in ("topology", "kinematic"):
        s = report["methods"][m]
        assert s["penetrating_frames"] == 0, (m, s["worst_pairs"])
        assert s["dragged_error_median"] <= 0.01
    PAPER_CH05[name] = report["methods"]["kinematic-paper"]["penetrating_frames"]


#: Penetrating frames of CH05 as published, per scenario (filled by the audits above).
PAPER_CH05: dict[str, int] = {}


def test_ch05_as_published_penetrates_in_the_showcases():
    """The scenarios are the paper's showcases: without contact constraints, CH05 passes a
    limb through the body in some of them (how many frames depends on the machine)."""
    if len(PAPER_CH05) < 4:
        pytest.skip("runs after the four end-to-end audits")
    assert sum(PAPER_CH05.values()) > 0, PAPER_CH05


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


def test_cli_rejects_missing_scenario(tmp_path):
    args = _parser().parse_args(["audit"])
    with pytest.raises(UsageError):
        args.func(args)
    args = _parser().parse_args(["audit", str(tmp_path / "none.toml")])
    with pytest.raises(ScenarioError):
        args.func(args)


def test_methods_come_from_solvers():
    from topoik_robot import scenario
    from topoik_robot.solver import SOLVERS

    assert scenario.METHODS == tuple(SOLVERS) == resolve_methods("all")
    assert resolve_methods("both") == ("topology", "kinematic")
    assert resolve_methods("kinematic,topology,kinematic") == ("kinematic", "topology")
    with pytest.raises(SolverError, match="moon"):
        resolve_methods("topology,moon")


def test_run_scenario_leaves_its_argument_alone():
    sc = parse_scenario(GOOD)
    run = run_scenario(sc, ["kinematic"], tolerance=0.02, frames=3)
    assert (run.scenario.tolerance, run.scenario.frames) == (0.02, 3)
    assert (sc.tolerance, sc.frames) == (0.01, 200)


def _editor_export(path, qpos, scene="basic"):
    """A motion as `topoik edit` exports it (E key): qpos, fps and the scene's name."""
    np.savez(path, qpos=qpos, fps=np.float64(60.0), scene=np.str_(scene))
    return path


def test_audit_of_an_editor_export_writes_the_report(tmp_path, character):
    pose = character.standing_pose()
    inside = pose.copy()
    inside[character.hinge_qpos[character.joint_index("rhumerus_rz")]] = 0.3  # upper arm swung into the trunk
    motion = _editor_export(tmp_path / "motion_001.npz", np.stack([pose, inside, pose]))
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


def test_audit_motion_names_its_problems(tmp_path, character):
    pose = character.standing_pose()
    bad = np.stack([pose, pose, pose])
    bad[2, 9] = np.nan
    with pytest.raises(MotionError, match=r"nan\.npz.*frame 2"):
        audit_motion(_editor_export(tmp_path / "nan.npz", bad))
    np.savez(tmp_path / "noscene.npz", qpos=pose[None])
    with pytest.raises(MotionError, match="--scene"):
        audit_motion(tmp_path / "noscene.npz")
    assert audit_motion(tmp_path / "noscene.npz", "chair").scenario.scene == "chair"
    np.savez(tmp_path / "short.npz", qpos=pose[None, :50])
    with pytest.raises(MotionError, match="50 values"):
        audit_motion(tmp_path / "short.npz", "basic")
    assert motion_label("motion_topology.npz") == "topology"
    assert motion_label("motion_001.npz") == motion_label("walk.npz") == "motion"


def test_failed_outputs_leave_nothing_behind(tmp_path, monkeypatch, character):
    from topoik_robot import render

    motion = _editor_export(tmp_path / "m.npz", character.standing_pose()[None])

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


def test_bad_solver_settings_are_typed_errors():
    from topoik_robot import MotionDatabase, TopoIKError
    from topoik_robot.solver import SOLVERS

    db = MotionDatabase.default("basic")
    for cls in SOLVERS.values():
        for bad in ({"k": 0}, {"latent_dim": 0}, {"iterations": 0}, {"w_t": -1.0}):
            with pytest.raises(SolverError, match=next(iter(bad))):
                cls(db, **bad)
    with pytest.raises(TopoIKError):
        run_scenario(parse_scenario(GOOD.replace("k = 40", "k = 1")), ["topology"], frames=2)
