"""Scenes and object curves: chair and ladder geometry, curve sites, contact audit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from topoik_robot.audit import ContactAudit
from topoik_robot.character import Character
from topoik_robot.curves import object_curves
from topoik_robot.scenes import scene_path


def _model(scene: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(scene_path(scene)))


def _geoms(m: mujoco.MjModel, body: str) -> list[int]:
    b = m.body(body).id
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == b]


def _aabb(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned bounds of a box or capsule geom."""
    pos, mat, size = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        half = np.abs(mat) @ size
    else:  # capsule: axis is local z
        half = np.abs(mat[:, 2]) * size[1] + size[0]
    return pos - half, pos + half


def _inside(m: mujoco.MjModel, d: mujoco.MjData, g: int, p: np.ndarray, tol: float) -> bool:
    """Is point p inside (or within tol of) a box/capsule geom?"""
    local = d.geom_xmat[g].reshape(3, 3).T @ (p - d.geom_xpos[g])
    size = m.geom_size[g]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        return bool(np.all(np.abs(local) <= size + tol))
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(local[2], -size[1], size[1])
        return bool(np.linalg.norm(local - [0, 0, z]) <= size[0] + tol)
    raise AssertionError("object geoms are boxes and capsules")


def _posed(kind: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = _model(kind)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


@pytest.fixture(scope="module")
def chair():
    return _posed("chair")


@pytest.fixture(scope="module")
def ladder():
    return _posed("ladder")


def test_scenes_share_one_floor_and_the_humanoid():
    char = Character()
    for scene in ("basic", "chair", "ladder"):
        m = _model(scene)
        assert m.nq == char.nq and m.nv == char.nv
        planes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
        assert len(planes) == 1 and m.geom(planes[0]).name == "floor"
        assert m.njnt == char.model.njnt  # objects are static


def test_chair_dimensions(chair):
    m, d = chair
    lo, hi = _aabb(m, d, m.geom("chair_seat").id)
    assert hi[2] == pytest.approx(0.45, abs=0.02)            # seat top
    assert hi[0] - lo[0] == pytest.approx(0.45, abs=0.03)    # seat depth
    assert hi[1] - lo[1] == pytest.approx(0.45, abs=0.03)    # seat width
    assert np.allclose((lo + hi)[:2] / 2, 0.0, atol=1e-6)    # centred at x = y = 0
    legs = [g for g in _geoms(m, "chair") if "leg" in m.geom(g).name]
    assert len(legs) == 4
    for g in legs:
        lo_g, hi_g = _aabb(m, d, g)
        assert lo_g[2] == pytest.approx(0.0, abs=1e-6) and hi_g[2] <= lo[2] + 1e-6
    top = max(_aabb(m, d, g)[1][2] for g in _geoms(m, "chair"))
    assert top - hi[2] == pytest.approx(0.45, abs=0.03)      # backrest above the seat
    back = [g for g in _geoms(m, "chair") if _aabb(m, d, g)[1][2] > 0.6]
    assert all(_aabb(m, d, g)[1][0] < -0.15 for g in back)   # backrest on the -x side


def test_ladder_dimensions(ladder):
    m, d = ladder
    rungs = sorted((g for g in _geoms(m, "ladder") if "rung" in m.geom(g).name),
                   key=lambda g: d.geom_xpos[g][2])
    assert 8 <= len(rungs) <= 10
    z = np.array([d.geom_xpos[g][2] for g in rungs])
    assert np.allclose(np.diff(z), 0.30, atol=0.02)
    assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE for g in rungs)
    x = np.array([d.geom_xpos[g][0] for g in rungs])
    assert np.all((x > 0.35) & (x < 0.45))
    rails = [g for g in _geoms(m, "ladder") if "rail" in m.geom(g).name]
    assert len(rails) == 2
    ys = sorted(d.geom_xpos[g][1] for g in rails)
    assert ys[1] - ys[0] == pytest.approx(0.45, abs=0.03)
    assert min(_aabb(m, d, g)[1][2] for g in rails) > z[-1]  # rails reach past the top rung


@pytest.mark.parametrize(("scene", "n_curves"), [("chair", 10), ("ladder", 8)])
def test_object_curves_count_and_lie_on_the_geometry(scene, n_curves):
    m = _model(scene)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    curves = object_curves(m)
    assert list(curves) == [scene]
    assert len(curves[scene]) == n_curves
    geoms = _geoms(m, scene)
    for k, verts in enumerate(curves[scene]):
        assert len(verts) >= 2
        assert np.all(np.linalg.norm(np.diff(verts, axis=0), axis=1) > 0.05), f"curve {k}"
        for v in verts:
            assert any(_inside(m, d, g, v, 2e-3) for g in geoms), f"{scene} curve {k}: {v}"
        # segment midpoints too: the curve runs along the object
        for v in (verts[1:] + verts[:-1]) / 2:
            assert any(_inside(m, d, g, v, 2e-3) for g in geoms), f"{scene} curve {k} mid {v}"


def test_ladder_curves_cover_every_rung(ladder):
    m, d = ladder
    verts = np.concatenate(object_curves(m)["ladder"][2:])
    rung_z = {round(float(d.geom_xpos[g][2]), 3) for g in _geoms(m, "ladder")
              if "rung" in m.geom(g).name}
    assert rung_z <= {round(float(z), 3) for z in verts[:, 2]}


def _standing_at(x: float) -> np.ndarray:
    char = Character()
    q = char.standing_pose()
    q[0] = x
    return q


def test_chair_audit_flags_a_pose_pushed_into_the_chair():
    audit = ContactAudit("chair")
    clear = audit.check(_standing_at(0.8))
    assert clear.ok
    pushed = audit.check(_standing_at(0.0))  # legs through the seat
    objs = pushed.of_kind("object")
    assert objs and {"chair"} <= pushed.bodies


def test_ladder_audit_flags_a_pose_pushed_into_the_ladder():
    audit = ContactAudit("ladder")
    assert audit.check(_standing_at(0.0)).ok     # in front of the ladder, not touching
    pushed = audit.check(_standing_at(0.35))     # body through the rungs
    assert pushed.of_kind("object") and "ladder" in pushed.bodies
    assert not ContactAudit("basic").check(_standing_at(0.35)).of_kind("object")
