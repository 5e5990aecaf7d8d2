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


def test_version(capsys):
    from topoik_robot import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"topoik {__version__}"


def test_quiet_prints_nothing_but_errors(capsys):
    assert main(["-q", "info"]) == 0
    assert main(["info", "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["-q", "audit", "moon.toml"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("topoik: error: ") and err.count("\n") == 1


def test_usage_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["audit", "--frames", "many"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("topoik: error: ") and err.count("\n") == 1 and "--frames" in err


@pytest.mark.parametrize("kind", ["file", "below_file", "proc"])
def test_bad_out_fails_before_the_work(kind, tmp_path, capsys, monkeypatch):
    from topoik_robot.scenario import report

    def no_work(*a, **k):
        raise AssertionError("the run started before --out was checked")

    monkeypatch.setattr(report, "run_scenario", no_work)
    existing = tmp_path / "taken"
    existing.write_text("mine")
    out = {"file": existing, "below_file": existing / "sub", "proc": "/proc/topoik-out"}[kind]
    assert main(["audit", "basic", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("topoik: error: --out") and err.count("\n") == 1
    assert existing.read_text() == "mine" and sorted(tmp_path.iterdir()) == [existing]
