"""Hand relations: keep where a retargeted hand is relative to the body.

Copied joint angles keep bone directions but not where a hand is relative to the body,
and other proportions (a subject with narrower hips and a shorter upper arm) put a hand
resting on the hip inside the humanoid's thigh. :func:`preserve_hand_relations` puts each
hand joint that is within :data:`RELATION_FAR` of the hips, a thigh or the trunk at the
source's position relative to the nearest such segment (:func:`hand_relation_targets`),
where that moves the hand away from the body, by a few damped-least-squares steps on the
humerus and radius hinges (:meth:`~.pose_ik.PoseIK.reach_hand`). Kinematic only: no
collision geometry is consulted.
"""

from __future__ import annotations

import numpy as np

from ..character import Character
from .conventions import bone_layout
from .pose_ik import PoseIK

#: Segments a hand is placed relative to: (name, humanoid start body, end body), the
#: source's segment being the same two joints of the ASF skeleton.
RELATION_SEGMENTS: tuple[tuple[str, str, str], ...] = (
    ("hips", "lfemur", "rfemur"),  # hip-joint centre to hip-joint centre
    ("lfemur", "lfemur", "ltibia"), ("rfemur", "rfemur", "rtibia"),
    ("lowerback", "lowerback", "upperback"), ("upperback", "upperback", "thorax"),
    ("thorax", "thorax", "lowerneck"),
)
#: hand relations act fully within NEAR of the nearest segment, not at all beyond FAR (m,
#: on the source scaled to the humanoid); SOFT is the softmin width over segments.
RELATION_NEAR, RELATION_FAR, RELATION_SOFT = 0.12, 0.25, 0.02


def _closest_on_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Point p (T, 3) vs segments a-b (T, K, 3): parameters t (T, K) and distances (T, K)."""
    ab = b - a
    t = np.einsum("tkj,tkj->tk", p[:, None] - a, ab) / np.maximum(
        np.einsum("tkj,tkj->tk", ab, ab), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    return t, np.linalg.norm(a + t[..., None] * ab - p[:, None], axis=2)


def relation_segments(points: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends (T, K, 3) of :data:`RELATION_SEGMENTS` from joint positions
    (body name -> (T, 3))."""
    return (np.stack([points[s] for _, s, _ in RELATION_SEGMENTS], 1),
            np.stack([points[e] for _, _, e in RELATION_SEGMENTS], 1))


def body_distance(p: np.ndarray, points: dict[str, np.ndarray]) -> np.ndarray:
    """Distance (T,) of points p (T, 3) to the nearest relation segment of ``points``."""
    return _closest_on_segments(p, *relation_segments(points))[1].min(axis=1)


def hand_relation_targets(src: dict[str, np.ndarray], hum: dict[str, np.ndarray],
                          side: str) -> tuple[np.ndarray, np.ndarray]:
    """Where the humanoid's ``side`` hand joint should be to keep the source's relation.

    ``src``/``hum`` map joint (body) name -> (T, 3) positions, the source scaled to the
    humanoid (root-relative, height ratio) and the humanoid after the angle copy. For each
    segment of :data:`RELATION_SEGMENTS` the source hand is its closest point at parameter
    ``t`` plus an offset ``o``; the humanoid target is its own segment's point at ``t`` plus
    the same ``o`` (offsets scaled by the height ratio only: segment thickness is unknown
    in the source), blended over segments by a softmin of the source distances. Returns
    the target (T, 3) and the weight w (T,) in [0, 1] (1 within RELATION_NEAR of the
    nearest segment, 0 beyond RELATION_FAR; the final target is
    ``hand + w (target - hand)``).
    """
    p = src[f"{side}hand"]
    a_s, b_s = relation_segments(src)
    a_h, b_h = relation_segments(hum)
    t, dist = _closest_on_segments(p, a_s, b_s)
    off = p[:, None] - (a_s + t[..., None] * (b_s - a_s))
    tgt = a_h + t[..., None] * (b_h - a_h) + off  # (T, K, 3)
    dmin = dist.min(axis=1)
    soft = np.exp(-(dist - dmin[:, None]) / RELATION_SOFT)
    soft /= soft.sum(axis=1, keepdims=True)
    target = np.einsum("tk,tkj->tj", soft, tgt)
    w = np.clip((RELATION_FAR - dmin) / (RELATION_FAR - RELATION_NEAR), 0.0, 1.0)
    return target, w


def preserve_hand_relations(character: Character, q: np.ndarray, src: dict[str, np.ndarray],
                            iterations: int = 12, damping: float = 0.03) -> np.ndarray:
    """Re-aim the arms (humerus 3 + radius 1 hinges) of poses ``q`` (T, nq) so each hand
    joint keeps its source relation to the nearest hip / thigh / trunk segment
    (:func:`hand_relation_targets`); ``src`` maps body name -> source joint positions
    (T, 3) in the humanoid's world.

    Hands are only moved away from the body, never towards it; frames with hands far
    from the body (w = 0) are unchanged. ``q`` is modified in place and returned.
    """
    t = q.shape[0]
    if t == 0:
        return q
    lay = bone_layout(character)
    names = {n for _, s, e in RELATION_SEGMENTS for n in (s, e)} | {
        f"{s}hand" for s in "lr"}
    ids = {n: lay.by_name[n].body for n in names}
    pos = {n: np.empty((t, 3)) for n in names}
    for i in range(t):
        d = character.kinematics(q[i])
        for n, b in ids.items():
            pos[n][i] = d.xpos[b]
    ik = PoseIK(character)
    for s in "lr":
        target, w = hand_relation_targets(src, pos, s)
        # Only ever away from the body: the relation undoes what other proportions do to a
        # hand resting on the body (the humanoid's segment moved under it). A target nearer
        # the segments than the copied hand would press the hand into the body; that comes
        # from skeletons inconsistent there (a subject whose wrist joints sit at its
        # hip-joint centres at rest), so such frames keep the copied angles.
        w = np.where(body_distance(target, pos) < body_distance(pos[f"{s}hand"], pos), 0.0, w)
        act = w > 0
        if not np.any(act):
            continue
        goal = pos[f"{s}hand"][act] + w[act, None] * (target[act] - pos[f"{s}hand"][act])
        q[act] = ik.reach_hand(q[act], s, goal, iterations=iterations, damping=damping)
    return q
