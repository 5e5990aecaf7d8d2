"""Everything the driver streams passes one guard: limits, speed, finiteness, self-contact,
checked before the robot moves."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.servo import DynamixelDriver, MockBus, ServoMap
from topoik_robot.servo.errors import (
    ServoCollisionError,
    ServoError,
)
from topoik_robot.servo.guard import PoseGuard

pytest.importorskip("dynamixel_sdk")
SMAP = ServoMap.load()
HANG = SMAP.angles_from_channels(np.zeros(20))  # arms hanging, legs straight


def driver(bus: MockBus, **kw) -> DynamixelDriver:
    return DynamixelDriver(SMAP, bus, **kw)


def forearm_into_torso() -> np.ndarray:
    a = HANG.copy()
    a[SMAP.index_of(5)] = 1.4  # r_el folded toward the midline: forearm into the torso
    return a


def test_python_play_checks_the_motion_before_moving():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoCollisionError, match="r_forearm"):
        with driver(bus) as drv:
            bus.clear_logs()
            drv.play(np.stack([HANG, forearm_into_torso()]), fps=1.0)
    # refused while planning: no goal but the torque-on hold was ever sent
    assert {g.value for g in bus.goal_writes if g.id == 5} <= {2048}
    assert not any(s.torque for s in bus.servos)


def test_the_approach_from_the_present_pose_is_checked():
    start = {5: SMAP.by_id(5).angle_to_ticks(1.4), 3: 1024}  # robot resting folded
    bus = MockBus.from_servo_map(SMAP, latency_ms=0, present=start)
    with driver(bus) as drv:
        with pytest.raises(ServoCollisionError, match="present pose"):
            drv.play(HANG[None], fps=1.0)


def test_guard_checks_limits_speed_and_finiteness():
    g = PoseGuard(SMAP)
    g.check(HANG)
    a = HANG.copy()
    a[SMAP.index_of(13)] = 0.5  # r_knee bent backwards, beyond 0.1 pi
    with pytest.raises(ServoError, match=r"servo 13 \(r_knee\).*outside its limits"):
        g.check(a)
    with pytest.raises(ServoError, match="velocity limit"):
        g.check(HANG + np.eye(20)[0] * 0.2, previous=HANG, dt=0.02)
    with pytest.raises(ServoError, match="finite"):
        g.check(np.full(20, np.nan))
