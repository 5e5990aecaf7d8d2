"""Primitives of the ``chair`` library, in ``scene_chair.xml`` (seat centred at the origin,
sitter facing +x): sitting down and standing up, idling, leaning, legs crossed, reaching
and resting the hands on the thighs, the backrest and the body."""

from __future__ import annotations

import numpy as np

from ..authoring import HANG, SOLE_GAP, KeyAuthor, Primitive, Variation, mirror_target

_CHAIR_FEET = {s: (np.array([0.50, sy * 0.14]), np.array([0.38, sy * 0.135]))
               for s, sy in (("l", 1), ("r", -1))}


def chair_primitives(v: Variation, ctx: KeyAuthor) -> list[Primitive]:
    a, p = v.a, v.p
    H = v.target
    feet = {s: tuple(np.append(p(np.append(xy, 0.0), 0.015)[:2], z + SOLE_GAP)
                     for xy, z in zip(_CHAIR_FEET[s], ctx.foot_z[s], strict=True)) for s in "lr"}
    seat_ang = {"rfemur_rx": -90, "lfemur_rx": -90, "rtibia_rx": 85, "ltibia_rx": 85}
    thigh_r = ("world", p((0.14, -0.15, 0.64), 0.015), p((0.0, -0.24, 0.75), 0.02),
               p((0.23, -0.14, 0.63), 0.015))
    thigh_l = mirror_target(thigh_r)
    # the root stays where it is authored: an IK that may move the pelvis slides it off the
    # seat to reach (lean_back and hand_on_backrest ended on the floor)
    seated = {"root": (-0.06, 0.0, 0.62), "pelvis": p((-0.06, 0.0, 0.615), 0.005), "ik_root": "fixed",
              "tilt": (0, a(-4), 0), "angles": seat_ang, "spine": (a(4), 0, 0), "feet": feet,
              "hands": {"r": thigh_r, "l": thigh_l}}
    prims: list[Primitive] = []

    stand = {"root": (0.25, 0.0, 1.0), "pelvis": p((0.26, 0.0, 1.0), 0.01), "feet": feet,
             "angles": {"rfemur_rx": -8, "lfemur_rx": -8, "rtibia_rx": 12, "ltibia_rx": 12},
             "hands": {"r": H(HANG), "l": H(mirror_target(HANG))}}
    crouch = {"root": (0.12, 0.0, 0.8), "pelvis": p((0.12, 0.0, 0.79), 0.01),
              "tilt": (0, a(35), 0), "spine": (a(20), 0, 0), "feet": feet,
              "angles": {"rfemur_rx": -60, "lfemur_rx": -60, "rtibia_rx": 70, "ltibia_rx": 70},
              "hands": {"r": H(("shoulder", (0.45, 0.0, -0.25))),
                        "l": H(("shoulder", (0.45, 0.0, -0.25)))}}
    touch = dict(seated, root=(-0.02, 0, 0.64), pelvis=p((-0.02, 0, 0.63), 0.01),
                 tilt=(0, a(20), 0), spine=(a(15), 0, 0),
                 hands={"r": H(("shoulder", (0.4, 0.0, -0.3))),
                        "l": H(("shoulder", (0.4, 0.0, -0.3)))})
    prims.append(("sit_down_stand_up", [stand, crouch, touch, seated, touch, crouch, stand],
                  v.frames([9, 9, 8, 8, 9, 9])))

    prims.append(("seated_idle", [
        seated, dict(seated, spine=(a(8), a(4), a(12)), neck=(a(10), 0, a(30))),
        dict(seated, spine=(a(-3), a(-4), a(-10)), neck=(a(-10), a(5), a(-30))), seated],
        v.frames([10, 10, 10])))

    behind_head = {"r": ("thorax", p((-0.12, -0.09, 0.38), 0.01), (0.06, -0.33, 0.36),
                         (-0.14, 0.0, 0.4)),
                   "l": ("thorax", p((-0.12, 0.09, 0.38), 0.01), (0.06, 0.33, 0.36),
                         (-0.14, 0.0, 0.4))}
    # leaning back slides the pelvis forward on the seat, so the back meets the backrest
    # instead of going through it; leaning a little to the right (the mirror: to the left)
    back = dict(seated, root=(0.04, 0, 0.62), pelvis=p((0.04, 0, 0.62), 0.005),
                tilt=(0, a(-10), 0), spine=(a(-8), a(6), a(10)))
    prims.append(("lean_back", [seated, back, dict(back, hands=behind_head),
                                dict(back, hands={"r": behind_head["r"], "l": thigh_l},
                                     neck=(a(-10), 0, a(20))), back,
                                seated], v.frames([9, 9, 9, 9, 9])))

    # forearms rest on the thighs' upper side (elbow above the thigh, not in it)
    knees = {"r": ("world", p((0.33, -0.13, 0.69), 0.015), p((0.27, -0.18, 0.69), 0.015),
                   p((0.42, -0.08, 0.74), 0.015)),
             "l": ("world", p((0.33, 0.13, 0.69), 0.015), p((0.27, 0.18, 0.69), 0.015),
                   p((0.42, 0.08, 0.74), 0.015))}
    fwd = dict(seated, tilt=(0, a(25), 0), spine=(a(25), 0, 0), neck=(a(-15), 0, 0))
    chin = {"r": ("world", p((0.36, -0.05, 0.92), 0.015), (0.32, -0.15, 0.66), (0.4, -0.01, 0.99)),
            "l": ("world", p((0.36, 0.05, 0.92), 0.015), (0.32, 0.15, 0.66), (0.4, 0.01, 0.99))}
    prims.append(("lean_forward", [seated, dict(fwd, hands=knees), dict(fwd, hands=chin),
                                   dict(fwd, hands=knees), seated], v.frames([9, 9, 9, 9])))

    # legs crossed: right thigh over the left
    crossed_feet = {"l": feet["l"]}
    cross = dict(seated, feet=crossed_feet, free_legs=("r",),
                 angles={"rfemur_rx": a(-112, 3), "rfemur_rz": a(24, 3), "rfemur_ry": a(10, 3),
                         "rtibia_rx": a(92, 3), "lfemur_rx": -88, "ltibia_rx": 85})
    mid = dict(seated, feet=crossed_feet, free_legs=("r",),
               angles={"rfemur_rx": -125, "rfemur_rz": 2, "rtibia_rx": 100, "lfemur_rx": -88,
                       "ltibia_rx": 85})
    prims.append(("legs_crossed_r_over_l", [
        seated, mid, cross, dict(cross, hands={"r": ("world", p((0.42, 0.0, 0.8), 0.015), None),
                                               "l": ("world", p((0.38, 0.1, 0.72), 0.015), None)}),
        dict(cross, spine=(a(-8), 0, a(15)), tilt=(0, a(-10), 0)), mid, seated],
        v.frames([8, 8, 9, 9, 8, 8])))

    post = ("world", p((-0.12, -0.26, 0.92), 0.015), None, (-0.2, -0.22, 0.935))
    prims.append(("hand_on_backrest", [
        seated, dict(seated, spine=(a(0), 0, a(-25)),
                     hands={"r": ("shoulder", (-0.1, -0.3, -0.3), None), "l": thigh_l}),
        dict(seated, spine=(a(-3), a(-5), a(-35)), neck=(0, 0, a(-35)), spine_ik=True,
             hands={"r": post, "l": thigh_l}),
        dict(seated, spine=(a(-5), a(-5), a(-20)), hands={"r": post, "l": thigh_l}),
        seated], v.frames([9, 9, 9, 9])))

    for dname, tgt in {"front": (0.62, -0.2, 1.05), "up": (0.1, -0.25, 1.75),
                       "side": (0.0, -0.75, 0.95), "floor": (0.25, -0.42, 0.12),
                       "across": (0.4, 0.5, 0.9)}.items():
        reach = ("world", p(tgt, 0.03), None)
        prims.append((f"seated_reach_{dname}", [
            seated, dict(seated, hands={"r": reach, "l": thigh_l}, spine_ik=True,
                         spine=(a(10), 0, 0)), seated], v.frames([11, 11])))

    between = ("world", p((0.26, 0.0, 0.5), 0.015), None)
    outside = ("world", p((0.02, -0.27, 0.5), 0.015), None)
    prims.append(("seated_hand_between_vs_outside", [
        seated,
        dict(seated, hands={"r": between, "l": thigh_l}, spine_ik=True, spine=(a(20), 0, 0)),
        seated,
        dict(seated, hands={"r": outside, "l": thigh_l}, spine_ik=True, spine=(a(5), a(10), 0)),
        seated], v.frames([10, 10, 10, 10])))

    cross_arms = {"r": ("thorax", p((0.235, 0.08, -0.05), 0.01), (0.16, -0.21, -0.10)),
                  "l": ("thorax", p((0.165, -0.07, -0.04), 0.01), (0.10, 0.21, -0.10))}
    prims.append(("seated_arms_crossed", [seated, dict(seated, hands=cross_arms),
                                          dict(seated, hands=cross_arms, tilt=(0, a(-10), 0),
                                               spine=(a(-5), 0, a(10))), seated],
                  v.frames([10, 10, 10])))
    return prims
