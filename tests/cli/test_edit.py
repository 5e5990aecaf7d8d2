"""``topoik edit``: its help, the refusal without a display, and a bad script's one-line error."""

from __future__ import annotations

import sys

import pytest

from topoik_robot.cli import main as topoik


def test_edit_help():
    with pytest.raises(SystemExit) as exc:
        topoik(["edit", "--help"])
    assert exc.value.code == 0


def test_edit_without_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("display detection is Linux-only")
    assert topoik(["edit", "--duration", "1"]) == 3
    assert "xvfb-run" in capsys.readouterr().err


def test_edit_bad_script(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('[[move]]\nhandle = "tail"\nto = [0, 0, 1]\n')
    assert topoik(["edit", "--script", str(f)]) == 1
    assert "tail" in capsys.readouterr().err


def test_edit_viewer_failure_is_exit_3(monkeypatch, capsys):
    """A window that cannot open (GLFW/GL errors come as plain exceptions) is a one-line
    error and exit status 3, whatever the exception's type or text."""
    import mujoco.viewer

    def no_window(*args, **kwargs):
        raise OSError("something below the viewer failed")

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", no_window)
    assert topoik(["edit", "--duration", "1"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "the viewer could not start: something below the viewer failed" in err
