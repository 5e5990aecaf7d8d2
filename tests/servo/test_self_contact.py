"""Retargeted robot poses are moved out of self-contact on the servo model, and then play."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot import Character, MotionDatabase
from topoik_robot.servo import DynamixelDriver, MockBus, Retargeter, ServoHumanoid, ServoMap
from topoik_robot.servo.self_contact import SelfContactResolver

SMAP = ServoMap.load()
ROBOT = ServoHumanoid()


@pytest.fixture(scope="module")
def retargeted():
    ch = Character()
    rt = Retargeter(ch)
    poses = MotionDatabase.default("basic").poses[:60]
    return np.array([rt.servo_angles(SMAP, p) for p in poses])


def test_database_postures_resolve_to_collision_free_robot_poses(retargeted):
    before = [bool(ROBOT.penetrations(ROBOT.qpos_from_map(SMAP, a), 0.0)) for a in retargeted]
    assert sum(before) >= 5  # the retargeting alone leaves self-contacts...
    res = SelfContactResolver(SMAP).resolve_motion(retargeted)
    for i, a in enumerate(res.angles):  # ...the resolution removes every one
        assert ROBOT.penetrations(ROBOT.qpos_from_map(SMAP, a), 0.0) == [], i
        assert np.all(a >= SMAP.lower - 1e-9) and np.all(a <= SMAP.upper + 1e-9)
    clear = [i for i, b in enumerate(before) if not b and i not in res.moved]
    assert np.allclose(res.angles[clear], SMAP.clamp(retargeted[clear]))
    assert set(i for i, b in enumerate(before) if b) <= set(res.moved)
    assert res.max_displacement < 0.05


def test_resolved_postures_pass_the_drivers_plan_from_the_zero_pose(retargeted):
    """The check of everything streamed (approach from the present pose included)."""
    pytest.importorskip("dynamixel_sdk")
    res = SelfContactResolver(SMAP).resolve_motion(retargeted[::6])
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    for a in res.angles:
        plan = drv.plan(a[None], fps=30.0)
        assert plan.approach > 0
    drv.close()
