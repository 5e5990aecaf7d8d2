"""Bringing the servos up: the power board, identity by ping, position mode, limits,
speed, and the Drive Mode / Homing Offset the map assumes."""

from __future__ import annotations

import pytest

from topoik_robot.servo import DynamixelDriver, MockBus, ServoMap
from topoik_robot.servo import packets as P
from topoik_robot.servo.errors import ServoCommError, ServoFaultError

pytest.importorskip("dynamixel_sdk")
SMAP = ServoMap.load()


def driver(bus: MockBus, **kw) -> DynamixelDriver:
    return DynamixelDriver(SMAP, bus, **kw)


def status_errors(bus: MockBus) -> list[int]:
    """The error byte of every status packet the servos sent."""
    return [P.parse_packet2(r)[0].error for r in bus.rx_log]


def test_power_board_drive_mode_homing_offset():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    assert not bus.powered
    drv = driver(bus)
    drv.connect()  # the [power] step first: id 200, address 24 <- 1
    assert bus.powered and bus.power_mem[24] == 1
    bus.servo(9).set("drive_mode", 1)
    with pytest.raises(ServoFaultError, match=r"servo 9 \(r_hip_roll\): Drive Mode 1.*reverse"):
        drv.configure()
    bus.servo(9).set("drive_mode", 0)
    bus.servo(10).set("homing_offset", 120)
    with pytest.raises(ServoFaultError, match=r"servo 10 \(l_hip_roll\): Homing Offset is 120"):
        drv.configure()
    bus.servo(10).set("homing_offset", 0)
    bus.servo(11).set("profile_acceleration", 50)
    drv.configure()
    assert bus.servo(11).get("profile_acceleration") == 0
    drv.close()


def test_connect_configures_position_mode_limits_and_speed():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    bus.servo(3).set("operating_mode", 1)  # velocity mode
    bus.servo(3).set("torque_enable", 1)  # torque on: EEPROM is locked until torque off
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    drv.configure()
    s = bus.servo(3)
    assert s.get("operating_mode") == 3 and not s.torque
    spec = SMAP.by_id(3)
    assert (s.get("min_position_limit"), s.get("max_position_limit")) == (spec.min_tick,
                                                                          spec.max_tick)
    assert s.get("profile_velocity") == spec.model.velocity_to_units(spec.velocity_limit)
    assert s.get("return_delay_time") == 0
    assert not any(status_errors(bus))
    # a second configure writes no EEPROM item (they already match)
    n_eeprom = sum(1 for p in bus.instructions if p.inst == P.INST_WRITE and p.params[0] < 64)
    drv.configure()
    assert sum(1 for p in bus.instructions
               if p.inst == P.INST_WRITE and p.params[0] < 64) == n_eeprom
    drv.close()


def test_missing_servo_at_connect_is_named():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    bus.disconnect(7)
    bus.disconnect(12)
    with pytest.raises(ServoCommError) as info:
        with DynamixelDriver(SMAP, bus):
            pass
    assert info.value.servo_ids == (7, 12)
    assert "servo 7 (r_hip_yaw)" in str(info.value) and "servo 12 (l_hip_pitch)" in str(info.value)


def test_wrong_model_number_is_named():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    bus.servo(5).set("model_number", 1060)
    with pytest.raises(ServoFaultError, match=r"servo 5 \(r_el\): model number 1060.*expected "
                                              r"1020 \(XM430-W350\)"):
        DynamixelDriver(SMAP, bus).connect()
