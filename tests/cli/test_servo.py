"""``topoik servo play|scan`` wiring (run through a stand-in top-level parser)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from topoik_robot import Character, MotionDatabase
from topoik_robot._resources import data_path
from topoik_robot.cli.servo import add_subcommands, load_motion
from topoik_robot.errors import TopoIKError

pytest.importorskip("dynamixel_sdk")


def run(argv, capsys):
    parser = argparse.ArgumentParser(prog="topoik")
    add_subcommands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    code = args.func(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def character():
    return Character()


@pytest.fixture
def motion(tmp_path):
    ch = character()
    q = np.repeat(ch.standing_pose()[None], 30, axis=0)
    q[:, ch.hinge_qpos[ch.joint_index("lfemur_rx")]] += np.linspace(0, -0.5, 30)
    path = tmp_path / "walkish.npz"
    np.savez(path, qpos=q, fps=np.float64(30.0))
    return path


@pytest.mark.parametrize("argv", [["servo", "--help"], ["servo", "play", "--help"],
                                  ["servo", "scan", "--help"]])
def test_help(argv, capsys):
    with pytest.raises(SystemExit) as info:
        run(argv, capsys)
    assert info.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_play_dry_run_on_the_emulator(motion, capsys):
    code, out, err = run(["servo", "play", str(motion), "--robot",
                          str(data_path("hardware", "op3.toml")), "--port", "mock"], capsys)
    assert code == 0, err
    assert "30 frames at 30 fps -> 20 servos" in out
    assert "dry run" in out and "settled" in out


def test_self_contact_is_resolved_or_refused_before_torque(tmp_path, capsys):
    db = MotionDatabase.default("basic")
    # basic records 29 (forearm into the torso) and 37 (forearms crossed) retarget into
    # self-contact on the servo model
    q = np.repeat(db.poses[[29, 37]], 3, axis=0)
    path = tmp_path / "hug.npz"
    np.savez(path, qpos=q)
    # by default the robot's self-contact is resolved on the servo model, then played
    code, out, err = run(["servo", "play", str(path), "--port", "mock"], capsys)
    assert code == 0, err
    assert "self-contact resolved in 6 of 6 frames" in out
    # without the resolution the guard refuses it before torque goes on
    code, out, err = run(["servo", "play", str(path), "--port", "mock", "--no-resolve"], capsys)
    assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "self-penetrates" in err and "forearm" in err
    assert "safe start" not in out  # refused while planning
    code, out, err = run(["servo", "play", str(path), "--port", "mock", "--allow-collisions"],
                         capsys)
    assert code == 0 and "warning" in err


def test_play_rejects_bad_inputs(tmp_path, motion, capsys):
    code, _, err = run(["servo", "play", "missing.toml", "--port", "mock"], capsys)
    assert code == 1 and "missing.toml" in err and "scenario" in err
    code, _, err = run(["servo", "play", "motion.bvh", "--port", "mock"], capsys)
    assert code == 1 and "MOTION.npz" in err and "SCENARIO.toml" in err
    np.savez(tmp_path / "nokey.npz", poses=np.zeros((2, 3)))
    code, _, err = run(["servo", "play", str(tmp_path / "nokey.npz"), "--port", "mock"], capsys)
    assert code == 1 and "no 'qpos'" in err
    narrow = np.zeros((2, 9))
    narrow[:, 3] = 1.0  # a unit root quaternion, but far fewer joints than the humanoid
    np.savez(tmp_path / "narrow.npz", qpos=narrow)
    code, _, err = run(["servo", "play", str(tmp_path / "narrow.npz"), "--port", "mock"], capsys)
    assert code == 1 and "nq" in err
    assert err.startswith("topoik: error: ")
    code, _, err = run(["servo", "play", str(motion), "--port", "/dev/no-such-tty"], capsys)
    assert code == 1 and "/dev/no-such-tty: no such port; use --port mock for a dry run" in err
    bad_map = tmp_path / "bad.toml"
    text = data_path("hardware", "op3.toml").read_text()
    bad_map.write_text(text.replace("id = 5\n", "id = 3\n"))
    code, _, err = run(["servo", "play", str(motion), "--robot", str(bad_map), "--port", "mock"],
                       capsys)
    assert code == 1 and "duplicate id 3" in err


def test_load_motion_fps(tmp_path):
    q = np.zeros((4, 7))
    q[:, 3] = 1.0
    np.savez(tmp_path / "a.npz", qpos=q)
    assert load_motion(tmp_path / "a.npz")[1] == 30.0
    assert load_motion(tmp_path / "a.npz", fps=120.0)[1] == 120.0
    with pytest.raises(TopoIKError, match="not found"):
        load_motion(tmp_path / "missing.npz")


def test_scan_the_emulator(capsys):
    code, out, _ = run(["servo", "scan", "--port", "mock", "--robot",
                        str(data_path("hardware", "op3.toml"))], capsys)
    assert code == 0
    assert "id  20: XM430-W350 (model 1020" in out and "20 servo(s) found" in out
    assert "all 20 servos of ROBOTIS OP3 present" in out


def test_scan_protocol1_by_id(capsys):
    code, out, _ = run(["servo", "scan", "--port", "mock", "--robot",
                        str(data_path("hardware", "ax12_arm_example.toml")), "--ids", "1-8",
                        "--latency-ms", "1"], capsys)
    assert code == 0
    assert out.count(": AX-12A (model 12) at 1000000 baud") == 5 and "5 servo(s) found" in out


def test_scan_bad_ids(capsys):
    code, _, err = run(["servo", "scan", "--port", "mock", "--ids", "x"], capsys)
    assert code == 1 and "bad --ids" in err


def test_play_a_scenario_synthesizes_then_streams(capsys):
    path = data_path("sim", "scenarios", "chair_setup1.toml")
    code, out, err = run(["servo", "play", str(path), "--port", "mock", "--allow-collisions"],
                         capsys)
    assert code == 0, err
    assert "240" in out + err  # every synthesized frame was streamed
