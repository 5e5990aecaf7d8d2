"""Opening ports: real serial devices exclusively (a missing one named), latency advice,
and a bus emulator recognized by its shape, lending its clock."""

from __future__ import annotations

import os
import time

import pytest

from topoik_robot.servo import MockBus, ServoMap
from topoik_robot.servo.emulator import wall_clock
from topoik_robot.servo.errors import ServoCommError
from topoik_robot.servo.port import (
    bus_latency_ms,
    is_emulator,
    latency_advice,
    make_port_handler,
    port_timing,
)

pytest.importorskip("dynamixel_sdk")


def test_real_ports_open_exclusively_and_missing_ones_say_so(tmp_path):
    with pytest.raises(ServoCommError, match="no such port; use --port mock"):
        make_port_handler(str(tmp_path / "ttyUSB9"))
    master, slave = os.openpty()
    try:
        name = os.ttyname(slave)
        first = make_port_handler(name)
        first.baudrate = 1_000_000
        assert first.openPort()
        second = make_port_handler(name)
        second.baudrate = 1_000_000
        with pytest.raises(Exception, match="(?i)lock|busy|exclusive|resource"):
            second.openPort()
        first.closePort()
    finally:
        os.close(master)
        os.close(slave)
    assert "echo 1" in latency_advice("/dev/ttyUSB0", 16.0)
    assert latency_advice("/dev/ttyUSB0", 1.0) is None


def test_a_bus_emulator_is_known_by_its_shape_and_lends_its_clock():
    bus = MockBus.from_servo_map(ServoMap.load(), latency_ms=3.0)
    assert is_emulator(bus) and not is_emulator("/dev/ttyUSB0")
    clock, sleep = port_timing(bus)
    t = clock()
    sleep(0.25)  # simulated: the bus clock jumps, no wall time passes
    assert clock() - t == pytest.approx(0.25) and bus.now() == clock()
    assert port_timing("/dev/ttyUSB0") == (time.monotonic, time.sleep)
    assert bus_latency_ms(bus, None) == 3.0
    assert bus_latency_ms("/dev/ttyNOSUCH0", None) == 16.0  # no sysfs entry: the SDK's
    assert bus_latency_ms("/dev/ttyNOSUCH0", 2.0) == 2.0
    paced = MockBus.from_servo_map(ServoMap.load(), clock=wall_clock)
    w = time.monotonic()
    paced.sleep(0.02)  # a wall-clock bus sleeps for real
    assert time.monotonic() - w >= 0.019
