"""Physical support of a posture: what carries the body (seat, floor, rungs).

The contact audit only sees overlaps; a posture can be free of them and still impossible
(sitting in the air over the chair, standing with both feet off the floor, hanging from
nothing on the ladder). :class:`Support` measures, with MuJoCo's geom distance in the
posture's scene, the gaps (metres) between the body parts that can carry weight and the
surfaces that can carry them:

- ``seat``: the seated contact surface to the chair seat's top. In this humanoid the
  buttocks are the proximal thigh capsules (``*femur_thigh``); the pelvis ellipsoid sits
  about 6 cm above their underside, so the seat gap is the smallest gap of the pelvis and
  both proximal thighs. ``over_seat``: the pelvis origin is above the seat's top rectangle.
- ``lfoot_floor``/``rfoot_floor``: a foot's heel, sole and toe boxes to the floor.
- ``lfoot_rung``/``rfoot_rung``/``lhand_rung``/``rhand_rung``: a foot or palm to the
  nearest ladder rung.

A part *rests on* a surface when its gap is at most :data:`REST_GAP` (2 cm; a gap below 0
is a penetration, which the audit judges separately). :func:`supported` says whether the
gaps meet a support rule: what carries the body in a motion (both feet, one foot, the
seat, the ladder).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import UnknownNameError
from ..scenes import scene_path

#: A part rests on a surface when the gap is at most this (m).
REST_GAP = 0.02
_FEET = {s: (f"{s}foot_heel", f"{s}foot_foot", f"{s}toes_toes") for s in "lr"}
_SEATED = ("root_pelvis", "lfemur_thigh", "rfemur_thigh")


@dataclass(frozen=True)
class Gaps:
    """Gaps (m) of one posture; ``inf`` where the surface is not in the scene."""

    seat: float
    over_seat: bool
    lfoot_floor: float
    rfoot_floor: float
    lfoot_rung: float
    rfoot_rung: float
    lhand_rung: float
    rhand_rung: float

    def rests(self, name: str) -> bool:
        """Whether the part named like a field (``seat``, ``lfoot_floor``, ...) rests."""
        return bool(getattr(self, name) <= REST_GAP)

    @property
    def seated(self) -> bool:
        """The pelvis rests on the seat and is over it."""
        return self.over_seat and self.rests("seat")

    def foot_supported(self, side: str) -> bool:
        """The foot ``side`` ("l"/"r") rests on the floor or a rung."""
        return self.rests(f"{side}foot_floor") or self.rests(f"{side}foot_rung")


class Support:
    """Measures :class:`Gaps` of humanoid poses (nq,) in ``models/scene_<kind>.xml``."""

    def __init__(self, kind: str) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(scene_path(kind)))
        self.data = mujoco.MjData(self.model)
        m = self.model
        names = {m.geom(i).name: i for i in range(m.ngeom)}
        self._floor = names.get("floor")
        self._seat = names.get("chair_seat")
        self._rungs = [i for n, i in names.items() if n.startswith("ladder_rung")]
        self._feet = {s: [names[g] for g in _FEET[s]] for s in "lr"}
        self._hands = {s: [names[f"{s}hand_palm"]] for s in "lr"}
        self._seated = [names[g] for g in _SEATED]
        self._root = m.body("root").id
        self._fromto = np.zeros(6)

    def _gap(self, parts: Sequence[int], surfaces: Sequence[int | None]) -> float:
        out = np.inf
        for s in surfaces:
            if s is None:
                continue
            for p in parts:
                out = min(out, mujoco.mj_geomDistance(self.model, self.data, p, s, 1.0,
                                                      self._fromto))
        return float(out)

    def gaps(self, pose: np.ndarray) -> Gaps:
        """Gaps of one pose (nq,) placed as stored."""
        d = self.data
        d.qpos[: len(pose)] = pose
        mujoco.mj_kinematics(self.model, d)
        over = False
        if self._seat is not None:
            c = d.geom_xpos[self._seat]
            half = self.model.geom_size[self._seat]
            rel = d.xpos[self._root] - c
            over = bool(abs(rel[0]) <= half[0] and abs(rel[1]) <= half[1] and rel[2] > 0)
        return Gaps(
            seat=self._gap(self._seated, [self._seat]), over_seat=over,
            lfoot_floor=self._gap(self._feet["l"], [self._floor]),
            rfoot_floor=self._gap(self._feet["r"], [self._floor]),
            lfoot_rung=self._gap(self._feet["l"], self._rungs),
            rfoot_rung=self._gap(self._feet["r"], self._rungs),
            lhand_rung=self._gap(self._hands["l"], self._rungs),
            rhand_rung=self._gap(self._hands["r"], self._rungs))


#: The support rules :func:`supported` knows.
RULES = ("feet", "one_foot", "seated", "climbing")


def supported(rule: str, gaps: Gaps) -> bool:
    """Whether a posture's :class:`Gaps` meet a support rule:

    - ``feet``: both feet rest on the floor;
    - ``one_foot``: at least one foot rests on the floor (a leg is lifted or crossing);
    - ``seated``: the pelvis rests on the chair seat and is over it;
    - ``climbing``: at least three of the four limbs rest on the ladder (hands on rungs,
      feet on rungs or the floor): one limb at a time moves to the next rung.
    """
    floor = [gaps.rests(f"{s}foot_floor") for s in "lr"]
    if rule == "feet":
        return all(floor)
    if rule == "one_foot":
        return any(floor)
    if rule == "seated":
        return gaps.seated
    if rule == "climbing":
        limbs = [gaps.rests("lhand_rung"), gaps.rests("rhand_rung"),
                 gaps.foot_supported("l"), gaps.foot_supported("r")]
        return sum(limbs) >= 3
    raise UnknownNameError(f"unknown support rule {rule!r}; known: {', '.join(RULES)}")
