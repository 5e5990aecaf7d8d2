"""Shared scenario fixtures: a valid scenario text (good.toml) and a motion as the editor exports it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="session")
def good_toml() -> str:
    """A valid scenario; the tests edit single lines of it (line numbers matter)."""
    return (Path(__file__).parent / "good.toml").read_text()


@pytest.fixture
def editor_export():
    """Writes a motion as `topoik edit` exports it: ``editor_export(path, qpos, scene)``."""
    return _editor_export


def _editor_export(path, qpos, scene="basic"):
    """A motion as `topoik edit` exports it (E key): qpos, fps and the scene's name."""
    np.savez(path, qpos=qpos, fps=np.float64(60.0), scene=np.str_(scene))
    return path
