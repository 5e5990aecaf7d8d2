"""The humanoid model file: generated, anthropometric bounds, adjacency-only exclusions."""

import importlib.util
import re

import mujoco
import numpy as np
import pytest
from conftest import REPO


def _builder():
    spec = importlib.util.spec_from_file_location("build_humanoid", REPO / "tools" / "build_humanoid.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_capsule_radii_within_70_to_100_percent_of_real(character):
    b = _builder()
    m = character.model
    seen = 0
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            continue
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        key = name.split("_", 1)[1]
        real = b.REAL_RADIUS[key]
        assert 0.7 * real <= m.geom_size[g, 0] <= 1.0 * real, (name, m.geom_size[g, 0], real)
        seen += 1
    assert seen >= 12


def test_torso_ellipsoids_within_70_to_100_percent_of_real(character):
    b = _builder()
    m = character.model
    geoms = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g).split("_", 1)[1]: g
             for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_ELLIPSOID}
    assert set(geoms) == set(b.TORSO_REAL)
    for name, (depth, breadth) in b.TORSO_REAL.items():
        size = m.geom_size[geoms[name]]
        for k, real in ((0, depth), (1, breadth)):
            if real is not None:
                assert 0.7 * real <= size[k] <= 1.0 * real, (name, k, size[k], real)


def test_foot_boxes_keep_breadth_across_and_height_up(character):
    """Each foot is a heel box and a forefoot box with the documented breadth across the
    foot and height up from the sole (MuJoCo's fromto for a box would give both the first
    size: a 72 mm tall foot)."""
    b = _builder()
    m = character.model
    for side in "lr":
        for geom, (breadth, height) in ((f"{side}foot_heel", b.HEEL), (f"{side}foot_foot", b.FOOT)):
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, geom)
            assert g >= 0, geom
            np.testing.assert_allclose(m.geom_size[g, 1:], (breadth, height), atol=1e-4)
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, m.geom_quat[g])  # in the foot's (world-aligned) frame
            rot = rot.reshape(3, 3)
            assert abs(rot[2, 1]) < 1e-3 and rot[2, 2] > 0.99, (geom, rot)  # y across, z up


def test_model_file_documents_its_radii():
    text = (REPO / "models" / "humanoid.xml").read_text()
    ratios = [int(x) for x in re.findall(r"= (\d+)% of real", text)]
    assert ratios and all(70 <= r <= 100 for r in ratios)
    assert "ANSUR" in text


def test_generated_model_is_current(cmu_dir):
    assert _builder().build(cmu_dir / "asfamc") == (REPO / "models" / "humanoid.xml").read_text()


def test_only_adjacent_parts_are_excluded(character):
    m = character.model
    parent = {b: int(m.body_parentid[b]) for b in range(1, m.nbody)}

    def hops(a, b):  # tree distance between two bodies
        def chain(x):
            out = [x]
            while x in parent and parent[x] > 0:
                x = parent[x]
                out.append(x)
            return out
        ca, cb = chain(a), chain(b)
        common = next(x for x in ca if x in cb)
        return ca.index(common) + cb.index(common)

    assert m.nexclude > 0
    for e in range(m.nexclude):
        signature = int(m.exclude_signature[e])
        a, b = signature >> 16, signature & 0xFFFF
        assert hops(a, b) <= 3, (a, b)


def test_hands_and_thighs_are_not_excluded(character):
    m = character.model
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b): b for b in range(m.nbody)}
    excluded = {int(s) for s in m.exclude_signature}
    for a, b in [("lhand", "lfemur"), ("rhand", "rfemur"), ("lradius", "upperback"),
                 ("lfemur", "rfemur"), ("lhand", "rhand")]:
        i, j = sorted((names[a], names[b]))
        assert (i << 16) + j not in excluded


@pytest.mark.parametrize("bone", ["lfemur", "ltibia", "lhumerus", "lradius", "head"])
def test_hinge_axes_are_the_asf_axis_frames(character, cmu_dir, bone):
    from topoik_robot.motions.asf import read_asf

    b = _builder()
    sk = read_asf(cmu_dir / "asfamc" / "13" / "13.asf")
    c = b.U @ sk.axis_matrix(bone)
    for k, dof in enumerate(("rx", "ry", "rz")):
        name = f"{bone}_{dof}"
        if name in character.joint_names:
            j = character.model.joint(name).id
            np.testing.assert_allclose(character.model.jnt_axis[j], c[:, k], atol=1e-3)
