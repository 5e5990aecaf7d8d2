"""Drag the right hand of a standing humanoid with both feet held, contact-safe.

    python examples/drag_hand.py

The hand is dragged in a straight line to the middle of the right thigh. With contact
constraints (the default) the posture stays penetration-free and the step reports that a
target was given up for a contact; the paper's method alone (``contacts=False``) meets the
target and pushes the hand into the thigh. Every posture is checked by the independent MuJoCo audit.
"""

import numpy as np

from topoik_robot import Character, ContactAudit, MotionDatabase, TopologyIK


def drag(ik: TopologyIK, char: Character, pose: np.ndarray, frames: int = 40):
    """Yield (pose, step result) for each frame of the drag."""
    pts = char.points(pose)
    hand = pts[char.point_index("rhand")]
    thigh = 0.5 * (pts[char.point_index("body:rfemur")] + pts[char.point_index("body:rtibia")])
    feet = {f: char.site_position(pose, f) for f in ("lfoot", "rfoot")}
    for s in np.linspace(0.0, 1.0, frames):
        pose = ik.step(pose, {**feet, "rhand": hand + s * (thigh - hand)})  # metres
        yield pose, ik.last_result


def main() -> None:
    char = Character()
    db = MotionDatabase.default("basic")
    audit = ContactAudit("basic")
    start = db.poses[0]
    for contacts in (True, False):
        ik = TopologyIK(db, contacts=contacts)
        frames = list(drag(ik, char, start))
        worst = max(audit.check(pose).max_depth for pose, _ in frames)
        last = frames[-1][1]
        print(f"contacts={contacts!s:5}: deepest penetration {1000 * worst:5.1f} mm, hand "
              f"{1000 * last.residuals['rhand']:5.1f} mm from its target, target given up: "
              f"{last.target_given_up}")


if __name__ == "__main__":
    main()
