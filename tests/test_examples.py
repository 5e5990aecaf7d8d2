"""Every script in examples/ runs headless and says what it found."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, *args: str, cwd: Path) -> str:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_drag_hand_stops_at_the_thigh_with_contacts(tmp_path):
    out = _run("drag_hand.py", cwd=tmp_path).splitlines()
    with_contacts, paper = out
    assert "deepest penetration   0.0 mm" in with_contacts and "given up: True" in with_contacts
    assert "given up: False" in paper and "deepest penetration   0.0 mm" not in paper


def test_track_cmu_clip(tmp_path, cmu_dir):
    out = _run("track_cmu_clip.py", str(cmu_dir), cwd=tmp_path)
    assert "penetrating frames 0" in out


def test_audit_motion_finds_the_penetrations(tmp_path):
    out = _run("audit_motion.py", "--out", str(tmp_path / "audit"), cwd=tmp_path)
    frames = int(out.split(":")[1].split("/")[0])
    assert frames > 0
    assert (tmp_path / "audit" / "report.json").is_file()
    assert (tmp_path / "audit" / "penetration.png").is_file()


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_every_example_has_a_docstring_with_its_command(script):
    text = (EXAMPLES / script).read_text()
    assert text.startswith('"""') and f"python examples/{script}" in text


def test_servo_dry_run_exports_every_servo(tmp_path):
    out = _run("servo_dry_run.py", "--out", str(tmp_path / "ticks.csv"), cwd=tmp_path)
    assert "20 servo columns" in out
    rows = (tmp_path / "ticks.csv").read_text().splitlines()
    assert rows[0].startswith("time_s,") and len(rows) > 100
    ticks = [int(v) for v in rows[-1].split(",")[1:]]
    assert all(0 <= t <= 4095 for t in ticks)
