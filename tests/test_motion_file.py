"""Motion files: read back what was written, and every defect is one MotionError naming it."""

import numpy as np
import pytest

from topoik_robot._atomic import save_npz
from topoik_robot.errors import MotionError
from topoik_robot.motion_file import DEFAULT_FPS, is_motion_path, read_motion


def _poses(character, t=3):
    return np.tile(character.standing_pose(), (t, 1))


def test_round_trip_with_fps_and_scene(character, tmp_path):
    q = _poses(character)
    path = save_npz(tmp_path / "m.npz", qpos=q, fps=np.array(60.0), scene=np.str_("chair"))
    m = read_motion(path, character.nq)
    np.testing.assert_array_equal(m.qpos, q)
    assert (m.fps, m.scene, m.path) == (60.0, "chair", path)
    plain = read_motion(save_npz(tmp_path / "p.npz", qpos=q))
    assert (plain.fps, plain.scene) == (DEFAULT_FPS, None)


def _nan_in_frame_1(q):
    q[1, 2] = np.nan
    return {"qpos": q}


def _zero_quaternion_in_frame_2(q):
    q[2, 3:7] = 0.0
    return {"qpos": q}


@pytest.mark.parametrize("arrays, needle", [
    (lambda q: {"poses": q}, "no 'qpos' array (keys: poses)"),
    (lambda q: {"qpos": q[0]}, "numeric (T, nq) array"),
    (_nan_in_frame_1, "non-finite value at qpos[2] of frame 1"),
    (_zero_quaternion_in_frame_2, "zero root quaternion qpos[3:7] of frame 2"),
    (lambda q: {"qpos": q, "fps": np.array(-1.0)}, "'fps' must be one positive number"),
    (lambda q: {"qpos": q, "scene": np.array(3)}, "'scene' must be a string"),
])
def test_defects_name_the_file_and_frame(character, tmp_path, arrays, needle):
    path = save_npz(tmp_path / "bad.npz", **arrays(_poses(character)))
    with pytest.raises(MotionError) as info:
        read_motion(path, character.nq)
    assert str(info.value).startswith(str(path)) and needle in str(info.value)


def test_wrong_pose_length_missing_and_damaged_files(character, tmp_path):
    path = save_npz(tmp_path / "short.npz", qpos=_poses(character)[:, :10])
    with pytest.raises(MotionError, match="poses have 10 values, the humanoid needs 57"):
        read_motion(path, character.nq)
    with pytest.raises(MotionError, match="no such motion file"):
        read_motion(tmp_path / "none.npz")
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(MotionError, match="damaged"):
        read_motion(damaged)


def test_is_motion_path():
    assert is_motion_path("a/B.NPZ") and not is_motion_path("basic.toml")
