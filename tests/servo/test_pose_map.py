"""Geometric retargeting: bone geometry -> anatomical channels -> servo joint angles."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import angle_between_deg
from hypothesis import given, settings
from hypothesis import strategies as st

from topoik_robot.rotations import rot_x, rot_y, rot_z
from topoik_robot.servo import ServoHumanoid, ServoMap
from topoik_robot.servo.channels import CHANNEL_INDEX, CHANNELS
from topoik_robot.servo.pose_map import (
    Retargeter,
    arm_directions,
    solve_arm,
    solve_head,
    solve_leg,
)

SMAP = ServoMap.load()
ROBOT = ServoHumanoid()
DOWN = np.array([0.0, 0.0, -1.0])
angle = st.floats(-1.4, 1.4)


def leg_geometry(psi, phi, theta, knee, beta, gamma):
    """Thigh, shin and foot frame of the canonical leg chain Rz Rx Ry | Ry | Ry Rx."""
    R = rot_z(psi) @ rot_x(phi) @ rot_y(theta)
    S = R @ rot_y(knee)
    return R @ DOWN, S @ DOWN, S @ rot_y(beta) @ rot_x(gamma)


# ---------------------------------------------------------------------- solvers
@given(st.floats(-1.5, 1.5), st.floats(-3.0, 3.0), st.floats(-2.8, 2.8), st.sampled_from("rl"))
@settings(max_examples=300, deadline=None)
def test_arm_round_trip(pitch, roll, elbow, side):
    """An arm the OP3 chain can make is reproduced exactly (both bones)."""
    u, f = arm_directions(pitch, roll, elbow, side)
    p, r, e = solve_arm(u, f, side)
    assert abs(p) <= math.pi / 2 + 1e-9
    u2, f2 = arm_directions(p, r, e, side)
    assert angle_between_deg(u2, u) < 1e-4 and angle_between_deg(f2, f) < 1e-4


def test_forearm_swung_forward_tilts_the_arm_instead_of_folding_it_inward():
    """A human elbow bent 90 deg forward (hanging upper arm): the OP3 elbow, which bends in
    the roll plane, stays nearly straight and the arm points forward-down."""
    for side in "rl":
        p, r, e = solve_arm(DOWN, np.array([1.0, 0.0, 0.0]), side)
        assert 40 < math.degrees(p) < 65 and abs(math.degrees(e)) < 1.0
        assert abs(math.degrees(r)) < 1.0


@given(angle, st.floats(-1.2, 1.2), st.floats(-2.5, 1.2), st.floats(0.06, 2.5),
       angle, angle, st.sampled_from("rl"))
@settings(max_examples=300, deadline=None)
def test_leg_round_trip(psi, phi, theta, knee, beta, gamma, side):
    k = -1.0 if side == "r" else 1.0
    t, s, F = leg_geometry(psi, phi, theta, knee, beta, gamma)
    got = solve_leg(t, s, F, side)
    want = (k * psi, k * phi, -theta, knee, -beta, k * gamma)
    assert np.allclose(got, want, atol=1e-6)


def test_straight_leg_takes_yaw_from_the_foot():
    t, s, F = leg_geometry(0.4, 0.1, 0.2, 0.0, 0.3, 0.0)
    yaw, roll, pitch, knee, ank_p, ank_r = solve_leg(t, s, F, "l")
    assert (yaw, roll, pitch, knee, ank_p) == pytest.approx((0.4, 0.1, -0.2, 0.0, -0.3))
    # a slightly hyperextended knee is not a leg turned backwards
    t, s, F = leg_geometry(0.0, 0.0, 0.0, -0.1, 0.0, 0.0)
    assert solve_leg(t, s, F, "r")[:4] == pytest.approx((0.0, 0.0, 0.0, -0.1), abs=1e-9)


def test_head_round_trip():
    h = rot_z(0.7) @ rot_y(-0.3) @ np.array([1.0, 0.0, 0.0])
    assert solve_head(h) == pytest.approx((0.7, 0.3))


# ---------------------------------------------------------------------- map + robot model
def robot_frames(angles: np.ndarray) -> dict[str, np.ndarray]:
    q = ROBOT.qpos_from_map(SMAP, angles)
    d = ROBOT.kinematics(q)
    def R(name):
        return d.xmat[mujoco.mj_name2id(ROBOT.model, mujoco.mjtObj.mjOBJ_BODY, name)].reshape(3, 3)
    root = R("body_link")
    out = {k: v for k, v in ROBOT.bone_directions(q).items()}
    for s in "rl":
        out[f"{s}foot"] = root.T @ R(f"{s}_ank_roll_link")
        fore = (d.xpos[mujoco.mj_name2id(ROBOT.model, mujoco.mjtObj.mjOBJ_BODY, f"{s}_el_link")])
        out[f"{s}elbow_pos"] = fore
    out["head"] = root.T @ R("head_tilt_link")
    return out


@given(st.lists(angle, min_size=16, max_size=16), st.lists(st.floats(0.1, 1.5), min_size=4,
                                                             max_size=4))
@settings(max_examples=150, deadline=None)
def test_op3_map_signs_and_mjcf_axes_reproduce_synthetic_geometry(a, bends):
    """Synthetic bone directions -> channels -> op3.toml -> servo_humanoid.xml FK: the same."""
    ch = np.zeros(len(CHANNELS))
    want = {}
    for i, s in enumerate("rl"):
        u, f = arm_directions(a[3 * i], 0.8 * abs(a[3 * i + 1]), bends[i], s)
        ch[CHANNEL_INDEX[f"{s}shoulder.pitch"]:CHANNEL_INDEX[f"{s}shoulder.pitch"] + 3] = \
            solve_arm(u, f, s)
        t, sh, F = leg_geometry(a[6 + 4 * i] * 0.5, a[7 + 4 * i] * 0.5, a[8 + 4 * i] * 0.85,
                                bends[2 + i], a[9 + 4 * i], a[6] * 0.5)
        j = CHANNEL_INDEX[f"{s}hip.yaw"]
        ch[j:j + 6] = solve_leg(t, sh, F, s)
        want[f"{s}upper"], want[f"{s}thigh"], want[f"{s}shin"], want[f"{s}foot"] = u, t, sh, F
    h = rot_z(a[14]) @ rot_y(-0.5 * a[15]) @ np.array([1.0, 0.0, 0.0])
    ch[CHANNEL_INDEX["head.pan"]:] = solve_head(h)
    angles = SMAP.angles_from_channels(ch)
    assert np.array_equal(SMAP.clamp(angles), angles)  # all inside the OP3 ranges
    got = robot_frames(angles)
    for s in "rl":
        for bone in ("upper", "thigh", "shin"):
            # 0.1 deg: the URDF's 0.1 mm offsets (e.g. r_el at z -0.0001)
            assert angle_between_deg(got[f"{s}{bone}"], want[f"{s}{bone}"]) < 0.1, (s, bone)
        assert np.allclose(got[f"{s}foot"], want[f"{s}foot"], atol=1e-6)
    assert angle_between_deg(got["head"][:, 0], h) < 1e-3


def test_elbow_bends_toward_the_midline_on_both_sides():
    ch = dict.fromkeys(CHANNELS, 0.0)
    ch["relbow.flex"] = ch["lelbow.flex"] = 1.0
    q = ROBOT.qpos_from_map(SMAP, SMAP.angles_from_channels(ch))
    d = ROBOT.kinematics(q)
    def y_of(body):
        return d.xpos[mujoco.mj_name2id(ROBOT.model, mujoco.mjtObj.mjOBJ_BODY, body)][1]
    wrist = {}
    for s in "rl":
        g = mujoco.mj_name2id(ROBOT.model, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_forearm")
        wrist[s] = d.geom_xpos[g][1] - y_of(f"{s}_el_link")
    assert wrist["r"] > 0.01 and wrist["l"] < -0.01




# ---------------------------------------------------------------------- project humanoid

CHAINS = {"rupper": ("rshoulder.pitch", "rshoulder.roll"),
          "lupper": ("lshoulder.pitch", "lshoulder.roll"),
          "rthigh": ("rhip.yaw", "rhip.roll", "rhip.pitch"),
          "lthigh": ("lhip.yaw", "lhip.roll", "lhip.pitch"),
          "rshin": ("rhip.yaw", "rhip.roll", "rhip.pitch", "rknee.flex"),
          "lshin": ("lhip.yaw", "lhip.roll", "lhip.pitch", "lknee.flex")}


def test_humanoid_poses_retarget_to_matching_servo_directions():
    from topoik_robot import character
    ch = character.Character()
    rt = Retargeter(ch)
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(150):
        q = ch.default_pose()
        lo, hi = ch.ranges[:, 0], ch.ranges[:, 1]
        q[ch.hinge_qpos] = lo + (hi - lo) * rng.uniform(0.1, 0.9, size=lo.size)
        w = rng.normal(size=4)
        q[3:7] = w / np.linalg.norm(w)  # any root orientation: frames are relative
        channels = rt.channels_of(q)
        raw = SMAP.angles_from_channels(channels)
        angles = SMAP.clamp(raw)
        inside = {SMAP.servos[i].source for i in np.flatnonzero(raw == angles)}
        got = ROBOT.bone_directions(ROBOT.qpos_from_map(SMAP, angles))
        g = rt.geometry(q)
        src = {f"{s}{b}": getattr(g, b)[s] for s in "rl" for b in ("upper", "thigh", "shin")}
        for s in "rl":  # arms: the human bone projected into the fitted arm plane
            normal = rot_y(-channels[CHANNELS.index(f"{s}shoulder.pitch")]) @ (1.0, 0.0, 0.0)
            u = src[f"{s}upper"] / np.linalg.norm(src[f"{s}upper"])
            src[f"{s}upper"] = u - (u @ normal) * normal
        for bone, needs in CHAINS.items():
            if set(needs) <= inside and np.linalg.norm(src[bone]) > 0.2:  # OP3 ranges allow
                assert angle_between_deg(got[bone], src[bone]) < 3.0, bone
                checked += 1
    assert checked > 300


def test_standing_pose_retargets_near_the_robot_zero_pose():
    from topoik_robot import character
    ch = character.Character()
    rt = Retargeter(ch)
    c = dict(zip(CHANNELS, np.degrees(rt.channels_of(ch.standing_pose())), strict=True))
    for s in "rl":
        assert abs(c[f"{s}hip.pitch"]) < 15 and abs(c[f"{s}knee.flex"]) < 15
        assert abs(c[f"{s}shoulder.pitch"]) < 25 and 0 < c[f"{s}shoulder.roll"] < 13
        assert abs(c[f"{s}elbow.flex"]) < 10  # the human's forward bend is not folded inward
        assert abs(c[f"{s}ankle.roll"] + c[f"{s}hip.roll"]) < 1  # soles level
    assert abs(c["head.pan"]) < 5 and abs(c["head.tilt"]) < 15
    # mirror symmetric pose -> mirror symmetric channels
    for name in ("shoulder.pitch", "shoulder.roll", "elbow.flex", "hip.roll", "knee.flex"):
        assert c[f"r{name}"] == pytest.approx(c[f"l{name}"], abs=1.0)


def test_standing_pose_ticks_hang_the_arms_and_keep_the_feet_flat():
    """sho_roll ticks within 150 of hanging (1024 / 3072), ankle roll within 3 deg of
    flat, and the pose free of self-contact on the servo model."""
    from topoik_robot import character
    ch = character.Character()
    angles = Retargeter(ch).servo_angles(SMAP, ch.standing_pose())
    ticks = dict(zip(SMAP.joint_names, SMAP.to_ticks(angles), strict=True))
    assert abs(ticks["r_sho_roll"] - 1024) < 150 and abs(ticks["l_sho_roll"] - 3072) < 150
    deg = dict(zip(SMAP.joint_names, np.degrees(angles), strict=True))
    assert abs(deg["r_ank_roll"]) < 3 and abs(deg["l_ank_roll"]) < 3
    assert ROBOT.penetrations(ROBOT.qpos_from_map(SMAP, angles), tolerance=0.0) == []
    d = ROBOT.kinematics(ROBOT.qpos_from_map(SMAP, angles))
    for s in "rl":  # the sole is level in the robot's frame
        R = d.xmat[mujoco.mj_name2id(ROBOT.model, mujoco.mjtObj.mjOBJ_BODY,
                                     f"{s}_ank_roll_link")].reshape(3, 3)
        assert abs(math.degrees(math.asin(R[2, 1]))) < 3


def test_motion_channels_are_continuous():
    from topoik_robot import character
    ch = character.Character()
    rt = Retargeter(ch)
    q0 = ch.standing_pose()
    motion = np.repeat(q0[None], 40, axis=0)
    i = ch.hinge_qpos[ch.joint_index("rhumerus_rz")]
    motion[:, i] += np.linspace(0.0, 1.5, 40)
    c = rt.motion_channels(motion)
    assert c.shape == (40, len(CHANNELS))
    assert np.max(np.abs(np.diff(c, axis=0))) < 0.2
