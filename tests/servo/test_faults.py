"""Fault injection: the driver retries a bounded number of times, names the servo, stops torque."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.servo import (
    DynamixelDriver,
    MockBus,
    ServoCommError,
    ServoFaultError,
    ServoMap,
)
from topoik_robot.servo import packets as P

pytest.importorskip("dynamixel_sdk")
SMAP = ServoMap.load()


def ramp(frames: int = 60) -> np.ndarray:
    a = np.zeros((frames, len(SMAP)))
    a[:, SMAP.index_of(1)] = np.linspace(0.0, 1.0, frames)
    a[:, SMAP.index_of(13)] = np.linspace(0.0, -1.0, frames)
    return a


def at_cycle(n, action):
    def hook(cycle, pos):
        if cycle == n:
            action()
    return hook


def torque_states(bus):
    return {s.id: s.torque for s in bus.servos}


@pytest.mark.parametrize("fault", ["drop", "corrupt"])
def test_transient_reply_faults_are_retried(fault):
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    inject = {"drop": bus.drop_replies, "corrupt": bus.corrupt_replies}[fault]
    with DynamixelDriver(SMAP, bus, retries=3) as drv:
        report = drv.play(ramp(), fps=30, on_cycle=at_cycle(10, lambda: inject(4, 2)))
    assert report.settled
    assert report.retries >= 2
    assert all(abs(e) <= 1 for e in report.final_error.values())


def test_corrupted_instruction_gets_crc_error_and_is_retried():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    bus.corrupt_instructions(1)  # the first torque-off write of configure()
    drv.configure()
    errors = [P.parse_packet2(r)[0].error for r in bus.rx_log]
    assert P.ERR_CRC in errors
    assert drv.retry_count >= 1
    drv.close()


def test_dead_servo_after_retries_is_named_and_torque_goes_off():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoCommError) as info:
        with DynamixelDriver(SMAP, bus, retries=3) as drv:
            drv.play(ramp(), fps=30, on_cycle=at_cycle(5, lambda: bus.drop_replies(11, 10**6)))
    assert info.value.servo_ids == (11,)
    msg = str(info.value)
    assert "servo 11 (r_hip_pitch)" in msg and "3 attempts" in msg
    assert not any(torque_states(bus).values())  # broadcast torque-off reached servo 11 too


def test_servo_disappearing_mid_stream():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoCommError) as info:
        with DynamixelDriver(SMAP, bus) as drv:
            bus.disconnect(9, at=bus.now() + 0.5)
            drv.play(ramp(), fps=30)
    assert info.value.servo_ids == (9,)
    assert "servo 9 (r_hip_roll) stopped answering" in str(info.value)
    torque = torque_states(bus)
    assert not any(v for k, v in torque.items() if k != 9)
    assert 9 in drv.unconfirmed_torque_off  # it could not confirm, and it is reported


def test_hardware_error_mid_stream_stops_with_the_servo_named():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoFaultError) as info:
        with DynamixelDriver(SMAP, bus, status_every=5) as drv:
            drv.play(ramp(), fps=30, on_cycle=at_cycle(7, lambda: bus.set_hardware_error(13, 0x20)))
    assert info.value.servo_id == 13 and info.value.bits == 0x20
    assert "servo 13 (r_knee): hardware error: overload" in str(info.value)
    assert not any(torque_states(bus).values())


def test_overheating_stops_playback():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoFaultError, match=r"servo 19 \(head_pan\): temperature 75 C exceeds"):
        with DynamixelDriver(SMAP, bus, status_every=3) as drv:
            drv.play(ramp(), fps=30, on_cycle=at_cycle(2, lambda: bus.set_temperature(19, 75)))
    assert not any(torque_states(bus).values())


def test_hardware_error_before_start_refuses_to_enable_torque():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    bus.set_hardware_error(2, 0x04)
    with pytest.raises(ServoFaultError, match=r"servo 2 \(l_sho_pitch\).*overheating"):
        with DynamixelDriver(SMAP, bus):
            pass
    assert not any(torque_states(bus).values())


def test_torque_on_refused_by_a_shut_down_servo():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    drv.configure()
    bus.set_hardware_error(17, 0x10)  # electrical shock: torque cannot come on
    with pytest.raises(ServoFaultError, match=r"servo 17 \(r_ank_roll\): hardware error: "
                                              r"electrical shock"):
        drv.enable_torque()
    assert not any(torque_states(bus).values())
    drv.close()


def test_persistent_corruption_is_bounded():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus, retries=2)
    bus.corrupt_replies(1, 10**6)
    with pytest.raises(ServoCommError, match=r"servo 1 \(r_sho_pitch\)") as info:
        drv.connect()
    assert info.value.servo_ids == (1,)
    assert drv.retry_count == 1  # two attempts, no more

