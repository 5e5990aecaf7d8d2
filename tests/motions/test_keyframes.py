"""Keyframe interpolation: through the keys, eased, unit root quaternions."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.motions.keyframes import interpolate, smoothstep


def test_interpolate_hits_the_keys(character):
    char = character
    a, b = char.standing_pose(), char.default_pose()
    keys = np.stack([a, b, a])
    out = interpolate(keys, [4, 3])
    assert out.shape == (8, char.nq)
    assert np.allclose(out[0], a) and np.allclose(out[4], b) and np.allclose(out[-1], a)
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:7], axis=1), 1.0)
    with pytest.raises(ValueError):
        interpolate(keys, [4])


def test_segments_are_eased():
    """Zero velocity at the keys: the first step is smaller than the middle one."""
    t = np.linspace(0.0, 1.0, 11)
    s = smoothstep(t)
    assert s[0] == 0.0 and s[-1] == 1.0 and s[5] == 0.5
    steps = np.diff(s)
    assert steps[0] < steps[4] and steps[-1] < steps[5]
