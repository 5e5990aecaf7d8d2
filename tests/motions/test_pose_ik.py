"""The small authoring/retargeting IK: point targets, and the batched hand reach."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.motions.pose_ik import ARM, Clearance, PoseIK, chain


def _hinges(character, names):
    return [int(character.hinge_qpos[character.joint_index(n)]) for n in names]


def test_solve_reaches_a_reachable_target(character) -> None:
    """A target made by another arm posture is reached by moving only that arm."""
    ik = PoseIK(character)
    start = character.standing_pose()
    other = start.copy()
    arm = _hinges(character, chain("r", ARM))
    other[arm] = character.clip_to_ranges(other + 0.3)[arm]
    target = character.points(other)[character.point_index("rhand")]
    q, err = ik.solve(start, {"rhand": target}, chain("r", ARM), iterations=100)
    assert err < 2e-3
    np.testing.assert_allclose(character.points(q)[character.point_index("rhand")], target,
                               atol=2e-3)
    untouched = np.setdiff1d(np.arange(character.nq), arm)
    np.testing.assert_array_equal(q[untouched], start[untouched])
    assert character.within_ranges(q)


def test_clearance_pushes_a_hand_out_of_the_thigh(character) -> None:
    """A hand driven into the thigh comes out (deepest contact shrinks) when the
    clearance rows are on."""
    ik = PoseIK(character)
    start = character.standing_pose()
    clear = Clearance("basic", gap=0.004)
    thigh = character.points(start)[character.point_index("body:rfemur")]
    inside, _ = ik.solve(start, {"rhand": thigh + [0.05, -0.02, -0.15]}, chain("r", ARM))
    dofs = ik.dofs(chain("r", ARM))
    deep = clear.rows(inside, dofs)[2]
    assert deep > 0.005  # the target put the hand into the leg
    out, _ = ik.solve(inside, {}, chain("r", ARM), clearance=clear, clearance_weight=5.0)
    assert clear.rows(out, dofs)[2] < 0.5 * deep


@pytest.mark.parametrize("side", ["l", "r"])
def test_reach_hand_moves_only_the_upper_arm_and_elbow(character, side: str) -> None:
    """Goals made by nearby humerus/radius angles (up to 0.35 rad away) are reached
    (batched, all frames at once);
    the clavicle, wrist, hand and every other hinge keep their angles; ranges hold."""
    ik = PoseIK(character)
    rng = np.random.default_rng(4)
    n = 12
    base = np.tile(character.standing_pose(), (n, 1))
    moved = [f"{side}humerus_rz", f"{side}humerus_ry", f"{side}humerus_rx", f"{side}radius_rx"]
    cols = _hinges(character, moved)
    lo, hi = character.ranges[[character.joint_index(j) for j in moved]].T
    goal_poses = base.copy()
    goal_poses[:, cols] = np.clip(base[:, cols] + rng.uniform(-0.35, 0.35, (n, 4)), lo, hi)
    hand = character.point_index(f"body:{side}hand")
    goal = character.points_batch(goal_poses)[:, hand]
    q = ik.reach_hand(base, side, goal, iterations=40)
    err = np.linalg.norm(character.points_batch(q)[:, hand] - goal, axis=1)
    assert err.max() < 1e-4
    others = np.setdiff1d(np.arange(character.nq), cols)
    np.testing.assert_array_equal(q[:, others], base[:, others])
    assert character.within_ranges(q)
    before = np.linalg.norm(character.points_batch(base)[:, hand] - goal, axis=1)
    assert np.all(err <= before)
