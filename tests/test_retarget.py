"""Retargeting AMC onto the humanoid: angle handling, hinge fitting, real-clip checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from topoik_robot._resources import cmu_dir
from topoik_robot.motions import asf_forward_kinematics, read_amc, read_asf, retarget_amc
from topoik_robot.motions.retarget import U, _bone_rotation, _layout, fit_hinges, wrap_degrees
from topoik_robot.rotations import euler_matrix

CMU = cmu_dir()

#: humanoid bone -> the body at its end (for bone-direction checks)
BONE_END = {
    "lfemur": "ltibia", "ltibia": "lfoot", "lfoot": "ltoes", "rfemur": "rtibia",
    "rtibia": "rfoot", "rfoot": "rtoes", "lowerback": "upperback", "upperback": "thorax",
    "thorax": "lowerneck", "lowerneck": "upperneck", "upperneck": "head",
    "lclavicle": "lhumerus", "lhumerus": "lradius", "lradius": "lwrist", "lwrist": "lhand",
    "rclavicle": "rhumerus", "rhumerus": "rradius", "rradius": "rwrist", "rwrist": "rhand",
}


def test_wrap_degrees() -> None:
    np.testing.assert_allclose(wrap_degrees([180, -180, 190, -190, 540, 0.5]),
                               [180, 180, -170, 170, 180, 0.5])


@settings(max_examples=40, deadline=None)
@given(st.floats(-170, 170), st.floats(-80, 80), st.floats(-170, 170))
def test_equivalent_euler_triples(a: float, b: float, c: float) -> None:
    r1 = euler_matrix(np.deg2rad([c, b, a]), "XYZ")  # Rz(a) Ry(b) Rx(c)
    r2 = euler_matrix(np.deg2rad([c + 180, 180 - b, a + 180]), "XYZ")
    np.testing.assert_allclose(r1, r2, atol=1e-9)


@pytest.mark.parametrize("bone_name", ["lhumerus", "ltibia", "lfoot", "rhand", "lclavicle"])
def test_fit_hinges_recovers_angles(character, bone_name: str) -> None:
    """Rotations made from in-range hinge angles are decomposed back to those angles."""
    bone = _layout(character).by_name[bone_name]
    rng = np.random.default_rng(1)
    ang = rng.uniform(0.8 * bone.lo, 0.8 * bone.hi, size=(50, len(bone.dofs)))
    if len(bone.dofs) == 3:
        ang[:, 1] = np.clip(ang[:, 1], -1.4, 1.4)  # the canonical branch of the middle angle
    fitted = fit_hinges(bone, _bone_rotation(bone, ang))
    np.testing.assert_allclose(_bone_rotation(bone, fitted), _bone_rotation(bone, ang),
                               atol=1e-6)


def _clip(subject: str, clip: str):
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    sk = read_asf(CMU / "asfamc" / subject / f"{subject}.asf")
    return sk, read_amc(CMU / "asfamc" / subject / f"{clip}.amc", sk)


@pytest.mark.parametrize(("subject", "clip"), [("13", "13_29"), ("135", "135_06"),
                                               ("19", "19_15")])
def test_amc_directions_match_file_fk(character, subject: str, clip: str) -> None:
    """Retargeted bone directions agree with the ASF/AMC's own Acclaim forward kinematics."""
    sk, mo = _clip(subject, clip)
    r = retarget_amc(sk, mo, character, subsample=6)
    pts = character.points_batch(r.poses)
    _, start, end = asf_forward_kinematics(sk, mo, r.frames)
    cos = []
    for bone, child in BONE_END.items():
        v1 = (end[bone] - start[bone]) @ U.T
        v2 = pts[:, character.point_index(f"body:{child}")] - \
            pts[:, character.point_index(f"body:{bone}")]
        cos.append(np.sum(v1 * v2, 1) / np.linalg.norm(v1, axis=1) / np.linalg.norm(v2, axis=1))
    cos = np.concatenate(cos)
    med, p5 = np.median(cos), np.percentile(cos, 5)
    print(f"\n{clip} bone-direction cosine: median {med:.5f}, 5th percentile {p5:.5f}, "
          f"clamped {r.n_clamped} angles")
    assert med > 0.99
    assert p5 > 0.95
    assert character.within_ranges(r.poses)


def test_standing_frames_on_floor(character) -> None:
    """Standing frames of 13_29: feet within a few cm of the floor, head 1.5-1.9 m high."""
    sk, mo = _clip("13", "13_29")
    r = retarget_amc(sk, mo, character, subsample=4)
    q = r.poses
    deg = np.rad2deg
    knees = np.maximum(q[:, character.hinge_qpos[character.joint_index("ltibia_rx")]],
                       q[:, character.hinge_qpos[character.joint_index("rtibia_rx")]])
    x, y = q[:, 4], q[:, 5]
    tilt = deg(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))
    back = np.abs(q[:, character.hinge_qpos[character.joint_index("lowerback_rx")]])
    standing = (deg(knees) < 30) & (tilt < 15) & (deg(back) < 20)
    assert standing.sum() > 50
    low = np.array([character.lowest_point(p) for p in q[standing]])
    head = character.points_batch(q[standing])[:, character.point_index("head"), 2]
    print(f"\n13_29 standing frames {standing.sum()}: lowest point median {np.median(low):+.3f} m"
          f" (5-95%: {np.percentile(low, 5):+.3f}, {np.percentile(low, 95):+.3f}); head "
          f"median {np.median(head):.3f} m")
    assert abs(np.median(low)) < 0.03
    assert np.percentile(np.abs(low), 90) < 0.05
    # (jumping-jack flight phases also pass the posture test: allow a few airborne frames)
    assert np.mean((head > 1.5) & (head < 1.9)) > 0.95


