"""Shared fixtures. Rendering runs offscreen (EGL) on machines without a display."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from topoik_robot._resources import cmu_dir as _cmu_dir

REPO = Path(__file__).resolve().parents[1]
CMU = _cmu_dir()


def op3_map_data() -> dict:
    """The shipped OP3 servo map (hardware/op3.toml) as parsed TOML, to mutate in a test."""
    import tomllib

    from topoik_robot._resources import data_path

    return tomllib.loads(data_path("hardware", "op3.toml").read_text())


def op3_map_from(data: dict):
    """A ServoMap from (mutated) OP3 map data, named "test.toml" in errors."""
    from topoik_robot._resources import data_path
    from topoik_robot.servo import ServoMap

    return ServoMap.from_dict(data, where="test.toml", base_dir=data_path("hardware"))


def with_degrees(character, pose, **degrees) -> np.ndarray:
    """A copy of ``pose`` with the named hinges set (degrees)."""
    q = np.array(pose, dtype=float)
    for name, deg in degrees.items():
        q[character.hinge_qpos[character.joint_index(name)]] = np.deg2rad(deg)
    return q


def angle_between_deg(a, b) -> float:
    """Angle (degrees) between two vectors."""
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


@pytest.fixture(scope="session")
def character():
    from topoik_robot import Character

    return Character()


def random_poses(character, n: int = 40, seed: int = 0) -> np.ndarray:
    """Distinct random in-range poses (standing root)."""
    rng = np.random.default_rng(seed)
    q = np.tile(character.standing_pose(), (n, 1))
    lo, hi = character.ranges[:, 0], character.ranges[:, 1]
    q[:, character.hinge_qpos] = rng.uniform(0.6 * lo, 0.6 * hi, size=(n, lo.size))
    q[:, 0:2] = rng.uniform(-2, 2, size=(n, 2))
    yaw = rng.uniform(-np.pi, np.pi, n)
    q[:, 3:7] = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    return q


@pytest.fixture(scope="module")
def small_db(character):
    """A 40-record database of random poses from two sources, unfiltered."""
    from topoik_robot import MotionDatabase

    return MotionDatabase.from_poses(random_poses(character), character, sources=["a", "b"],
                                     record_source=[0] * 20 + [1] * 20, filter_threshold=None)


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
