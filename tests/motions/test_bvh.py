"""BVH parsing and retargeting: synthetic files, malformed files, the real cgspeed clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CMU

from topoik_robot.errors import MotionFileError
from topoik_robot.motions import read_bvh, retarget_bvh
from topoik_robot.motions.conventions import BVH_TO_ASF, U

BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftUpLeg
  {
    OFFSET 1 -1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -7 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0083333
0 17 0 0 0 0 0 0 0
1 17 0 0 0 90 10 0 0
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "clip.bvh"
    p.write_text(text)
    return p


def test_parse_and_fk(tmp_path: Path) -> None:
    mo = read_bvh(_write(tmp_path, BVH))
    assert mo.joint_names == ["Hips", "LeftUpLeg"]
    assert mo.channels.shape == (2, 9)
    assert mo.frame_time == pytest.approx(0.0083333)
    world, pos = mo.forward_kinematics()
    # frame 1: hips at (1, 17, 0), Xrotation 90 -> the hip offset (1, -1, 0) becomes (1, 0, -1)
    np.testing.assert_allclose(pos[1, 1], [2, 17, -1], atol=1e-12)
    # LeftUpLeg Zrotation 10 deg: local rotation is Rz(10)
    c, s = np.cos(np.deg2rad(10)), np.sin(np.deg2rad(10))
    np.testing.assert_allclose(mo.local_rotations()[1, 1], [[c, -s, 0], [s, c, 0], [0, 0, 1]],
                               atol=1e-12)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (BVH.replace("CHANNELS 3 Zrotation Yrotation Xrotation",
                     "CHANNELS 3 Zrotation Yrotation"), 9, "says 3 but lists 2"),
        (BVH.replace("1 17 0 0 0 90 10 0 0\n", ""), 19, "truncated"),
        (BVH.replace("1 17 0 0 0 90 10 0 0", "1 17 0 0 0 90 10 0"), 20, "has 8 values"),
        (BVH.replace("1 17 0 0 0 90 10 0 0", "1 17 0 0 0 9x0 10 0 0"), 20, "bad number"),
        (BVH.replace("Zrotation Yrotation Xrotation\n    End",
                     "Zrotation Yrotation Qrotation\n    End"), 9, "unknown channel"),
        (BVH.replace("    }\n  }\n}", "    }\n  }\n"), 16, "unexpected 'MOTION'"),
        (BVH.replace("OFFSET 1 -1 0", "OFFSET 1 -1"), 8, "expected 3 numbers"),
    ],
)
def test_malformed_bvh(tmp_path: Path, text: str, line: int, words: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(MotionFileError) as info:
        read_bvh(path)
    assert info.value.path == path
    assert words in str(info.value)
    assert info.value.line == line


def test_unknown_joint_is_refused(tmp_path: Path, character) -> None:
    path = _write(tmp_path, BVH.replace("LeftUpLeg", "CC_Base_L_Thigh"))
    with pytest.raises(MotionFileError, match="unknown joint 'CC_Base_L_Thigh'"):
        retarget_bvh(path, character)


def test_wrong_rotation_channel_count(tmp_path: Path, character) -> None:
    text = BVH.replace("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 2 Zrotation Xrotation")
    text = text.replace("0 17 0 0 0 0 0 0 0", "0 17 0 0 0 0 0 0").replace(
        "1 17 0 0 0 90 10 0 0", "1 17 0 0 0 90 10 0")
    with pytest.raises(MotionFileError, match="2 rotation channels"):
        retarget_bvh(_write(tmp_path, text), character)


def _cmu_bvh() -> Path:
    path = CMU / "bvh" / "01_01.bvh"
    if not path.is_file():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    return path


def test_real_bvh_parses() -> None:
    mo = read_bvh(_cmu_bvh())
    assert mo.channels.shape == (2752, 96)  # 2751 captured frames + the T-pose
    assert all(j.name in BVH_TO_ASF for j in mo.joints)
    # frame 0 is the converter's synthetic T-pose: only the root and the thigh/arm
    # straightening channels are non-zero
    assert np.count_nonzero(mo.channels[0, 6:]) <= 6


def test_real_bvh_directions_match_file_fk(character) -> None:
    """Retargeted bone directions agree with the BVH's own forward kinematics."""
    mo = read_bvh(_cmu_bvh())
    r = retarget_bvh(mo, character, subsample=8)
    assert r.frames[0] == 1  # T-pose skipped
    pts = character.points_batch(r.poses)
    _, pos = mo.forward_kinematics(r.frames)
    cos = []
    for k, j in enumerate(mo.joints):
        if j.parent < 0:
            continue
        bone, child = BVH_TO_ASF[mo.joints[j.parent].name], BVH_TO_ASF[j.name]
        if bone == "root" or "hipjoint" in bone or child in ("lfingers", "rfingers", "lthumb",
                                                              "rthumb"):
            continue
        if np.linalg.norm(j.offset) < 1e-6:
            continue
        v1 = (pos[:, k] - pos[:, j.parent]) @ U.T
        v2 = pts[:, character.point_index(f"body:{child}")] - \
            pts[:, character.point_index(f"body:{bone}")]
        cos.append(np.sum(v1 * v2, 1) / np.linalg.norm(v1, axis=1) / np.linalg.norm(v2, axis=1))
    cos = np.concatenate(cos)
    med, p5 = np.median(cos), np.percentile(cos, 5)
    print(f"\nBVH 01_01 bone-direction cosine: median {med:.5f}, 5th percentile {p5:.5f}")
    assert med > 0.99
    assert p5 > 0.95
    # root converted to metres in the Z-up frame: hips about 1 m above the floor
    assert 0.7 < np.median(r.poses[:, 2]) < 1.2
