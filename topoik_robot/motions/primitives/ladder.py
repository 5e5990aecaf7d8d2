"""Primitives of the ``ladder`` library, in ``scene_ladder.xml`` (rungs at x = 0.40 m,
0.30 m apart): a climb up and a climb down, one limb at a time."""

from __future__ import annotations

import numpy as np

from ..authoring import SOLE_GAP, KeyAuthor, Primitive, Spec, Variation

_RUNG_X, _RUNG_DZ, _RUNG_R = 0.40, 0.30, 0.016


def ladder_primitives(v: Variation, ctx: KeyAuthor) -> list[Primitive]:
    """A climb from the floor to feet on rung 4 (one primitive) and back down (another),
    limbs moved one at a time: right hand, right foot, left hand, left foot."""
    p = v.p

    def hand(side: str, rung: int, lift: bool = False) -> tuple:
        sy = -1 if side == "r" else 1
        z = _RUNG_DZ * rung
        if lift:
            return ("world", p((0.2, sy * 0.2, z + 0.15), 0.02), None)
        return ("world", p((_RUNG_X - 0.075, sy * 0.15, z - 0.06), 0.005), None,
                p((_RUNG_X - 0.052, sy * 0.15, z + 0.025), 0.004))

    def foot(side: str, rung: int, lift: bool = False) -> tuple:
        sy = -1 if side == "r" else 1
        z = _RUNG_DZ * rung
        if rung == 0:
            ball_z, ankle_z = (h + SOLE_GAP for h in ctx.foot_z[side])
            ball, ankle = np.array([0.27, sy * 0.12, ball_z]), np.array([0.15, sy * 0.12, ankle_z])
        else:
            top = z + _RUNG_R + SOLE_GAP
            ball = np.array([_RUNG_X + 0.02, sy * 0.12, top + ctx.foot_z[side][0]])
            ankle = np.array([_RUNG_X + 0.02 - 0.121, sy * 0.12, top + ctx.foot_z[side][1]])
        if lift:
            ball, ankle = ball + [-0.14, 0, 0.22], ankle + [-0.16, 0, 0.24]
        j = p((0, 0, 0), 0.006) * [1, 1, 0]
        return (ball + j, ankle + j)

    def key(st: dict, lifted: str | None = None, to: int = 0) -> Spec:
        hands = {s: hand(s, st["h" + s]) for s in "lr"}
        feet = {s: foot(s, st["f" + s]) for s in "lr"}
        if lifted:
            s, limb = lifted[1], lifted[0]
            if limb == "h":
                hands[s] = hand(s, (st["h" + s] + to) / 2, lift=True)
            else:
                feet[s] = foot(s, max(st["f" + s], to), lift=True)
        fz = _RUNG_DZ * (st["fl"] + st["fr"]) / 2 + (0.08 if st["fl"] + st["fr"] else 0.0)
        return {"root": (0.06, 0.0, fz + 1.0), "pelvis": p((0.07, 0.0, fz + 0.99), 0.01),
                "tilt": (0, v.a(4), 0), "spine": (v.a(5), 0, 0), "neck": (v.a(-10), 0, 0),
                "angles": {"rfemur_rx": -30, "lfemur_rx": -30, "rtibia_rx": 40, "ltibia_rx": 40},
                "hands": hands, "feet": feet}

    st = {"hl": 4, "hr": 4, "fl": 0, "fr": 0}
    up = [key(st)]
    order = ("hr", "fr", "hl", "fl")
    while st["fl"] < 4:
        for limb in order:
            to = st[limb] + 1
            up.append(key(st, limb, to))
            st[limb] = to
            up.append(key(st))
    down = [key(st)]
    for _ in range(4):
        for limb in reversed(order):
            to = st[limb] - 1
            down.append(key(st, limb, to))
            st[limb] = to
            down.append(key(st))
    return [("climb_up", up, v.frames([5] * (len(up) - 1))),
            ("climb_down", down, v.frames([5] * (len(down) - 1)))]
