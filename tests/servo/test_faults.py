"""Faults on the emulated bus, across the layers: the driver retries a bounded number of
times, names the servo, and applies the fault policy (hold the pose, or torque off)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import op3_map_data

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
HANG = SMAP.angles_from_channels(np.zeros(20))  # arms hanging, legs straight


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


def test_tracking_error_holds_the_pose_then_torque_stays_on():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    frames = np.repeat(HANG[None], 60, axis=0)
    frames[:, SMAP.index_of(13)] = np.linspace(0.0, -1.0, 60)  # r_knee bends
    with pytest.raises(ServoFaultError, match=r"servo 13 \(r_knee\).*tracking error") as info:
        with DynamixelDriver(SMAP, bus) as drv:
            bus.block(13)
            drv.play(frames, fps=30.0, approach_s=0.0)
    assert not info.value.critical and drv.holding
    assert all(s.torque for s in bus.servos)  # a standing robot does not collapse
    held = bus.servo(1).goal
    assert abs(held - bus.servo(1).present) <= 1


def test_torque_off_policy_and_critical_faults_drop_torque():
    smap = ServoMap.from_dict({**op3_map_data(), "faults": {"tracking": "torque_off"}},
                              base_dir=SMAP.path.parent)
    bus = MockBus.from_servo_map(smap, latency_ms=0)
    frames = np.repeat(HANG[None], 60, axis=0)
    frames[:, SMAP.index_of(13)] = np.linspace(0.0, -1.0, 60)
    with pytest.raises(ServoFaultError, match="tracking error"):
        with DynamixelDriver(smap, bus) as drv:
            bus.block(13)
            drv.play(frames, fps=30.0, approach_s=0.0)
    assert not any(s.torque for s in bus.servos)
    # overload (hardware error) is critical whatever the policy
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoFaultError, match="overload") as info:
        with DynamixelDriver(SMAP, bus) as drv:
            bus.set_hardware_error(7, 0x20)
            drv.play(np.repeat(HANG[None], 30, axis=0), fps=30.0, approach_s=0.0)
    assert info.value.critical and not any(s.torque for s in bus.servos)



def test_persistent_crc_errors_are_reported_as_noise():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    bus.corrupt_replies(4, 100)
    with pytest.raises(ServoCommError, match=r"servo 4 \(l_sho_roll\).*CRC.*wiring"):
        drv.read_ticks()
    drv.close()
    bus.reconnect(6)
    bus.disconnect(6)
    drv = DynamixelDriver(SMAP, bus)
    with pytest.raises(ServoCommError, match=r"no answer to ping.*servo 6"):
        drv.connect()


def test_unplugging_gives_one_error_and_tries_torque_off():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoCommError, match="lost the servo port mock") as info:
        with DynamixelDriver(SMAP, bus) as drv:
            bus.unplug(at=bus.now() + 0.2)
            drv.play(np.repeat(HANG[None], 30, axis=0), fps=30.0, approach_s=0.0)
    assert "\n" not in str(info.value) and drv.port_lost
    assert drv.unconfirmed_torque_off  # it tried, and says it could not confirm


def test_a_late_reply_is_held_through_or_fatal_by_policy():
    frames = np.repeat(HANG[None], 30, axis=0)
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with DynamixelDriver(SMAP, bus) as drv:
        plan = drv.plan(frames, fps=30.0, approach_s=0.0)
        bus.drop_replies(7, 1)  # one status packet lost: the sync read is retried
        rep = drv.stream(plan)
    assert rep.settled and rep.late_replies == 1  # policy "hold": the stream went on
    smap = ServoMap.from_dict({**op3_map_data(), "faults": {"late_reply": "torque_off"}},
                              base_dir=SMAP.path.parent)
    bus = MockBus.from_servo_map(smap, latency_ms=0)
    with pytest.raises(ServoCommError, match="late"):
        with DynamixelDriver(smap, bus) as drv:
            plan = drv.plan(frames, fps=30.0, approach_s=0.0)
            bus.drop_replies(7, 1)
            drv.stream(plan)
    assert not any(s.torque for s in bus.servos)
