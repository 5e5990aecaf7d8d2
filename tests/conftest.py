"""Shared fixtures. Rendering runs offscreen (EGL) on machines without a display."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from topoik_robot._resources import cmu_dir as _cmu_dir  # noqa: E402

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


@pytest.fixture(scope="session")
def cmu_amc(cmu_dir: Path):
    """Loader of real CMU clips: ``cmu_amc("13", "13_29")`` -> (ASF skeleton, AMC motion)
    of subject 13's clip 13_29 (skips when the CMU data is absent)."""
    from topoik_robot.motions import read_amc, read_asf

    def load(subject: str, clip: str):
        sk = read_asf(cmu_dir / "asfamc" / subject / f"{subject}.asf")
        return sk, read_amc(cmu_dir / "asfamc" / subject / f"{clip}.amc", sk)

    return load
