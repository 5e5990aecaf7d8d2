"""Shared fixtures. Rendering runs offscreen (EGL) on machines without a display."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from topoik_robot._resources import cmu_dir as _cmu_dir

REPO = Path(__file__).resolve().parents[1]
CMU = _cmu_dir()


@pytest.fixture(scope="session")
def character():
    from topoik_robot import Character

    return Character()


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    return CMU
