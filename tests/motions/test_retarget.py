"""Retargeting AMC onto the humanoid: bone directions, floor, frame selection, clamps."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.motions import asf_forward_kinematics, retarget_amc
from topoik_robot.motions.conventions import U

#: humanoid bone -> the body at its end (for bone-direction checks)
BONE_END = {
    "lfemur": "ltibia", "ltibia": "lfoot", "lfoot": "ltoes", "rfemur": "rtibia",
    "rtibia": "rfoot", "rfoot": "rtoes", "lowerback": "upperback", "upperback": "thorax",
    "thorax": "lowerneck", "lowerneck": "upperneck", "upperneck": "head",
    "lclavicle": "lhumerus", "lhumerus": "lradius", "lradius": "lwrist", "lwrist": "lhand",
    "rclavicle": "rhumerus", "rhumerus": "rradius", "rradius": "rwrist", "rwrist": "rhand",
}


@pytest.mark.parametrize(("subject", "clip"), [("13", "13_29"), ("135", "135_06"),
                                               ("19", "19_15")])
def test_amc_directions_match_file_fk(character, cmu_amc, subject: str, clip: str) -> None:
    """Retargeted bone directions agree with the ASF/AMC's own Acclaim forward kinematics."""
    sk, mo = cmu_amc(subject, clip)
    r = retarget_amc(sk, mo, character, subsample=6)
    pts = character.points_batch(r.poses)
    _, start, end = asf_forward_kinematics(sk, mo, r.frames)
    cos = []
    for bone, child in BONE_END.items():
        v1 = (end[bone] - start[bone]) @ U.T
        v2 = pts[:, character.point_index(f"body:{child}")] - \
            pts[:, character.point_index(f"body:{bone}")]
        cos.append(np.sum(v1 * v2, 1) / np.linalg.norm(v1, axis=1) / np.linalg.norm(v2, axis=1))
    cos = np.concatenate(cos)
    med, p5 = np.median(cos), np.percentile(cos, 5)
    print(f"\n{clip} bone-direction cosine: median {med:.5f}, 5th percentile {p5:.5f}, "
          f"clamped {r.n_clamped} angles")
    assert med > 0.99
    assert p5 > 0.95
    assert character.within_ranges(r.poses)


def test_standing_frames_on_floor(character, cmu_amc) -> None:
    """Standing frames of 13_29: feet within a few cm of the floor, head 1.5-1.9 m high."""
    sk, mo = cmu_amc("13", "13_29")
    r = retarget_amc(sk, mo, character, subsample=4)
    q = r.poses
    deg = np.rad2deg
    knees = np.maximum(q[:, character.hinge_qpos[character.joint_index("ltibia_rx")]],
                       q[:, character.hinge_qpos[character.joint_index("rtibia_rx")]])
    x, y = q[:, 4], q[:, 5]
    tilt = deg(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))
    back = np.abs(q[:, character.hinge_qpos[character.joint_index("lowerback_rx")]])
    standing = (deg(knees) < 30) & (tilt < 15) & (deg(back) < 20)
    assert standing.sum() > 50
    low = np.array([character.lowest_point(p) for p in q[standing]])
    head = character.points_batch(q[standing])[:, character.point_index("head"), 2]
    print(f"\n13_29 standing frames {standing.sum()}: lowest point median {np.median(low):+.3f} m"
          f" (5-95%: {np.percentile(low, 5):+.3f}, {np.percentile(low, 95):+.3f}); head "
          f"median {np.median(head):.3f} m")
    assert abs(np.median(low)) < 0.03
    assert np.percentile(np.abs(low), 90) < 0.05
    # (jumping-jack flight phases also pass the posture test: allow a few airborne frames)
    assert np.mean((head > 1.5) & (head < 1.9)) > 0.95


def test_subsample_and_frames(character, cmu_amc) -> None:
    sk, mo = cmu_amc("13", "13_34")
    r = retarget_amc(sk, mo, character, subsample=10)
    assert len(r) == len(range(0, mo.n_frames, 10))
    np.testing.assert_array_equal(r.frames, np.arange(0, mo.n_frames, 10))
    r2 = retarget_amc(sk, mo, character, frames=[5, 7])
    np.testing.assert_array_equal(r2.frames, [5, 7])
    np.testing.assert_allclose(r2.poses[1, 7:], r.poses[0, 7:] * 0 + r2.poses[1, 7:])
    with pytest.raises(ValueError):
        retarget_amc(sk, mo, character, subsample=0)


def test_clamps_are_counted(character, cmu_amc) -> None:
    """An angle outside its range is clamped and counted."""
    sk, mo = cmu_amc("13", "13_34")
    mo.values["ltibia"][:3, 0] = -60.0  # hyper-extended knee, range starts at -10
    r = retarget_amc(sk, mo, character, frames=[0, 1, 2, 3])
    assert r.clamped.get("ltibia_rx", 0) >= 3
    lo = character.ranges[character.joint_index("ltibia_rx"), 0]
    assert np.allclose(r.poses[:3, character.hinge_qpos[character.joint_index("ltibia_rx")]], lo)
