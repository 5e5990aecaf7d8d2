"""The safe-start approach: a minimum-jerk move within the velocity limits."""

from __future__ import annotations

import numpy as np

from topoik_robot.servo.trajectory import approach_path


def test_approach_path_is_smooth_and_respects_velocity():
    a, b = np.zeros(3), np.array([1.0, -2.0, 0.0])
    path = approach_path(a, b, 4.0, 50.0, np.full(3, 4.0))
    assert len(path) == 200 and np.allclose(path[0], a)
    step = np.abs(np.diff(np.vstack([path, b]), axis=0)).max(axis=0)
    assert step[1] <= 1.875 * 2.0 / 200 + 1e-9
    assert len(approach_path(a, b, 0.1, 50.0, np.full(3, 1.0))) >= int(1.875 * 2 * 50)
    assert approach_path(a, a, 4.0, 50.0, np.ones(3)).shape == (0, 3)
