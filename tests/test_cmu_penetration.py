"""Real CMU clips retargeted onto the humanoid are (almost) free of self-penetration.

Every 4th frame of every clip in ``asfamc/`` (about 8300 frames) is audited in scene
"basic"; a frame fails when two character parts overlap deeper than 1 cm (floor contacts
do not count). The measured rate and the worst pairs are printed (run with ``-s``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from topoik_robot.audit import ContactAudit, MotionAudit
from topoik_robot.motions import retarget_file

CMU = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "cmu"


@pytest.fixture(scope="module")
def audit_all(character) -> tuple[MotionAudit, int]:
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    poses = [retarget_file(p, character, subsample=4).poses
             for p in sorted((CMU / "asfamc").glob("*/*.amc"))]
    q = np.concatenate(poses)
    return ContactAudit("basic").check_many(q, tolerance=0.01), len(poses)


def _free_rate(audit_all) -> float:
    ma, n_clips = audit_all
    for f in ma.frames:  # self contacts only
        f.penetrations = f.of_kind("self")
    free = 1.0 - ma.penetration_rate
    print(f"\nCMU asfamc ({n_clips} clips, {len(ma.frames)} frames, every 4th): "
          f"{free:.2%} free of self-penetration deeper than 1 cm")
    for pair, count, depth in ma.worst_pairs(8):
        print(f"  {pair:26s} {count:5d} frames  max {depth * 100:.1f} cm")
    assert len(ma.frames) > 5000
    return free


def test_cmu_self_penetration_rate_does_not_regress(audit_all) -> None:
    # Measured 93.7 % (Dec 2026); the geometry and retargeting must not fall behind it.
    assert _free_rate(audit_all) >= 0.935


@pytest.mark.xfail(strict=True, reason="target 98 %, measured 93.7 %: the remaining overlaps "
                   "(feet crossing, hands on hips/thighs, upper arm on chest) are in the "
                   "source data at these body proportions; see README")
def test_cmu_self_penetration_rate_meets_target(audit_all) -> None:
    assert _free_rate(audit_all) >= 0.98


def test_rest_and_standing_pose_clean(character) -> None:
    audit = ContactAudit("basic")
    for pose in (character.default_pose(), character.standing_pose()):
        report = audit.check(pose, tolerance=0.001)
        assert report.ok, report.to_dict()
