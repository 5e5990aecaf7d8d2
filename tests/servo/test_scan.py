"""Scanning a bus: servos behind a power board answer once the map's power step ran."""

import pytest

from topoik_robot.servo import MockBus, ServoMap
from topoik_robot.servo.scan import scan_bus

pytest.importorskip("dynamixel_sdk")  # scan_bus talks through the SDK's packet handler


def test_the_power_step_makes_the_op3_servos_answer():
    smap = ServoMap.load()
    assert smap.power is not None  # the OP3's servos are fed by its OpenCR board
    assert scan_bus(MockBus.from_servo_map(smap), baudrates=[smap.baudrate]) == []
    found = scan_bus(MockBus.from_servo_map(smap), baudrates=[smap.baudrate], power=smap.power)
    assert sorted(f.id for f in found) == sorted(smap.ids)
    assert {f.model_name for f in found} == {s.model.name for s in smap.servos}
