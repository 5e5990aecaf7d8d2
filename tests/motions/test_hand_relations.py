"""Hand relations of retargeted clips: hands near the body keep the source's relation."""

from __future__ import annotations

import numpy as np

from topoik_robot.motions import asf_forward_kinematics, retarget_amc
from topoik_robot.motions.conventions import U, bone_layout
from topoik_robot.motions.hand_relations import body_distance, hand_relation_targets
from topoik_robot.motions.retarget import asf_leg


def test_hand_relations_follow_source(character, cmu_amc) -> None:
    """131_04 (left hand on the hip, a subject with narrower hips and shorter upper arms):
    the IK step brings each near-body hand joint to the source's position relative to the
    hips/thighs/trunk, and changes nothing for hands far from the body."""
    sk, mo = cmu_amc("131", "131_04")
    lay = bone_layout(character)
    names = character.body_names
    ratio = lay.leg / asf_leg(sk)
    errs = {}
    poses = {}
    for on in (False, True):
        r = retarget_amc(sk, mo, character, subsample=4, floor=False, hand_relations=on)
        assert character.within_ranges(r.poses)
        pts = character.points_batch(r.poses)
        _, start, _ = asf_forward_kinematics(sk, mo, r.frames)
        src = {n: (start[n] * sk.length_unit * ratio) @ U.T for n in names}
        hum = {n: pts[:, character.point_index(f"body:{n}")] for n in names}
        target, w = hand_relation_targets(src, hum, "l")
        near = w > 0.99
        errs[on] = np.linalg.norm(target - hum["lhand"], axis=1)[near]
        if on:
            far = w == 0
            assert far.sum() > 10
            arm = [character.hinge_qpos[character.joint_index(j)] for j in character.joint_names
                   if j.startswith(("lhumerus", "lradius"))]
            np.testing.assert_allclose(r.poses[np.ix_(far, arm)], poses[False][np.ix_(far, arm)],
                                       atol=1e-12)
        poses[on] = r.poses
    print(f"\n131_04 left hand vs source relation: median {np.median(errs[False]) * 100:.1f} cm"
          f" -> {np.median(errs[True]) * 100:.1f} cm ({errs[True].size} near-body frames)")
    assert errs[True].size > 50
    assert np.median(errs[False]) > 0.04
    assert np.median(errs[True]) < 0.01
    assert np.percentile(errs[True], 90) < 0.5 * np.percentile(errs[False], 90)


def test_hand_relations_never_pull_a_hand_into_the_body(character, cmu_amc) -> None:
    """CMU 143's skeleton puts its wrist joints at the hip-joint centres at rest (frame 0):
    copying that relation would sink the hands 5-8 cm into the thighs. The relation step
    only moves hands away from the hips/thighs/trunk, so those frames keep the copied
    angles and each hand ends no nearer the body's segments than the angle copy put it."""
    sk, mo = cmu_amc("143", "143_35")
    names = character.body_names

    def nearest(poses: np.ndarray, side: str) -> np.ndarray:
        pts = character.points_batch(poses)
        p = {n: pts[:, character.point_index(f"body:{n}")] for n in names}
        return body_distance(p[f"{side}hand"], p)

    frames = list(range(0, 120, 10))
    copied = retarget_amc(sk, mo, character, frames=frames, floor=False, hand_relations=False)
    kept = retarget_amc(sk, mo, character, frames=frames, floor=False)
    for side in "lr":
        assert np.all(nearest(kept.poses, side) >= nearest(copied.poses, side) - 1e-9)
    np.testing.assert_allclose(kept.poses[0], copied.poses[0], atol=1e-12)