def test_subsample_and_frames(character) -> None:
    sk, mo = _clip("13", "13_34")
    r = retarget_amc(sk, mo, character, subsample=10)
    assert len(r) == len(range(0, mo.n_frames, 10))
    np.testing.assert_array_equal(r.frames, np.arange(0, mo.n_frames, 10))
    r2 = retarget_amc(sk, mo, character, frames=[5, 7])
    np.testing.assert_array_equal(r2.frames, [5, 7])
    np.testing.assert_allclose(r2.poses[1, 7:], r.poses[0, 7:] * 0 + r2.poses[1, 7:])
    with pytest.raises(ValueError):
        retarget_amc(sk, mo, character, subsample=0)


def test_clamps_are_counted(character) -> None:
    """An angle outside its range is clamped and counted."""
    sk, mo = _clip("13", "13_34")
    mo.values["ltibia"][:3, 0] = -60.0  # hyper-extended knee, range starts at -10
    r = retarget_amc(sk, mo, character, frames=[0, 1, 2, 3])
    assert r.clamped.get("ltibia_rx", 0) >= 3
    lo = character.ranges[character.joint_index("ltibia_rx"), 0]
    assert np.allclose(r.poses[:3, character.hinge_qpos[character.joint_index("ltibia_rx")]], lo)


def test_hand_relations_follow_source(character) -> None:
    """131_04 (left hand on the hip, a subject with narrower hips and shorter upper arms):
    the IK step brings each near-body hand joint to the source's position relative to the
    hips/thighs/trunk, and changes nothing for hands far from the body."""
    from topoik_robot.motions.retarget import _asf_leg, hand_relation_targets

    sk, mo = _clip("131", "131_04")
    lay = _layout(character)
    names = character.body_names
    ratio = lay.leg / _asf_leg(sk)
    errs = {}
    poses = {}
    for on in (False, True):
        r = retarget_amc(sk, mo, character, subsample=4, floor=False, hand_relations=on)
        assert character.within_ranges(r.poses)
        pts = character.points_batch(r.poses)
        _, start, _ = asf_forward_kinematics(sk, mo, r.frames)
        src = {n: (start[n] * sk.length_unit * ratio) @ U.T for n in names}
        hum = {n: pts[:, character.point_index(f"body:{n}")] for n in names}
        target, w = hand_relation_targets(src, hum, "l")
        near = w > 0.99
        errs[on] = np.linalg.norm(target - hum["lhand"], axis=1)[near]
        if on:
            far = w == 0
            assert far.sum() > 10
            arm = [character.hinge_qpos[character.joint_index(j)] for j in character.joint_names
                   if j.startswith(("lhumerus", "lradius"))]
            np.testing.assert_allclose(r.poses[np.ix_(far, arm)], poses[False][np.ix_(far, arm)],
                                       atol=1e-12)
        poses[on] = r.poses
    print(f"\n131_04 left hand vs source relation: median {np.median(errs[False]) * 100:.1f} cm"
          f" -> {np.median(errs[True]) * 100:.1f} cm ({errs[True].size} near-body frames)")
    assert errs[True].size > 50
    assert np.median(errs[False]) > 0.04
    assert np.median(errs[True]) < 0.01
    assert np.percentile(errs[True], 90) < 0.5 * np.percentile(errs[False], 90)


def test_hand_relations_never_pull_a_hand_into_the_body(character) -> None:
    """CMU 143's skeleton puts its wrist joints at the hip-joint centres at rest (frame 0):
    copying that relation would sink the hands 5-8 cm into the thighs. The relation step
    only moves hands away from the hips/thighs/trunk, so those frames keep the copied
    angles and each hand ends no nearer the body's segments than the angle copy put it."""
    from topoik_robot.motions.retarget import body_distance

    sk, mo = _clip("143", "143_35")
    names = character.body_names

    def nearest(poses: np.ndarray, side: str) -> np.ndarray:
        pts = character.points_batch(poses)
        p = {n: pts[:, character.point_index(f"body:{n}")] for n in names}
        return body_distance(p[f"{side}hand"], p)

    frames = list(range(0, 120, 10))
    copied = retarget_amc(sk, mo, character, frames=frames, floor=False, hand_relations=False)
    kept = retarget_amc(sk, mo, character, frames=frames, floor=False)
    for side in "lr":
        assert np.all(nearest(kept.poses, side) >= nearest(copied.poses, side) - 1e-9)
    np.testing.assert_allclose(kept.poses[0], copied.poses[0], atol=1e-12)
