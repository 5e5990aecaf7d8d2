"""Authoring the key poses of the embedded motion library from short key specs.

A key spec is a dict (angles in degrees, positions in metres):

- ``root`` (x, y, z) root position (default: standing); ``tilt`` (yaw, pitch, roll) of
  the pelvis (the thighs keep about vertical); ``angles`` {hinge name: angle};
- ``spine`` / ``neck`` (forward, side, twist), spread over the three bones of each;
- ``hands`` {side: (frame, wrist, elbow, hand)}: targets of the wrist (body origin),
  optionally of the elbow and the hand site, in ``frame`` (``thorax``, ``root``,
  ``head``: body frames; ``shoulder``: origin at the arm's shoulder, world axes;
  ``world``); an elbow without a hand target aims the hand along the forearm;
- ``feet`` ``"planted"`` (standing in place; the default in ``basic``) or
  {side: (ball, ankle)} world targets, ``free_legs`` sides left unplanted;
- ``pelvis`` a world target of the root body; ``spine_ik`` lets the IK bend the spine;
  ``ik_root`` ``fixed``/``translate``/... (:meth:`.pose_ik.PoseIK.dofs`).

:class:`KeyAuthor` turns a spec into a pose by a small damped-least-squares IK
(:mod:`.pose_ik`), which also pushes limbs out of contact in the kind's scene, and
repairs interpolated frames the same way. :class:`Variation` draws the seeded
amplitude, jitter and timing of one playback of a primitive.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from ..character import Character
from ..rotations import euler_quat
from .pose_ik import ARM, LEG, SPINE, Clearance, PoseIK, chain

#: A key spec (see the module docstring).
Spec = dict[str, Any]
#: name, key specs, frames per segment
Primitive = tuple[str, list[Spec], list[int]]
#: (frame, wrist, elbow, hand): a frame name then positions (3,) or None
HandTarget = tuple[Any, ...]

#: the right arm hanging at the side (a hand target)
HANG: HandTarget = ("shoulder", (0.04, -0.03, -0.56), (0.0, -0.02, -0.30))
#: authored soles rest this far (m) over their support: inside the 2 cm rest gap, outside
#: the contact audit's reach
SOLE_GAP = 0.003


def mirror_target(t: HandTarget) -> HandTarget:
    """Right-arm target tuple -> left (flip y)."""
    out = [t[0]]
    for v in t[1:]:
        out.append(None if v is None else (v[0], -v[1], v[2]))
    return tuple(out)


@dataclass
class KeyAuthor:
    """Authors key poses in one scene kind: character, IK, scene clearance, reference poses."""

    char: Character
    scene: str
    ik: PoseIK = field(init=False)
    clear: Clearance = field(init=False)
    stand: np.ndarray = field(init=False)
    planted: dict[str, tuple[np.ndarray, np.ndarray]] = field(init=False)

    def __post_init__(self) -> None:
        c = self.char
        self.ik = PoseIK(c)
        self.clear = Clearance(self.scene, gap=0.004, floor=self.scene != "basic")
        self.stand = c.standing_pose()
        p = c.points(self.stand)
        self.planted = {s: (p[c.point_index(f"{s}foot")], p[c.point_index(f"body:{s}foot")])
                        for s in "lr"}
        # heights (m) of the ball and ankle sites over the sole of a flat foot, so feet
        # authored on the floor or a rung rest on it instead of hovering
        low = c.lowest_point(self.stand)
        self.foot_z = {s: (float(a[2] - low), float(b[2] - low)) for s, (a, b) in self.planted.items()}
        self._bid = {n: c.model.body(n).id for n in ("thorax", "root", "head", "lhumerus",
                                                      "rhumerus")}
        self._qadr = {n: int(c.hinge_qpos[i]) for i, n in enumerate(c.joint_names)}

    def frame(self, d: mujoco.MjData, name: str, side: str) -> Callable[[np.ndarray], np.ndarray]:
        """Map local coordinates of a target frame to world: ``thorax``/``root``/``head``
        (body frames), ``shoulder`` (origin at the arm's shoulder, world axes), ``world``."""
        if name == "world":
            return lambda v: np.asarray(v, float)
        if name == "shoulder":
            o = d.xpos[self._bid[f"{side}humerus"]].copy()
            return lambda v: o + np.asarray(v, float)
        b = self._bid[name]
        o, r = d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()
        return lambda v: o + r @ np.asarray(v, float)

    def author(self, spec: Spec) -> np.ndarray:
        """One key pose (nq,) from a spec (the keys are in the module docstring)."""
        c = self.char
        q = self.stand.copy()
        q[0:3] = spec.get("root", self.stand[0:3])
        q[3:7] = euler_quat(*spec.get("tilt", (0.0, 0.0, 0.0)))
        pitch = spec.get("tilt", (0.0, 0.0, 0.0))[1]
        for side in "lr":  # keep the thighs about vertical when the pelvis tilts
            q[self._qadr[f"{side}femur_rx"]] -= np.deg2rad(pitch)
        for name, deg in spec.get("angles", {}).items():
            q[self._qadr[name]] = np.deg2rad(deg)
        for bones, key, split in ((("lowerback", "upperback", "thorax"), "spine", (.4, .3, .3)),
                                  (("lowerneck", "upperneck", "head"), "neck", (.3, .3, .4))):
            if key in spec:
                fwd, side, twist = spec[key]
                for b, f in zip(bones, split, strict=True):
                    q[self._qadr[f"{b}_rx"]] = np.deg2rad(fwd * f)
                    q[self._qadr[f"{b}_rz"]] = np.deg2rad(side * f)
                    q[self._qadr[f"{b}_ry"]] = np.deg2rad(twist * f)
        q = c.clip_to_ranges(q)
        d = c.kinematics(q)
        targets: dict[str, np.ndarray] = {}
        weights: dict[str, float] = {}
        joints: list[str] = []
        for side, tgt in spec.get("hands", {}).items():
            frame, wrist, elbow, hand = (tuple(tgt) + (None, None))[:4]
            to_world = self.frame(d, frame, side)
            wrist = np.asarray(wrist, float)
            targets[f"body:{side}hand"] = to_world(wrist)
            if elbow is not None:
                elbow = np.asarray(elbow, float)
                targets[f"{side}radius"] = to_world(elbow)
                weights[f"{side}radius"] = 0.4
                if hand is None:
                    u = wrist - elbow
                    hand = wrist + 0.09 * u / max(np.linalg.norm(u), 1e-9)
            if hand is not None:
                targets[f"{side}hand"] = to_world(hand)
                weights[f"{side}hand"] = 0.5
        feet = spec.get("feet", "planted" if self.scene == "basic" else {})
        if feet == "planted":
            feet = {s: (self.planted[s][0] + [q[0], q[1], 0], self.planted[s][1] + [q[0], q[1], 0])
                    for s in "lr" if s not in spec.get("free_legs", ())}
        for side, (ball, ankle) in feet.items():
            targets[f"{side}foot"] = np.asarray(ball, float)
            targets[f"body:{side}foot"] = np.asarray(ankle, float)
            weights[f"{side}foot"] = 1.0
        if "pelvis" in spec:
            targets["body:root"] = np.asarray(spec["pelvis"], float)
            weights["body:root"] = 0.3
        for s in "lr":
            joints += chain(s, ARM)
            joints += chain(s, LEG)
        if spec.get("spine_ik"):
            joints += list(SPINE)
        root = spec.get("ik_root", "translate" if "pelvis" in spec else "fixed")
        if targets:
            q, _ = self.ik.solve(q, targets, joints, root=root, weights=weights,
                                 iterations=25, damping=0.05, stiffness=0.002)
        q, _ = self.ik.solve(q, targets, joints, root=root, weights=weights, iterations=20,
                             damping=0.05, stiffness=0.002, clearance=self.clear,
                             clearance_weight=12.0)
        return q

    def repair(self, poses: np.ndarray, depth: float = 0.004) -> np.ndarray:
        """Push apart limbs of interpolated poses (B, nq) that come closer than ``-depth``
        (m): a few clearance-only IK steps on the limbs and spine, root fixed."""
        joints = [j for s in "lr" for j in chain(s, ARM) + chain(s, LEG)] + list(SPINE)
        # the root stays fixed in every scene: a repair that may translate it slides the
        # pelvis off the seat or the hands off the rungs
        dofs = self.ik.dofs(joints, "fixed")
        out = np.array(poses, float)
        for i, q in enumerate(out):
            _, _, deepest = self.clear.rows(q, dofs)
            if deepest > depth:
                out[i], _ = self.ik.solve(q, {}, joints, iterations=20, damping=0.05,
                                          stiffness=0.01, clearance=self.clear,
                                          clearance_weight=5.0)
        return out



class Variation:
    """Seeded variation of a primitive: amplitude factor, target jitter, timing factor."""

    def __init__(self, rng: np.random.Generator, index: int) -> None:
        self.rng = rng
        self.amp = 1.0 if index == 0 else float(rng.uniform(0.8, 1.15))
        self.speed = 1.0 if index == 0 else float(rng.uniform(0.75, 1.3))
        self.noise = 0.0 if index == 0 else 1.0

    def a(self, deg: float, jitter: float = 3.0) -> float:
        """An angle (deg) scaled by the amplitude, plus jitter."""
        return deg * self.amp + self.noise * float(self.rng.normal(0.0, jitter))

    def p(self, xyz: Sequence[float] | np.ndarray, sigma: float = 0.02) -> np.ndarray:
        """A position (m) with jitter."""
        return np.asarray(xyz, float) + self.noise * self.rng.normal(0.0, sigma, 3)

    def target(self, t: HandTarget, sigma: float = 0.02) -> HandTarget:
        """A hand target with jittered positions (``sigma`` m)."""
        return (t[0],) + tuple(None if x is None else self.p(x, sigma) for x in t[1:])

    def frames(self, base: list[int]) -> list[int]:
        """Frames per segment at this variation's speed (at least 2)."""
        return [max(2, int(round(n / self.speed))) for n in base]

