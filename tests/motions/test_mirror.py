"""Left-right mirroring of poses: an involution that flips the arms' linking."""

from __future__ import annotations

import numpy as np

from topoik_robot.curves import BodyCurves
from topoik_robot.database import MotionDatabase
from topoik_robot.motions.mirror import Mirror


def test_mirror_flips_the_arm_linking(character):
    char = character
    q = MotionDatabase.default("basic").poses
    m = Mirror(char)
    assert np.allclose(m(m(q)), q)
    body = BodyCurves(char)
    assert body.pair_names[4] == "rarm-larm"
    g = body.gli_vector(char.points_batch(q))[:, 4]
    gm = body.gli_vector(char.points_batch(char.clip_to_ranges(m(q))))[:, 4]
    clear = np.abs(g) > 0.15
    assert clear.sum() > 10
    assert np.mean(np.sign(gm[clear]) == -np.sign(g[clear])) > 0.9


def test_mirror_reflects_the_root(character):
    """Root position y -> -y, heading negated; a left hinge's angle lands on the right."""
    q = character.standing_pose()
    q[1] = 0.3
    q[3:7] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # heading 0.4 rad
    i = character.hinge_qpos[character.joint_index("lradius_rx")]
    j = character.hinge_qpos[character.joint_index("rradius_rx")]
    q[i] = 0.7
    out = Mirror(character)(q)
    assert out[1] == -0.3
    assert character.heading(out) == -character.heading(q)
    assert abs(out[j]) == 0.7
