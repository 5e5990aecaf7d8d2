"""DynamixelDriver through the real dynamixel-sdk into the bus emulator."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from topoik_robot import Character
from topoik_robot._resources import data_path
from topoik_robot.errors import ServoError
from topoik_robot.servo import (
    DynamixelDriver,
    MockBus,
    Retargeter,
    ServoFaultError,
    ServoMap,
)
from topoik_robot.servo import packets as P
from topoik_robot.servo.errors import ServoDependencyError, require_sdk
from topoik_robot.servo.guard import PoseGuard

pytest.importorskip("dynamixel_sdk")
SMAP = ServoMap.load()


def _character():
    return Character()


def synthesized_motion(ch, frames: int = 90) -> np.ndarray:
    """A smooth humanoid motion: arms swing, a half squat, a head turn, from standing."""
    q0 = ch.standing_pose()
    t = np.linspace(0.0, 1.0, frames)
    bump = np.sin(np.pi * t) ** 2
    motion = np.repeat(q0[None], frames, axis=0)
    moves = {"rhumerus_rx": -0.9, "lhumerus_rx": 0.5, "rradius_rx": 0.6, "lradius_rx": 0.3,
             "rfemur_rx": -0.6, "lfemur_rx": -0.6, "rtibia_rx": 0.9, "ltibia_rx": 0.9,
             "rfoot_rx": -0.3, "lfoot_rx": -0.3, "head_ry": 0.5, "lowerneck_rx": 0.2}
    for name, amp in moves.items():
        motion[:, ch.hinge_qpos[ch.joint_index(name)]] += amp * (bump if "femur" in name or
                                                                  "tibia" in name else t)
    return motion


def check_goals_within_limits(bus: MockBus, smap: ServoMap) -> None:
    assert bus.goal_writes, "no goal was sent"
    for g in bus.goal_writes:
        s = smap.by_id(g.id)
        assert s.min_tick <= g.value <= s.max_tick, (g, s.min_tick, s.max_tick)
        assert g.accepted


def statuses(bus: MockBus) -> list[P.Packet]:
    parse = P.parse_packet2 if bus.protocol == 2.0 else P.parse_packet1
    return [parse(r)[0] for r in bus.rx_log]


# ---------------------------------------------------------------------- acceptance
def test_full_play_of_a_synthesized_motion_ends_within_one_tick():
    ch = _character()
    motion = synthesized_motion(ch)
    rt = Retargeter(ch)
    angles = rt.servo_angles(SMAP, motion)
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    wall = time.perf_counter()
    with DynamixelDriver(SMAP, bus) as drv:
        report = drv.play(angles, fps=30.0)
        assert all(bus.servo(i).torque for i in SMAP.ids)
    wall = time.perf_counter() - wall
    assert report.settled and report.retries == 0 and report.overruns == 0
    want = SMAP.to_ticks(angles[-1])
    present = bus.positions()
    for s, w in zip(SMAP.servos, want, strict=True):
        assert abs(present[s.id] - int(w)) <= 1, s.label
        assert report.final_goal[s.id] == int(w)
    assert not any(bus.servo(i).torque for i in SMAP.ids)  # torque off on exit
    check_goals_within_limits(bus, SMAP)
    # every status the servos sent was error-free: EEPROM writes happened with torque off
    assert all(p.error == 0 for p in statuses(bus))
    # streamed at 50 Hz in simulated time (the map's 4 s safe start from the present pose,
    # then 3 s of motion), far faster in wall time
    assert report.approach_cycles == 200 and report.skipped == 0
    assert report.cycles >= 350 and 6.9 < report.duration < 10.0
    assert wall < 10.0
    # per-servo velocity limits: consecutive goals never step more than v * dt
    for s in SMAP.servos:
        goals = np.array(bus.goals_of(s.id))
        step = s.velocity_limit / SMAP.rate_hz * s.model.ticks_per_rad
        assert np.max(np.abs(np.diff(goals))) <= step + 1.0, s.label


def test_enable_torque_holds_present_positions():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0, present={5: 3000, 6: 100})  # 100 is below the limit
    with DynamixelDriver(SMAP, bus):
        assert bus.servo(5).goal == 3000
        assert bus.servo(6).goal == SMAP.by_id(6).min_tick  # clamped into the map's limits


def test_play_needs_torque_and_checks_shapes():
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    drv = DynamixelDriver(SMAP, bus)
    drv.connect()
    with pytest.raises(ServoError, match="torque is off"):
        drv.play(np.zeros((3, 20)), fps=30)
    drv.enable_torque()
    with pytest.raises(ServoError, match=r"shape \(T, 20\)"):
        drv.play(np.zeros((3, 19)), fps=30)
    assert not any(bus.servo(i).torque for i in SMAP.ids)  # the error turned torque off
    drv.close()


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_torque_off_on_ctrl_c_and_on_any_error(exc):
    bus = MockBus.from_servo_map(SMAP, latency_ms=0)
    angles = np.zeros((60, 20))
    angles[:, 0] = np.linspace(0, 1, 60)

    def boom(cycle, pos):
        if cycle == 5:
            assert all(bus.servo(i).torque for i in SMAP.ids)
            raise exc("stop")

    with pytest.raises(exc):
        with DynamixelDriver(SMAP, bus) as drv:
            drv.play(angles, fps=30, on_cycle=boom)
    assert not any(s.torque for s in bus.servos)
    assert drv.unconfirmed_torque_off == ()


def test_protocol1_ax12a_play():
    smap = ServoMap.load(data_path("hardware", "ax12_arm_example.toml"))
    bus = MockBus.from_servo_map(smap, latency_ms=0)
    angles = np.zeros((30, len(smap)))
    angles[:, 0] = np.linspace(0.0, 1.0, 30)
    angles[:, 2] = np.linspace(0.0, 3.0, 30)  # beyond the 0.5 pi limit: clamped
    with DynamixelDriver(smap, bus) as drv:
        report = drv.play(angles, fps=30)
        status = drv.read_status()
    assert report.settled and report.clamped > 0
    assert bus.servo(3).present == smap.by_id(3).max_tick
    assert abs(bus.servo(1).present - smap.by_id(1).angle_to_ticks(1.0)) <= 1
    assert all(st.ok and st.temperature == 32 for st in status)
    bus.set_hardware_error(2, 0x20)
    drv.open()
    status = {st.id: st for st in drv.read_status()}
    assert status[2].hardware_error == 0x20 and "overload" in status[2].describe()
    assert status[1].ok
    with pytest.raises(ServoFaultError, match=r"servo 2 \(r_sho_roll\): hardware error: overload"):
        drv.check_status()
    drv.close()
    check_goals_within_limits(bus, smap)
    assert not any(s.torque for s in bus.servos)


# ---------------------------------------------------------------------- property: limits
_SESSION: dict = {}


def _session():
    """One connected driver for the property tests (hypothesis runs many examples)."""
    if not _SESSION:
        bus = MockBus.from_servo_map(SMAP, latency_ms=0)
        # these tests are about limits: random postures may self-collide
        drv = DynamixelDriver(SMAP, bus, guard=PoseGuard(SMAP, allow_collisions=True))
        drv.connect()
        drv.configure()
        drv.enable_torque()
        ch = _character()
        _SESSION.update(bus=bus, drv=drv, ch=ch, rt=Retargeter(ch))
    return _SESSION


@given(st.lists(st.floats(-1.0, 1.0), min_size=62, max_size=62),
       st.floats(0.0, 2.5))
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_humanoid_postures_never_command_outside_limits(u, scale):
    """Random (even out-of-range) humanoid postures -> retarget -> driver: goals in limits."""
    s = _session()
    ch, rt, bus, drv = s["ch"], s["rt"], s["bus"], s["drv"]
    q = ch.default_pose()
    n = len(ch.hinge_qpos)
    mid = ch.ranges.mean(axis=1)
    half = (ch.ranges[:, 1] - ch.ranges[:, 0]) / 2
    q[ch.hinge_qpos] = mid + scale * half * np.resize(np.asarray(u), n)
    w = np.resize(np.asarray(u[-4:]), 4) + np.array([1.5, 0, 0, 0])
    q[3:7] = w / np.linalg.norm(w)
    bus.goal_writes.clear()
    goals = drv.write_angles(rt.servo_angles(SMAP, q))
    assert set(goals) == set(SMAP.ids)
    check_goals_within_limits(bus, SMAP)


@given(st.lists(st.floats(allow_nan=False, allow_infinity=True, width=32),
                min_size=20, max_size=20))
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_arbitrary_angles_and_raw_ticks_are_clamped(values):
    s = _session()
    bus, drv = s["bus"], s["drv"]
    bus.goal_writes.clear()
    drv.write_angles(np.array(values, dtype=float))
    drv._send_goal_ticks({sid: int(np.clip(v, -1e9, 1e9)) if np.isfinite(v) else 10**6
                          for sid, v in zip(SMAP.ids, values, strict=True)})
    check_goals_within_limits(bus, SMAP)


def test_short_random_plays_stay_within_limits():
    s = _session()
    bus, drv = s["bus"], s["drv"]
    rng = np.random.default_rng(3)
    bus.goal_writes.clear()
    drv.play(rng.uniform(-6, 6, size=(8, 20)), fps=10, settle=False)
    check_goals_within_limits(bus, SMAP)


# ---------------------------------------------------------------------- packaging
def test_importing_the_package_does_not_import_the_sdk():
    code = ("import sys, topoik_robot.servo as s; from topoik_robot.servo import ServoMap, "
            "MockBus, Retargeter; print('dynamixel_sdk' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(data_path("hardware").parent))
    assert out.stdout.strip() == "False"


def test_missing_sdk_is_a_clear_servo_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dynamixel_sdk", None)
    with pytest.raises(ServoDependencyError, match=r"topoik-robot\[servo\]"):
        require_sdk()
    with pytest.raises(ServoError, match="servo"):
        DynamixelDriver(SMAP, "/dev/null").connect()
