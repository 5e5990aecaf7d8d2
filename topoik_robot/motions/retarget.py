"""Retarget mocap (ASF+AMC, BVH on the CMU skeleton) onto the humanoid: file -> qpos (T, nq).

Bone for bone by rotations: each bone's local rotation from the file, expressed in the
humanoid's joint frame and Euler order, becomes the humanoid's hinge angles; bone lengths
are the humanoid's own.

Frames. CMU is Y-up facing +z; the humanoid is Z-up facing +x, a CMU vector (x, y, z) is
``U @ v = (z, x, y)`` here. The humanoid's hinge frame of bone ``b`` is ``C_b = U @ C_asf``
(the ASF ``axis`` frame mapped by U); its hinges are declared z, y, x so a body's local
rotation is ``C_b Rz Ry Rx C_b^T``, the Acclaim convention. Hence

- **ASF/AMC** with the humanoid's axis frames (every CMU subject): the AMC angles copy onto
  the hinges one for one (degrees -> radians). A subject with other axis frames goes through
  the rotation path below.
- **BVH** (cgspeed CMU conversion): the rest pose is the CMU T-pose with world-aligned joint
  frames, so a joint's world rotation ``W`` (BVH FK) mapped to ``U W U^T`` is the humanoid
  body's world rotation. Each body's local target ``W_parent^T W`` (the parent's *achieved*
  rotation, so fit errors do not accumulate) is decomposed into the hinge Euler order:
  exactly for 3-dof bones (scipy), by least squares (closed-form coordinate descent on the
  Frobenius error) for 1- and 2-dof bones.

Angles are wrapped into (-180, 180] (or shifted by 360 when that lands inside the range);
for 3-dof bones the equivalent triple ``(a+180, 180-b, c+180)`` is taken when it lies
inside the joint ranges and the first does not, or, when both are inside, when it is nearer
the previous frame. Then angles are clamped to the ranges; clamps are counted per hinge.

Root: translation x metres-per-unit (0.056444 for CMU) x the humanoid's/subject's leg-length
ratio (hip to ankle, vertical extent at rest), so strides and root height fit the humanoid's
legs; then (``floor=True``) one vertical shift per clip puts the 10th percentile of the
per-frame lowest collision point on z = 0, so the humanoid's own feet (whose ankle height
differs from the subject's) meet the floor without moving airborne frames down.
Orientation ``U R U^T`` as a quaternion (w, x, y, z).

Hand relations (AMC, ``hand_relations=True``, the default): copied angles keep bone
directions but not where a hand is relative to the body, and other proportions (a subject
with narrower hips and a shorter upper arm, e.g. CMU 131) put a hand resting on the hip
inside the humanoid's thigh. After the copy, a few damped-least-squares steps on the
humerus and radius hinges put each hand joint that is within 25 cm of the hips, a thigh or
the trunk at the source's position relative to the nearest such segment, where that
moves the hand away from the body (:func:`preserve_hand_relations`). Kinematic only: no
collision geometry is consulted.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from ..character import Character
from ..errors import ModelError, MotionFileError
from ..rotations import CMU_TO_MUJOCO, axis_angle_matrix, matrix_to_quat
from .amc import AmcMotion, read_amc
from .asf import AsfSkeleton, asf_forward_kinematics, read_asf
from .bvh import BvhMotion, read_bvh

#: CMU (x, y, z) -> MuJoCo (z, x, y).
U = CMU_TO_MUJOCO
#: metres per CMU length unit ((1/0.45) inch).
CMU_UNIT = 0.0254 / 0.45

#: cgspeed BVH joint name -> ASF bone name (the 31-joint CMU skeleton).
BVH_TO_ASF: dict[str, str] = {
    "Hips": "root", "LowerBack": "lowerback", "Spine": "upperback", "Spine1": "thorax",
    "Neck": "lowerneck", "Neck1": "upperneck", "Head": "head",
}
for _s, _side in (("L", "Left"), ("R", "Right")):
    _l = _s.lower()
    BVH_TO_ASF.update({
        f"{_s}HipJoint": f"{_l}hipjoint", f"{_side}UpLeg": f"{_l}femur",
        f"{_side}Leg": f"{_l}tibia", f"{_side}Foot": f"{_l}foot",
        f"{_side}ToeBase": f"{_l}toes", f"{_side}Shoulder": f"{_l}clavicle",
        f"{_side}Arm": f"{_l}humerus", f"{_side}ForeArm": f"{_l}radius",
        f"{_side}Hand": f"{_l}wrist", f"{_side}FingerBase": f"{_l}hand",
        f"{_s}Fingers": f"{_l}fingers", f"{_s}Thumb": f"{_l}thumb",
        f"{_side}HandIndex1": f"{_l}fingers",
    })


@dataclass
class Retargeted:
    """Result of retargeting one clip.

    ``poses`` (T, nq) humanoid qpos; ``frames`` (T,) 0-based frame index in the file (the
    BVH T-pose is frame 0); ``clamped`` hinge name -> number of frames clamped into range.
    """

    source: str
    poses: np.ndarray
    frames: np.ndarray
    clamped: dict[str, int] = field(default_factory=dict)

    @property
    def n_clamped(self) -> int:
        return int(sum(self.clamped.values()))

    def __len__(self) -> int:
        return int(self.poses.shape[0])


@dataclass(frozen=True)
class _Bone:
    name: str
    body: int  # MuJoCo body id
    parent: str  # humanoid parent body name ("" for root)
    dofs: tuple[str, ...]  # in declaration (= qpos) order, e.g. ("rz", "ry", "rx")
    qpos: np.ndarray  # qpos address per dof
    axes: np.ndarray  # (k, 3) hinge axes in the body frame
    lo: np.ndarray  # (k,) radians
    hi: np.ndarray


class _Layout:
    """The humanoid's bones (bodies), their hinges and leg geometry, from the model."""

    def __init__(self, character: Character) -> None:
        m = character.model
        self.character = character
        self.bones: list[_Bone] = []
        for b in range(1, m.nbody):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
            par = "" if m.body_parentid[b] == 0 else mujoco.mj_id2name(
                m, mujoco.mjtObj.mjOBJ_BODY, int(m.body_parentid[b]))
            jids = [j for j in range(m.njnt) if m.jnt_bodyid[j] == b
                    and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
            dofs = []
            for j in jids:
                jn = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
                if not jn.startswith(name + "_"):
                    raise ModelError(f"hinge {jn!r} is not named <body>_<dof>")
                dofs.append(jn[len(name) + 1:])
            self.bones.append(_Bone(
                name=name, body=b, parent=par, dofs=tuple(dofs),
                qpos=np.array([m.jnt_qposadr[j] for j in jids], dtype=int),
                axes=np.array([m.jnt_axis[j] for j in jids], dtype=float).reshape(-1, 3),
                lo=np.array([m.jnt_range[j][0] for j in jids], dtype=float),
                hi=np.array([m.jnt_range[j][1] for j in jids], dtype=float),
            ))
            if np.any(m.body_quat[b] != np.array([1.0, 0, 0, 0])):
                raise ModelError(f"body {name!r} has a rest rotation; retargeting needs "
                                 "world-aligned body frames")
        self.by_name = {bn.name: bn for bn in self.bones}
        if "root" not in self.by_name:
            raise ModelError("humanoid has no body named 'root'")
        rest = character.default_pose()
        pts = character.points(rest)

        def z(name: str) -> float:
            return float(pts[character.point_index(f"body:{name}"), 2])

        try:
            self.leg = 0.5 * sum(z("root") - z(f"{s}foot") for s in "lr")
        except Exception as exc:  # noqa: BLE001 - any missing body is a model error
            raise ModelError(f"humanoid lacks leg bodies: {exc}") from exc


#: One layout per live character (weak keys: a character that goes away takes its layout).
_LAYOUTS: weakref.WeakKeyDictionary[Character, _Layout] = weakref.WeakKeyDictionary()


def _layout(character: Character) -> _Layout:
    lay = _LAYOUTS.get(character)
    if lay is None:
        lay = _LAYOUTS[character] = _Layout(character)
    return lay


# ---------------------------------------------------------------------- angle handling
def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Wrap angles (degrees) into (-180, 180]."""
    return 180.0 - np.mod(180.0 - np.asarray(a, dtype=float), 360.0)


def _violation(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(lo - a, 0.0) + np.maximum(a - hi, 0.0)


def _into_range(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Wrapped angles (rad), shifted by +-2 pi where that reduces the range violation."""
    a = np.deg2rad(wrap_degrees(np.rad2deg(a)))
    best, vbest = a, _violation(a, lo, hi)
    for shift in (-2 * np.pi, 2 * np.pi):
        b = a + shift
        vb = _violation(b, lo, hi)
        better = vb < vbest - 1e-12
        best = np.where(better, b, best)
        vbest = np.where(better, vb, vbest)
    return best


def _choose_triple(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """For (T, 3) Euler angles (rad, declared order) pick (a, b, c) or (a+pi, pi-b, c+pi)."""
    alt = np.stack([a[:, 0] + np.pi, np.pi - a[:, 1], a[:, 2] + np.pi], axis=1)
    a = _into_range(a, lo, hi)
    alt = _into_range(alt, lo, hi)
    va = _violation(a, lo, hi).sum(axis=1)
    vb = _violation(alt, lo, hi).sum(axis=1)
    use_alt = vb < va - 1e-9
    tie = np.abs(vb - va) <= 1e-9
    out = np.where(use_alt[:, None], alt, a)
    if np.any(tie):
        # nearest the previous frame (the rest pose for frame 0), sequentially
        prev = np.zeros(3)
        a_l, alt_l = a.tolist(), alt.tolist()
        tie_l, out_l = tie.tolist(), out.tolist()
        for t in range(a.shape[0]):
            if tie_l[t]:
                p = prev
                da = sum(_wrapdist(x, y) for x, y in zip(a_l[t], p, strict=True))
                db = sum(_wrapdist(x, y) for x, y in zip(alt_l[t], p, strict=True))
                out_l[t] = alt_l[t] if db < da else a_l[t]
            prev = out_l[t]
        out = np.asarray(out_l)
    return out


def _wrapdist(x: float, y: float) -> float:
    d = (x - y + np.pi) % (2 * np.pi) - np.pi
    return d * d


def _finish_angles(bone: _Bone, ang: np.ndarray, clamped: dict[str, int]) -> np.ndarray:
    """Choose the Euler triple, wrap, clamp (counting clamps). ang (T, k) radians."""
    if ang.shape[1] == 3:
        ang = _choose_triple(ang, bone.lo, bone.hi)
    else:
        ang = _into_range(ang, bone.lo, bone.hi)
    out = np.clip(ang, bone.lo, bone.hi)
    hit = np.abs(out - ang) > 1e-9
    for k, dof in enumerate(bone.dofs):
        n = int(hit[:, k].sum())
        if n:
            clamped[f"{bone.name}_{dof}"] = clamped.get(f"{bone.name}_{dof}", 0) + n
    return out


# ---------------------------------------------------------------------- rotation fitting
def _best_twist(target: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle (T,) of the rotation about ``axis`` nearest (Frobenius) to targets (T, 3, 3)."""
    w = np.stack([target[:, 2, 1] - target[:, 1, 2], target[:, 0, 2] - target[:, 2, 0],
                  target[:, 1, 0] - target[:, 0, 1]], axis=1)
    tr = np.trace(target, axis1=1, axis2=2)
    eme = np.einsum("i,tij,j->t", axis, target, axis)
    return np.arctan2(w @ axis, tr - eme)


def _hinge_frame(bone: _Bone) -> np.ndarray | None:
    """C = [x y z] axis frame of a 3-dof bone (columns), or None."""
    if set(bone.dofs) != {"rx", "ry", "rz"}:
        return None
    c = np.stack([bone.axes[bone.dofs.index(d)] for d in ("rx", "ry", "rz")], axis=1)
    if abs(np.linalg.det(c) - 1.0) > 1e-3 or np.abs(c.T @ c - np.eye(3)).max() > 1e-3:
        return None
    return c


def fit_hinges(bone: _Bone, target: np.ndarray, iterations: int = 25) -> np.ndarray:
    """Hinge angles (T, k), radians, whose product of rotations best matches ``target``.

    Exact Euler decomposition for a z, y, x triple on an orthonormal frame; otherwise
    coordinate descent, each step the closed-form best angle about one axis.
    """
    k = len(bone.dofs)
    t = target.shape[0]
    if k == 0:
        return np.zeros((t, 0))
    c = _hinge_frame(bone)
    if c is not None and bone.dofs == ("rz", "ry", "rx"):
        m = np.einsum("ji,tjk,kl->til", c, target, c)  # C^T L C
        zyx = Rotation.from_matrix(m).as_euler("ZYX")  # R = Rz Ry Rx
        return zyx
    ang = np.zeros((t, k))
    mats = [np.broadcast_to(np.eye(3), (t, 3, 3)).copy() for _ in range(k)]
    for _ in range(iterations if k > 1 else 1):
        for i in range(k):
            pre = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
            for j in range(i):
                pre = pre @ mats[j]
            post = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
            for j in range(i + 1, k):
                post = post @ mats[j]
            sub = np.swapaxes(pre, 1, 2) @ target @ np.swapaxes(post, 1, 2)
            ang[:, i] = _best_twist(sub, bone.axes[i])
            mats[i] = axis_angle_matrix(bone.axes[i], ang[:, i])
    return ang


def _bone_rotation(bone: _Bone, ang: np.ndarray) -> np.ndarray:
    out = np.broadcast_to(np.eye(3), (ang.shape[0], 3, 3)).copy()
    for i in range(len(bone.dofs)):
        out = out @ axis_angle_matrix(bone.axes[i], ang[:, i])
    return out


def _floor_shift(char: Character, q: np.ndarray) -> None:
    """Shift root heights (in place) so the clip's 10th-percentile lowest point is z = 0."""
    if q.shape[0] == 0:
        return
    step = max(1, q.shape[0] // 400)
    low = np.array([char.lowest_point(p) for p in q[::step]])
    q[:, 2] -= float(np.percentile(low, 10))


def _frames(n: int, subsample: int, start: int, frames: Sequence[int] | None) -> np.ndarray:
    if frames is not None:
        idx = np.asarray(frames, dtype=int)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise ValueError(f"frame index out of range 0..{n - 1}")
        return idx
    if int(subsample) < 1:
        raise ValueError(f"subsample must be >= 1, got {subsample}")
    return np.arange(start, n, int(subsample))


def _from_world(lay: _Layout, world: dict[str, np.ndarray], root_rot: np.ndarray,
                clamped: dict[str, int], q: np.ndarray) -> None:
    """Fill hinge angles of ``q`` (T, nq) from target world rotations (MuJoCo frame)."""
    achieved = {"root": root_rot}
    for bone in lay.bones:
        if bone.name == "root":
            continue
        par = achieved[bone.parent]
        if bone.dofs and bone.name in world:
            local = np.swapaxes(par, 1, 2) @ world[bone.name]
            ang = _finish_angles(bone, fit_hinges(bone, local), clamped)
            q[:, bone.qpos] = ang
            achieved[bone.name] = par @ _bone_rotation(bone, ang)
        else:
            achieved[bone.name] = par


# ---------------------------------------------------------------------- hand relations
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
    in the source, and per-segment length scaling measured worse), blended over segments
    by a softmin of the source distances. Returns the target (T, 3) and the weight w (T,)
    in [0, 1] (1 within RELATION_NEAR of the nearest segment, 0 beyond RELATION_FAR; the
    final target is ``hand + w (target - hand)``).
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


def _arm_fk(lay: _Layout, side: str, r_clav: np.ndarray, p_sh: np.ndarray,
            ang: np.ndarray, need_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Hand-joint position (T, 3) of arm ``side`` for humerus (3) + radius (1) angles
    ``ang`` (T, 4), the wrist kept; and its Jacobian (T, 3, 4) if asked."""
    m = lay.character.model
    hum, rad, wri = (lay.by_name[f"{side}{n}"] for n in ("humerus", "radius", "wrist"))
    hand = lay.by_name[f"{side}hand"]
    r = r_clav
    axes, pivots = [], []
    for i in range(3):
        axes.append(r @ hum.axes[i])
        pivots.append(p_sh)
        r = r @ axis_angle_matrix(hum.axes[i], ang[:, i])
    p_el = p_sh + r @ m.body_pos[rad.body]
    axes.append(r @ rad.axes[0])
    pivots.append(p_el)
    r = r @ axis_angle_matrix(rad.axes[0], ang[:, 3])
    p_wr = p_el + r @ m.body_pos[wri.body]
    r = r @ _bone_rotation(wri, ang[:, 4:])
    p_hand = p_wr + r @ m.body_pos[hand.body]
    if not need_jac:
        return p_hand, None
    jac = np.stack([np.cross(ax, p_hand - pv) for ax, pv in zip(axes, pivots, strict=True)],
                   axis=2)
    return p_hand, jac


def preserve_hand_relations(lay: _Layout, q: np.ndarray, src: dict[str, np.ndarray],
                            iterations: int = 12, damping: float = 0.03) -> np.ndarray:
    """Re-aim the arms (humerus 3 + radius 1 hinges) so each hand joint keeps its source
    relation to the nearest hip / thigh / trunk segment (:func:`hand_relation_targets`).

    The angle copy keeps bone directions but not where a hand is relative to the body: on
    other proportions (hip width, upper-arm length) a hand resting on the hip ends up inside
    the thigh. Hands are only moved away from the body, never towards it. Damped least
    squares (``dq = J^T (J J^T + damping^2 I)^-1 e``), vectorized over frames, hinge ranges
    kept each step; clavicles, wrists and hands keep the copied angles, frames with hands
    far from the body (w = 0) are unchanged. Purely kinematic:
    no collision geometry. ``q`` (T, nq) is modified in place and returned.
    """
    char = lay.character
    m, d = char.model, mujoco.MjData(char.model)
    t = q.shape[0]
    if t == 0:
        return q
    names = {n for _, s, e in RELATION_SEGMENTS for n in (s, e)} | {
        f"{s}{b}" for s in "lr" for b in ("clavicle", "humerus", "hand")}
    ids = {n: lay.by_name[n].body for n in names}
    pos = {n: np.empty((t, 3)) for n in names}
    rot = {s: np.empty((t, 3, 3)) for s in "lr"}
    for i in range(t):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        for n, b in ids.items():
            pos[n][i] = d.xpos[b]
        for s in "lr":
            rot[s][i] = d.xmat[ids[f"{s}clavicle"]].reshape(3, 3)
    for s in "lr":
        target, w = hand_relation_targets(src, pos, s)
        # Only ever away from the body: the relation undoes what other proportions do to a
        # hand resting on the body (the humanoid's segment moved under it). A target nearer
        # the segments than the copied hand would press the hand into the body; that comes
        # from skeletons inconsistent there (CMU 143's wrist joints sit at its hip-joint
        # centres at rest), so such frames keep the copied angles.
        w = np.where(body_distance(target, pos) < body_distance(pos[f"{s}hand"], pos), 0.0, w)
        act = w > 0
        if not np.any(act):
            continue
        hum, rad, wri = (lay.by_name[f"{s}{n}"] for n in ("humerus", "radius", "wrist"))
        cols = np.concatenate([hum.qpos, rad.qpos, wri.qpos])
        lo = np.concatenate([hum.lo, rad.lo, wri.lo])[:4]
        hi = np.concatenate([hum.hi, rad.hi, wri.hi])[:4]
        ang = q[np.ix_(act, cols)]
        goal = pos[f"{s}hand"][act] + w[act, None] * (target[act] - pos[f"{s}hand"][act])
        r_clav, p_sh = rot[s][act], pos[f"{s}humerus"][act]
        for _ in range(iterations):
            p, jac = _arm_fk(lay, s, r_clav, p_sh, ang, True)
            err = goal - p
            jjt = jac @ np.swapaxes(jac, 1, 2) + damping ** 2 * np.eye(3)
            step = np.einsum("tji,tj->ti", jac, np.linalg.solve(jjt, err[..., None])[..., 0])
            ang[:, :4] = np.clip(ang[:, :4] + step, lo, hi)
        q[np.ix_(act, cols)] = ang
    return q


# ---------------------------------------------------------------------- ASF / AMC
def _asf_leg(skeleton: AsfSkeleton) -> float:
    """Subject's hip-to-ankle vertical extent at rest, metres."""
    out = []
    for s in "lr":
        v = sum(skeleton.bones[f"{s}{b}"].direction * skeleton.bones[f"{s}{b}"].length
                for b in ("hipjoint", "femur", "tibia"))
        out.append(-(U @ v)[2] * skeleton.length_unit)
    return float(np.mean(out))


def retarget_amc(
    skeleton: AsfSkeleton | str | Path,
    motion: AmcMotion | str | Path,
    character: Character | None = None,
    *,
    subsample: int = 1,
    frames: Sequence[int] | None = None,
    floor: bool = True,
    hand_relations: bool = True,
) -> Retargeted:
    """Retarget an AMC clip (parsed or a path) onto the humanoid; see the module docstring.

    ``hand_relations`` re-aims the arms so hands near the hips/thighs/trunk keep the
    source's relation to them (:func:`preserve_hand_relations`).
    """
    if not isinstance(skeleton, AsfSkeleton):
        skeleton = read_asf(skeleton)
    if not isinstance(motion, AmcMotion):
        motion = read_amc(motion, skeleton)
    char = character or Character()
    lay = _layout(char)
    for bone in lay.bones:
        if bone.dofs and bone.name not in skeleton.bones:
            raise MotionFileError(skeleton.path, None, f"skeleton lacks bone {bone.name!r}")
    idx = _frames(motion.n_frames, subsample, 0, frames)
    t = idx.size
    q = np.zeros((t, char.nq))
    clamped: dict[str, int] = {}
    rot, starts, _ = asf_forward_kinematics(skeleton, motion, idx)
    # root
    root = motion.values["root"][idx]
    tpos = np.zeros((t, 3))
    for c, name in enumerate(skeleton.root_order):
        if name.startswith("T"):
            tpos[:, "XYZ".index(name[1])] = root[:, c]
    ratio = lay.leg / _asf_leg(skeleton)
    q[:, 0:3] = (tpos * skeleton.length_unit * ratio) @ U.T
    root_rot = U @ rot["root"] @ U.T
    q[:, 3:7] = matrix_to_quat(root_rot)
    # hinges: a direct copy where the subject's axis frames are the humanoid's
    direct = True
    for bone in lay.bones:
        c = _hinge_frame(bone)
        if bone.dofs and c is not None:
            if np.abs(U @ skeleton.axis_matrix(bone.name) - c).max() > 1e-4:
                direct = False
        elif bone.dofs:
            cm = U @ skeleton.axis_matrix(bone.name)
            for k, d in enumerate(bone.dofs):
                if np.abs(cm[:, "xyz".index(d[1])] - bone.axes[k]).max() > 1e-4:
                    direct = False
    if direct:
        for bone in lay.bones:
            if not bone.dofs:
                continue
            asf_bone = skeleton.bones[bone.name]
            vals = motion.values.get(bone.name)
            ang = np.zeros((t, len(bone.dofs)))
            for k, d in enumerate(bone.dofs):
                if vals is not None and d in asf_bone.dofs:
                    ang[:, k] = np.deg2rad(vals[idx, asf_bone.dofs.index(d)])
            q[:, bone.qpos] = _finish_angles(bone, ang, clamped)
    else:
        world = {n: U @ r @ U.T for n, r in rot.items() if n != "root"}
        _from_world(lay, world, root_rot, clamped, q)
    if hand_relations:
        # the source's joints in the humanoid's world: the root translation's mapping
        src = {b.name: (starts[b.name] * skeleton.length_unit * ratio) @ U.T
               for b in lay.bones if b.name in starts}
        preserve_hand_relations(lay, q, src)
    if floor:
        _floor_shift(char, q)
    return Retargeted(source=Path(motion.path).stem, poses=q, frames=idx, clamped=clamped)


# ---------------------------------------------------------------------- BVH
def _bvh_leg(motion: BvhMotion, unit: float) -> float:
    out = []
    names = motion.joint_names
    for side in ("Left", "Right"):
        v = np.zeros(3)
        for j in (f"{side}UpLeg", f"{side}Leg", f"{side}Foot"):
            if j not in names:
                raise MotionFileError(motion.path, None, f"BVH lacks joint {j!r}")
            v = v + motion.joints[names.index(j)].offset
        out.append(-(U @ v)[2] * unit)
    leg = float(np.mean(out))
    if leg <= 0:
        raise MotionFileError(motion.path, None, "legs do not point down in the rest pose")
    return leg


def retarget_bvh(
    motion: BvhMotion | str | Path,
    character: Character | None = None,
    *,
    subsample: int = 1,
    skip_tpose: bool = True,
    unit: float = CMU_UNIT,
    frames: Sequence[int] | None = None,
    floor: bool = True,
) -> Retargeted:
    """Retarget a cgspeed CMU BVH clip onto the humanoid.

    ``skip_tpose`` drops frame 0 (the converter's synthetic T-pose); ``unit`` is metres per
    file length unit (CMU: 0.056444); ``frames`` overrides subsampling with explicit indices;
    ``floor`` applies the per-clip floor shift (module docstring).
    """
    if not isinstance(motion, BvhMotion):
        motion = read_bvh(motion)
    char = character or Character()
    lay = _layout(char)
    for j in motion.joints:
        if j.name not in BVH_TO_ASF:
            raise MotionFileError(motion.path, j.line, f"unknown joint {j.name!r} "
                                  "(not on the CMU skeleton)")
        n_rot = sum(c.endswith("rotation") for c in j.channels)
        if n_rot not in (0, 3):
            raise MotionFileError(motion.path, j.line,
                                  f"joint {j.name!r} has {n_rot} rotation channels, expected 3")
    if motion.joints[0].name != "Hips":
        raise MotionFileError(motion.path, motion.joints[0].line, "root joint must be 'Hips'")
    by_bone = {BVH_TO_ASF[j.name]: k for k, j in enumerate(motion.joints)}
    for bone in lay.bones:
        if bone.dofs and bone.name not in by_bone:
            raise MotionFileError(motion.path, None, f"BVH lacks a joint for bone {bone.name!r}")
    start = 1 if skip_tpose and motion.n_frames > 1 else 0
    idx = _frames(motion.n_frames, subsample, start, frames)
    world, _ = motion.forward_kinematics(idx)
    t = idx.size
    q = np.zeros((t, char.nq))
    ratio = lay.leg / _bvh_leg(motion, unit)
    q[:, 0:3] = (motion.root_translation(idx) * unit * ratio) @ U.T
    root_rot = U @ world[:, 0] @ U.T
    q[:, 3:7] = matrix_to_quat(root_rot)
    wmj = {b: U @ world[:, k] @ U.T for b, k in by_bone.items() if b != "root"}
    clamped: dict[str, int] = {}
    _from_world(lay, wmj, root_rot, clamped, q)
    if floor:
        _floor_shift(char, q)
    return Retargeted(source=motion.path.stem, poses=q, frames=idx, clamped=clamped)


def retarget_file(path: str | Path, character: Character | None = None, *,
                  subsample: int = 1, asf: str | Path | AsfSkeleton | None = None) -> Retargeted:
    """Retarget a ``.bvh`` or ``.amc`` file (the AMC's skeleton: ``asf`` or the only/first
    ``*.asf`` in its folder)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".bvh":
        return retarget_bvh(path, character, subsample=subsample)
    if ext == ".amc":
        if asf is None:
            cands = sorted(path.parent.glob("*.asf"))
            if not cands:
                raise MotionFileError(path, None, "no .asf skeleton next to the .amc file")
            prefix = path.stem.split("_")[0]
            match = [c for c in cands if c.stem == prefix]
            asf = match[0] if match else cands[0]
        return retarget_amc(asf, path, character, subsample=subsample)
    raise MotionFileError(path, None, f"unknown motion file type {ext!r} (.amc or .bvh)")
