"""The `topoik` command: every sub-command documents itself; info and demo do their job."""

import argparse
import json

import pytest

from topoik_robot.cli import build_parser, main


def _commands(parser: argparse.ArgumentParser, prefix=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield prefix + (name,)
                yield from _commands(sub, prefix + (name,))


def test_every_subcommand_has_help(capsys):
    commands = list(_commands(build_parser()))
    for expected in [("info",), ("demo",), ("audit",), ("db", "build"), ("db", "info"),
                     ("edit",), ("servo", "play"), ("servo", "scan")]:
        assert expected in commands
    for cmd in commands:
        with pytest.raises(SystemExit) as exc:
            main([*cmd, "--help"])
        assert exc.value.code == 0
        out = capsys.readouterr().out
        assert out.startswith("usage: topoik " + " ".join(cmd)), cmd


def test_info_prints_joints_sites_and_curves(capsys, character):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    for name in ("lfemur_rx", "rhumerus_rz", "lhand", "rfoot", "torso", "larm", "lleg"):
        assert name in out
    assert f"{character.nq} / {character.nv}" in out


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "usage: topoik" in capsys.readouterr().out


def test_errors_are_reported_not_raised(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "moon"\n')
    assert main(["audit", str(bad)]) != 0
    err = capsys.readouterr().err
    assert "moon" in err and "Traceback" not in err


def test_demo_writes_the_table_and_reports(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--frames", "30", "--json", "--no-pictures"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = {r["scenario"] for r in report["scenarios"]}
    assert names == {"basic", "ladder", "chair_setup1", "chair_setup2"}
    assert (out / "table2.md").read_text().count("|") > 20
    for name in names:
        assert (out / name / "report.json").is_file()
        assert (out / name / "motion_topology.npz").is_file()
