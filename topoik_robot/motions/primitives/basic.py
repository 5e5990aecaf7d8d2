"""Primitives of the ``basic`` library: standing, with the arms and legs in every
topology the body curves can take (crossed either way, on the hips, the head, behind the
back, hugging, reaching, bending, squatting, legs crossing, a knee lift)."""

from __future__ import annotations

import numpy as np

from ..authoring import HANG, KeyAuthor, Primitive, Variation, mirror_target


def basic_primitives(v: Variation, ctx: KeyAuthor) -> list[Primitive]:
    a, p = v.a, v.p
    H = v.target
    hang_r, hang_l = HANG, mirror_target(HANG)
    neutral = {"hands": {"r": H(hang_r, 0.01), "l": H(hang_l, 0.01)}, "spine": (a(2), a(0), a(0))}
    prims: list[Primitive] = []

    # standing, swaying
    prims.append(("stand_sway", [
        neutral,
        {"spine": (a(5), a(4), a(8)), "neck": (a(8), a(-5), a(15)),
         "hands": {"r": H(hang_r), "l": H(hang_l)}},
        {"spine": (a(-4), a(-5), a(-10)), "neck": (a(-5), a(5), a(-20)),
         "hands": {"r": H(("shoulder", (0.12, -0.06, -0.54))), "l": H(hang_l)}},
        neutral], v.frames([10, 10, 10])))

    # arms crossed, right forearm over (in front of) the left
    ready = {"r": H(("thorax", (0.34, -0.06, -0.14), (0.12, -0.25, -0.2))),
             "l": H(("thorax", (0.26, 0.02, -0.17), (0.08, 0.25, -0.2)))}
    crossed = {"r": H(("thorax", (0.235, 0.08, -0.05), (0.16, -0.21, -0.10)), 0.012),
               "l": H(("thorax", (0.165, -0.07, -0.04), (0.10, 0.21, -0.10)), 0.012)}
    tight = {"r": H(("thorax", (0.22, 0.13, 0.0), (0.17, -0.19, -0.08),
                     (0.19, 0.21, 0.03)), 0.01),
             "l": H(("thorax", (0.155, -0.12, 0.0), (0.11, 0.21, -0.09),
                     (0.13, -0.2, 0.02)), 0.01)}
    prims.append(("arms_cross_r_over_l", [
        neutral, {"hands": ready}, {"hands": crossed, "neck": (a(5), 0, a(10))},
        {"hands": tight, "spine": (a(4), a(3), a(-8))}, {"hands": crossed}, {"hands": ready},
        neutral], v.frames([8, 7, 8, 8, 7, 8])))

    # hands on hips
    hip_r = ("thorax", (0.0, -0.21, -0.21), (-0.1, -0.38, -0.06), (0.07, -0.17, -0.27))
    prims.append(("hands_on_hips", [
        neutral,
        {"hands": {"r": H(hip_r, 0.012), "l": H(mirror_target(hip_r), 0.012)}},
        {"hands": {"r": H(hip_r, 0.012), "l": H(mirror_target(hip_r), 0.012)},
         "spine": (a(-5), a(8), a(20)), "neck": (0, 0, a(-20))},
        {"hands": {"r": H(hip_r, 0.012), "l": H(hang_l)}, "spine": (a(10), a(-6), a(-10))},
        neutral], v.frames([9, 9, 9, 9])))

    # hands on (and behind) the head
    out_r = ("thorax", (0.1, -0.5, 0.25), (0.0, -0.4, 0.05))
    top_r = ("thorax", (0.0, -0.12, 0.49), (0.0, -0.37, 0.34), (0.03, -0.04, 0.52))
    back_r = ("thorax", (-0.13, -0.09, 0.38), (0.06, -0.33, 0.36), (-0.14, 0.0, 0.4))
    prims.append(("hands_on_head", [
        neutral, {"hands": {"r": H(out_r), "l": H(mirror_target(out_r))}},
        {"hands": {"r": H(top_r, 0.01), "l": H(mirror_target(top_r), 0.01)}},
        {"hands": {"r": H(back_r, 0.01), "l": H(mirror_target(back_r), 0.01)},
         "spine": (a(-8), a(0), a(15))},
        {"hands": {"r": H(top_r, 0.01), "l": H(hang_l)}, "spine": (a(3), a(8), 0)},
        {"hands": {"r": H(out_r), "l": H(hang_l)}}, neutral], v.frames([8, 8, 9, 9, 8, 8])))

    # hands behind the back; one behind, one in front
    bb_r = ("thorax", (-0.2, -0.03, -0.24), (-0.15, -0.3, -0.08), (-0.2, 0.05, -0.28))
    via_r = ("thorax", (-0.15, -0.32, -0.38), (-0.08, -0.25, -0.1))
    prims.append(("hands_behind_back", [
        neutral, {"hands": {"r": H(via_r), "l": H(mirror_target(via_r))}},
        {"hands": {"r": H(bb_r, 0.01), "l": H(mirror_target(bb_r), 0.01)}},
        {"hands": {"r": H(bb_r, 0.01), "l": H(mirror_target(bb_r), 0.01)},
         "spine": (a(15), 0, a(-15)), "neck": (a(20), 0, 0)},
        {"hands": {"r": H(via_r), "l": H(mirror_target(via_r))}}, neutral],
        v.frames([8, 8, 9, 9, 8])))
    front_l = ("thorax", (0.2, 0.05, -0.22), (0.02, 0.24, -0.2), (0.21, -0.04, -0.25))
    back_to_l = ("thorax", (-0.2, 0.08, -0.2), (-0.16, -0.28, -0.08), (-0.19, 0.16, -0.22))
    prims.append(("right_behind_left_front", [
        neutral, {"hands": {"r": H(via_r), "l": H(hang_l)}},
        {"hands": {"r": H(back_to_l, 0.01), "l": H(front_l)}},
        {"hands": {"r": H(back_to_l, 0.01), "l": H(front_l)}, "spine": (a(8), a(5), a(12))},
        {"hands": {"r": H(via_r), "l": H(hang_l)}}, neutral], v.frames([8, 8, 9, 9, 8])))

    # right hand to the left hip: in front of vs behind the torso
    fr_hip = ("thorax", (0.16, 0.1, -0.24), (0.12, -0.22, -0.15), (0.13, 0.19, -0.27))
    bk_hip = ("thorax", (-0.17, 0.12, -0.22), (-0.15, -0.27, -0.1), (-0.15, 0.21, -0.25))
    prims.append(("right_hand_left_hip_front", [
        neutral, {"hands": {"r": H(fr_hip, 0.01), "l": H(hang_l)}, "spine": (a(5), 0, a(15))},
        {"hands": {"r": H(fr_hip, 0.01), "l": H(("shoulder", (0.0, 0.25, -0.5)))},
         "spine": (a(5), a(-5), a(25))}, neutral], v.frames([10, 9, 10])))
    prims.append(("right_hand_left_hip_back", [
        neutral, {"hands": {"r": H(via_r), "l": H(hang_l)}},
        {"hands": {"r": H(bk_hip, 0.01), "l": H(hang_l)}, "spine": (0, 0, a(-15))},
        {"hands": {"r": H(bk_hip, 0.01), "l": H(("shoulder", (0.15, 0.1, -0.5)))},
         "spine": (a(10), 0, a(-25))}, {"hands": {"r": H(via_r), "l": H(hang_l)}},
        neutral], v.frames([8, 8, 9, 8, 8])))

    # hugging self: hands to the opposite shoulders, right arm over the left
    hug_r = ("thorax", (0.19, 0.12, 0.1), (0.22, -0.17, -0.04), (0.12, 0.19, 0.17))
    hug_l = ("thorax", (0.12, -0.12, 0.06), (0.12, 0.2, -0.1), (0.06, -0.19, 0.12))
    prims.append(("hug_self_r_over_l", [
        neutral, {"hands": ready}, {"hands": {"r": H(hug_r, 0.01), "l": H(hug_l, 0.01)}},
        {"hands": {"r": H(hug_r, 0.01), "l": H(hug_l, 0.01)}, "spine": (a(15), 0, a(10))},
        {"hands": ready}, neutral], v.frames([8, 8, 9, 8, 8])))

    # scratching the back: over the shoulder, and up from below
    over = ("thorax", (-0.16, -0.02, 0.2), (0.02, -0.16, 0.47), (-0.17, 0.01, 0.11))
    under = ("thorax", (-0.17, 0.03, -0.06), (-0.13, -0.27, -0.18), (-0.16, 0.05, 0.03))
    prims.append(("scratch_back", [
        neutral, {"hands": {"r": H(out_r), "l": H(mirror_target(via_r))}},
        {"hands": {"r": H(over, 0.01), "l": H(mirror_target(under), 0.01)}},
        {"hands": {"r": H(over, 0.01), "l": H(mirror_target(under), 0.01)}, "spine": (a(10), a(5), 0)},
        {"hands": {"r": H(out_r), "l": H(mirror_target(via_r))}}, neutral],
        v.frames([8, 9, 9, 9, 8])))

    # reaching in every direction (right hand; mirrored for the left)
    dirs = {"front": (1, -0.15, 0.05), "front_up": (0.7, -0.1, 0.7), "up": (0.1, -0.15, 1),
            "side": (0.05, -1, 0.05), "side_up": (0.05, -0.7, 0.7), "back": (-0.6, -0.8, 0.05),
            "front_down": (0.6, -0.2, -0.8), "across": (0.6, 0.8, 0.1),
            "across_down": (0.55, 0.55, -0.6), "across_up": (0.6, 0.5, 0.6)}
    for dname, dvec in dirs.items():
        u = np.array(dvec, float)
        u /= np.linalg.norm(u)
        reach = ("shoulder", p(0.5 * u + [0.04, 0, 0], 0.03), None, p(0.6 * u + [0.04, 0, 0], 0.03))
        half = ("shoulder", 0.3 * u + [0.12, -0.04, -0.25], None)
        lean = (a(20 * max(u[0], 0) - 10 * max(-u[0], 0) + 25 * max(-u[2], 0)), a(-12 * u[1]),
                a(-15 * u[1] if u[0] > 0 else 20 * u[1]))
        prims.append((f"reach_{dname}", [
            neutral, {"hands": {"r": H(half), "l": H(hang_l)}},
            {"hands": {"r": reach, "l": H(("shoulder", (0.05, 0.1, -0.55)))}, "spine": lean,
             "spine_ik": True, "neck": (a(-10 * u[2]), 0, a(20 * u[1]))},
            {"hands": {"r": H(half), "l": H(hang_l)}}, neutral], v.frames([8, 9, 9, 8])))

    # bending forward, touching the shins and the floor
    bend1 = {"tilt": (0, a(30), 0), "spine": (a(25), 0, 0), "root": (p((-0.05, 0, 0), 0.01)
             + [0, 0, 0.99]), "hands": {"r": H(("shoulder", (0.12, 0.0, -0.55))),
                                        "l": H(("shoulder", (0.12, 0.0, -0.55)))}}
    # the legs start the IK near their answer (hips flexed with the pelvis, knees nearly
    # straight); from the tilt-compensated start one leg flipped to its joint limits
    bend2 = {"tilt": (0, a(55), 0), "spine": (a(40), 0, 0),
             "angles": {"rfemur_rx": -52, "lfemur_rx": -52, "rtibia_rx": 8, "ltibia_rx": 8},
             "root": (p((-0.12, 0, 0), 0.01)
             + [0, 0, 0.93]), "hands": {"r": ("world", p((0.32, -0.2, 0.22), 0.03), None),
                                        "l": ("world", p((0.32, 0.2, 0.22), 0.03), None)}}
    bend3 = dict(bend2, spine=(a(40), a(8), a(-25)),
                 hands={"r": ("world", p((0.35, 0.12, 0.2), 0.03), None),
                        "l": H(("shoulder", (-0.1, 0.2, -0.45)))})
    prims.append(("bend_forward", [neutral, bend1, bend2, bend3, bend2, bend1, neutral],
                  v.frames([8, 8, 8, 8, 8, 8])))

    # twisting with swinging arms
    tw = {"spine": (a(5), 0, a(40)), "neck": (0, 0, a(30)),
          "hands": {"r": H(("thorax", (0.3, 0.18, -0.2), (0.12, -0.12, -0.22))),
                    "l": H(("thorax", (-0.25, 0.3, -0.25), (-0.1, 0.3, -0.1)))}}
    tw2 = {"spine": (a(0), a(-5), a(-35)), "neck": (0, 0, a(-30)),
           "hands": {"r": H(("thorax", (-0.25, -0.32, -0.25), (-0.1, -0.3, -0.1))),
                     "l": H(("thorax", (0.3, -0.18, -0.2), (0.12, 0.12, -0.22)))}}
    prims.append(("twist", [neutral, tw, neutral, tw2, neutral], v.frames([10, 10, 10, 10])))

    # squatting, hands between vs outside the knees
    sq_ang = {"rfemur_rx": -95, "lfemur_rx": -95, "rtibia_rx": 120, "ltibia_rx": 120}
    half_ang = {"rfemur_rx": -50, "lfemur_rx": -50, "rtibia_rx": 70, "ltibia_rx": 70}
    arms_fwd = {"r": H(("shoulder", (0.52, 0.05, -0.1))), "l": H(("shoulder", (0.52, -0.05, -0.1)))}
    squat_half = {"root": p((-0.08, 0, 0.85), 0.01), "tilt": (0, a(25), 0), "angles": half_ang,
                  "spine": (a(10), 0, 0), "hands": arms_fwd}
    squat = {"root": p((-0.14, 0, 0.58), 0.01), "tilt": (0, a(35), 0), "angles": sq_ang,
             "spine": (a(15), 0, 0), "hands": arms_fwd}
    between = dict(squat, hands={"r": ("world", p((0.3, 0.0, 0.12), 0.02), None),
                                 "l": H(("shoulder", (0.3, 0.1, -0.35)))})
    outside = dict(squat, hands={"r": ("world", p((0.25, -0.33, 0.12), 0.02), None),
                                 "l": H(("shoulder", (0.3, 0.1, -0.35)))})
    prims.append(("squat", [neutral, squat_half, squat, between, squat, outside, squat_half,
                            neutral], v.frames([9, 9, 8, 8, 8, 9, 9])))

    # legs crossing: right foot in front of / behind the left
    pr, pl = ctx.planted["r"], ctx.planted["l"]
    cross_f = {"root": p((0.0, 0.03, 1.02), 0.005), "spine": (a(3), a(-3), 0),
               "feet": {"l": pl, "r": (pr[0] + [0.1, 0.26, 0], pr[1] + [0.08, 0.26, 0])}}
    cross_b = {"root": p((0.0, 0.03, 1.02), 0.005), "spine": (a(-2), a(-3), 0),
               "feet": {"l": pl, "r": (pr[0] + [-0.2, 0.3, 0], pr[1] + [-0.2, 0.28, 0])}}
    lift = {"root": (0.0, 0.04, 1.04), "feet": {"l": pl}, "free_legs": ("r",),
            "angles": {"rfemur_rx": a(-45), "rtibia_rx": a(60)},
            "hands": {"r": H(("shoulder", (0.1, -0.25, -0.45))), "l": H(hang_l)}}
    prims.append(("legs_cross_front", [
        neutral, lift, dict(cross_f, hands={"r": H(hang_r), "l": H(hang_l)}),
        dict(cross_f, hands=crossed),
        dict(cross_f, hands={"r": H(hip_r), "l": H(mirror_target(hip_r))}),
        lift, neutral], v.frames([9, 9, 8, 8, 9, 9])))
    prims.append(("legs_cross_behind", [
        neutral, dict(lift, angles={"rfemur_rx": a(-10), "rtibia_rx": a(70)}),
        dict(cross_b, hands={"r": H(hang_r), "l": H(hang_l)}),
        dict(cross_b, hands={"r": H(bb_r), "l": H(mirror_target(bb_r))}),
        neutral], v.frames([9, 9, 9, 10])))
    # knee lift and balance
    knee = {"root": (0.0, 0.04, 1.04), "feet": {"l": pl}, "free_legs": ("r",),
            "angles": {"rfemur_rx": a(-90), "rtibia_rx": a(95)},
            "hands": {"r": H(("shoulder", (0.0, -0.5, -0.15))),
                      "l": H(("shoulder", (0.0, 0.5, -0.15)))}}
    knee_hug = dict(knee, hands={"r": ("world", p((0.35, -0.1, 0.72), 0.02), None),
                                 "l": ("world", p((0.35, 0.06, 0.7), 0.02), None)})
    prims.append(("knee_lift", [neutral, knee, knee_hug, knee, neutral], v.frames([10, 9, 9, 10])))
    return prims
