"""Opening real serial ports: exclusively, a missing device named, latency advice."""

from __future__ import annotations

import os

import pytest

from topoik_robot.servo.errors import ServoCommError
from topoik_robot.servo.port import latency_advice, make_port_handler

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
