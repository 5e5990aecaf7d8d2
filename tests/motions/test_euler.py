"""Hinge angles of a bone: equivalent Euler triples, fitting rotations back to angles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from topoik_robot.motions.conventions import bone_layout
from topoik_robot.motions.euler import bone_rotation, finish_angles, fit_hinges
from topoik_robot.rotations import euler_matrix


@settings(max_examples=40, deadline=None)
@given(st.floats(-170, 170), st.floats(-80, 80), st.floats(-170, 170))
def test_equivalent_euler_triples(a: float, b: float, c: float) -> None:
    r1 = euler_matrix(np.deg2rad([c, b, a]), "XYZ")  # Rz(a) Ry(b) Rx(c)
    r2 = euler_matrix(np.deg2rad([c + 180, 180 - b, a + 180]), "XYZ")
    np.testing.assert_allclose(r1, r2, atol=1e-9)


@pytest.mark.parametrize("bone_name", ["lhumerus", "ltibia", "lfoot", "rhand", "lclavicle"])
def test_fit_hinges_recovers_angles(character, bone_name: str) -> None:
    """Rotations made from in-range hinge angles are decomposed back to those angles."""
    bone = bone_layout(character).by_name[bone_name]
    rng = np.random.default_rng(1)
    ang = rng.uniform(0.8 * bone.lo, 0.8 * bone.hi, size=(50, len(bone.dofs)))
    if len(bone.dofs) == 3:
        ang[:, 1] = np.clip(ang[:, 1], -1.4, 1.4)  # the canonical branch of the middle angle
    fitted = fit_hinges(bone, bone_rotation(bone, ang))
    np.testing.assert_allclose(bone_rotation(bone, fitted), bone_rotation(bone, ang),
                               atol=1e-6)


def test_finish_angles_wraps_and_counts_clamps(character) -> None:
    """Angles one turn off come back into range unchanged in effect; out-of-range angles
    are clamped to the nearest limit and counted per hinge."""
    bone = bone_layout(character).by_name["ltibia"]  # one hinge, rx
    lo, hi = float(bone.lo[0]), float(bone.hi[0])
    inside = 0.5 * (lo + hi)
    ang = np.array([[inside + 2 * np.pi], [inside - 2 * np.pi], [hi + 0.3], [lo - 0.3]])
    clamped: dict[str, int] = {}
    out = finish_angles(bone, ang, clamped)
    np.testing.assert_allclose(out[:, 0], [inside, inside, hi, lo], atol=1e-12)
    assert clamped == {"ltibia_rx": 2}


def test_finish_angles_prefers_the_equivalent_triple_in_range(character) -> None:
    """A 3-dof rotation given by the out-of-range one of its two Euler triples comes back
    as the in-range triple: the same rotation, no clamp."""
    bone = bone_layout(character).by_name["lhumerus"]
    assert len(bone.dofs) == 3
    good = 0.3 * (bone.lo + bone.hi)[None, :] + 0.1
    alt = np.stack([good[:, 0] + np.pi, np.pi - good[:, 1], good[:, 2] + np.pi], axis=1)
    clamped: dict[str, int] = {}
    out = finish_angles(bone, alt, clamped)
    np.testing.assert_allclose(out, good, atol=1e-9)
    np.testing.assert_allclose(bone_rotation(bone, out), bone_rotation(bone, alt), atol=1e-9)
    assert clamped == {}
