"""Everything the driver streams passes one guard; no catch-up bursts; the fault policy."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.errors import TopoIKError
from topoik_robot.servo import DynamixelDriver, MockBus, ServoMap
from topoik_robot.servo.emulator import MockBusError
from topoik_robot.servo.errors import (
    ServoCollisionError,
    ServoCommError,
    ServoError,
    ServoFaultError,
)
from topoik_robot.servo.guard import PoseGuard
from topoik_robot.servo.robotis_offsets import load_robotis_offsets
from topoik_robot.servo.trajectory import approach_path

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


def test_safe_start_moves_slowly_for_the_maps_duration():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with driver(bus) as drv:
        rep = drv.play(HANG[None], fps=1.0)
    assert rep.approach_cycles == int(SMAP.approach_s * SMAP.rate_hz)
    goals = np.array(bus.goals_of(3))  # r_sho_roll: 2048 (sideways) -> 1024 (hanging)
    assert goals[0] == 2048 and goals[-1] == 1024
    steps = np.abs(np.diff(goals))
    assert steps.max() <= 1.875 * 1024 / 200 + 1  # minimum-jerk peak over 4 s


def test_a_stall_skips_deadlines_instead_of_bursting():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    frames = np.repeat(HANG[None], 100, axis=0)
    frames[:, SMAP.index_of(1)] = np.linspace(0, 1.2, 100)  # r_sho_pitch at 0.6 rad/s

    def stall(cycle, pos):
        if cycle == 20:
            bus.clock.advance(0.3)  # the host froze for 300 ms

    with driver(bus) as drv:
        rep = drv.play(frames, fps=50.0, approach_s=0.0, on_cycle=stall)
    assert rep.overruns >= 1 and rep.skipped >= 14
    writes = [g for g in bus.goal_writes if g.id == 1][1:]  # after the torque-on hold
    t = np.array([g.time for g in writes])
    v = np.abs(np.diff([g.value for g in writes])) / SMAP.by_id(1).model.ticks_per_rad
    assert np.diff(t).min() > 0.015  # no cycle went out early to catch up
    assert (v / np.maximum(np.diff(t), 1e-9)).max() <= SMAP.by_id(1).velocity_limit * 1.05


def test_rate_is_bounded():
    bus = MockBus.from_servo_map(SMAP)  # 16 ms USB latency
    drv = driver(bus)
    drv.connect()
    with pytest.raises(ServoError, match="use at most 5[0-9] Hz"):
        drv.plan(HANG[None], fps=1.0, rate_hz=200.0)
    with pytest.raises(ServoError, match=r"\(0, 1000\]"):
        drv.plan(HANG[None], fps=1.0, rate_hz=5000.0)
    assert drv.plan(HANG[None], fps=1.0, rate_hz=50.0).rate_hz == 50.0
    drv.close()


def test_tracking_error_holds_the_pose_then_torque_stays_on():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    frames = np.repeat(HANG[None], 60, axis=0)
    frames[:, SMAP.index_of(13)] = np.linspace(0.0, -1.0, 60)  # r_knee bends
    with pytest.raises(ServoFaultError, match=r"servo 13 \(r_knee\).*tracking error") as info:
        with driver(bus) as drv:
            bus.block(13)
            drv.play(frames, fps=30.0, approach_s=0.0)
    assert not info.value.critical and drv.holding
    assert all(s.torque for s in bus.servos)  # a standing robot does not collapse
    held = bus.servo(1).goal
    assert abs(held - bus.servo(1).present) <= 1


def test_torque_off_policy_and_critical_faults_drop_torque():
    smap = ServoMap.from_dict({**_op3_dict(), "faults": {"tracking": "torque_off"}},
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
        with driver(bus) as drv:
            bus.set_hardware_error(7, 0x20)
            drv.play(np.repeat(HANG[None], 30, axis=0), fps=30.0, approach_s=0.0)
    assert info.value.critical and not any(s.torque for s in bus.servos)


def _op3_dict() -> dict:
    import tomllib

    return tomllib.loads(SMAP.path.read_text())


def test_persistent_crc_errors_are_reported_as_noise():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = driver(bus)
    drv.connect()
    bus.corrupt_replies(4, 100)
    with pytest.raises(ServoCommError, match=r"servo 4 \(l_sho_roll\).*CRC.*wiring"):
        drv.read_ticks()
    drv.close()
    bus.reconnect(6)
    bus.disconnect(6)
    drv = driver(bus)
    with pytest.raises(ServoCommError, match=r"no answer to ping.*servo 6"):
        drv.connect()


def test_unplugging_gives_one_error_and_tries_torque_off():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with pytest.raises(ServoCommError, match="lost the servo port mock") as info:
        with driver(bus) as drv:
            bus.unplug(at=bus.now() + 0.2)
            drv.play(np.repeat(HANG[None], 30, axis=0), fps=30.0, approach_s=0.0)
    assert "\n" not in str(info.value) and drv.port_lost
    assert drv.unconfirmed_torque_off  # it tried, and says it could not confirm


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


def test_exclusive_port_and_typed_constructor_errors():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    a = driver(bus)
    a.connect()
    with pytest.raises(ServoCommError, match="already open"):
        driver(bus).connect()
    a.close()
    for bad in (lambda: DynamixelDriver(SMAP, bus, retries=0),
                lambda: MockBus(protocol=3.0), lambda: MockBus(latency_ms=-1),
                lambda: bus.servo(99), lambda: bus.add_servo(1),
                lambda: bus.add_servo(50, "XL-999"), lambda: bus.inject("melt:3@1")):
        with pytest.raises(TopoIKError):
            bad()
    assert issubclass(MockBusError, ServoError)


def test_mock_latency_delays_replies_in_simulated_time():
    slow = MockBus.from_servo_map(SMAP)
    fast = MockBus.from_servo_map(SMAP, latency_ms=0)
    took = []
    for bus in (slow, fast):
        drv = driver(bus)
        drv.connect()
        t = bus.now()
        drv.read_ticks()
        took.append(bus.now() - t)
        drv.close()
    assert 0.016 <= took[0] < 0.03 and took[0] - took[1] > 0.0159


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


def test_approach_path_is_smooth_and_respects_velocity():
    a, b = np.zeros(3), np.array([1.0, -2.0, 0.0])
    path = approach_path(a, b, 4.0, 50.0, np.full(3, 4.0))
    assert len(path) == 200 and np.allclose(path[0], a)
    step = np.abs(np.diff(np.vstack([path, b]), axis=0)).max(axis=0)
    assert step[1] <= 1.875 * 2.0 / 200 + 1e-9
    assert len(approach_path(a, b, 0.1, 50.0, np.full(3, 1.0))) >= int(1.875 * 2 * 50)
    assert approach_path(a, a, 4.0, 50.0, np.ones(3)).shape == (0, 3)


def test_robotis_offset_yaml(tmp_path):
    p = tmp_path / "offset.yaml"
    p.write_text("offset:\n  head_pan: 0\n  l_ank_roll: 0.0\n  r_knee: -0.02\n")
    assert load_robotis_offsets(p) == {"head_pan": 0.0, "l_ank_roll": 0.0, "r_knee": -0.02}
    m = SMAP.with_calibration(load_robotis_offsets(p))
    s = m.by_joint("r_knee")
    assert s.angle_to_ticks(0.0) == SMAP.by_joint("r_knee").angle_to_ticks(-0.02)
    assert abs(s.ticks_to_angle(s.angle_to_ticks(0.3)) - 0.3) < 2e-3
    for text, needle in (("", "empty"), ("offsets:\n", "expected 'offset:'"),
                         ("offset:\n  r_knee: x\n", "not a number")):
        p.write_text(text)
        with pytest.raises(ServoError, match=needle):
            load_robotis_offsets(p)


def test_a_late_reply_is_held_through_or_fatal_by_policy():
    frames = np.repeat(HANG[None], 30, axis=0)
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    with driver(bus) as drv:
        plan = drv.plan(frames, fps=30.0, approach_s=0.0)
        bus.drop_replies(7, 1)  # one status packet lost: the sync read is retried
        rep = drv.stream(plan)
    assert rep.settled and rep.late_replies == 1  # policy "hold": the stream went on
    smap = ServoMap.from_dict({**_op3_dict(), "faults": {"late_reply": "torque_off"}},
                              base_dir=SMAP.path.parent)
    bus = MockBus.from_servo_map(smap, latency_ms=0)
    with pytest.raises(ServoCommError, match="late"):
        with DynamixelDriver(smap, bus) as drv:
            plan = drv.plan(frames, fps=30.0, approach_s=0.0)
            bus.drop_replies(7, 1)
            drv.stream(plan)
    assert not any(s.torque for s in bus.servos)


def test_real_ports_open_exclusively_and_missing_ones_say_so(tmp_path):
    import os

    from topoik_robot.servo.port import latency_advice, make_port_handler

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


def test_a_stream_fits_50_hz_with_the_default_usb_latency():
    """One read a cycle (positions, or one status item): 16 ms latency does not overrun."""
    bus = MockBus.from_servo_map(SMAP)
    assert bus.latency_ms == 16.0
    frames = np.repeat(HANG[None], 60, axis=0)
    frames[:, 0] = np.linspace(0, 0.5, 60)
    with driver(bus) as drv:
        rep = drv.play(frames, fps=30.0, approach_s=0.0)
    assert rep.settled and rep.overruns == 0 and rep.skipped == 0


def test_a_jammed_joint_that_moves_little_fails_when_the_motion_ends():
    """Under the tracking error the whole way, but not where it should be at the end."""
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    frames = np.repeat(HANG[None], 30, axis=0)
    frames[:, SMAP.index_of(14)] = np.linspace(0.0, 0.05, 30)  # l_knee: 3 degrees
    with pytest.raises(ServoFaultError, match=r"servo 14 \(l_knee\): 2\.9 deg from its last "
                                              r"goal.*settle_error") as info:
        with driver(bus) as drv:
            bus.block(14)
            drv.play(frames, fps=30.0, approach_s=0.0, settle_timeout=1.0)
    assert not info.value.critical
