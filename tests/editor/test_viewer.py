"""editor/viewer.py: the window runs a script under Xvfb and exports a contact-free motion."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

from topoik_robot.audit import ContactAudit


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
