"""Servo maps: the packaged OP3 and AX-12A maps, tick conversion, channels to angles."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import op3_map_data, op3_map_from

from topoik_robot._resources import data_path
from topoik_robot.errors import ServoError
from topoik_robot.servo import AX_12A, XM430_W350, ServoMap
from topoik_robot.servo.channels import CHANNELS

OP3_IDS = {1: "r_sho_pitch", 2: "l_sho_pitch", 3: "r_sho_roll", 4: "l_sho_roll", 5: "r_el",
           6: "l_el", 7: "r_hip_yaw", 8: "l_hip_yaw", 9: "r_hip_roll", 10: "l_hip_roll",
           11: "r_hip_pitch", 12: "l_hip_pitch", 13: "r_knee", 14: "l_knee",
           15: "r_ank_pitch", 16: "l_ank_pitch", 17: "r_ank_roll", 18: "l_ank_roll",
           19: "head_pan", 20: "head_tilt"}


def test_op3_map():
    m = ServoMap.load()
    assert m.protocol == 2.0 and m.baudrate == 2_000_000 and len(m) == 20
    assert {s.id: s.joint for s in m} == OP3_IDS
    assert all(s.model is XM430_W350 for s in m)
    # op3_kinematics_dynamics.cpp ranges, in multiples of pi
    want = {"sho_pitch": (-0.5, 0.5), "el": (-0.5, 0.5), "hip_yaw": (-0.45, 0.45),
            "hip_roll": (-0.3, 0.3), "hip_pitch": (-0.4, 0.4), "ank_pitch": (-0.45, 0.45),
            "ank_roll": (-0.45, 0.45), "head_pan": (-0.5, 0.5), "head_tilt": (-0.5, 0.5),
            "r_sho_roll": (-0.5, 0.3), "l_sho_roll": (-0.3, 0.5), "r_knee": (-0.7, 0.1),
            "l_knee": (-0.1, 0.7)}
    for s in m:
        lo, hi = want.get(s.joint) or want[s.joint[2:]]
        assert (s.min, s.max) == pytest.approx((lo * math.pi, hi * math.pi), abs=1e-6), s.joint
    # the hanging arm (abduction 0) is sho_roll -+pi/2: ticks 1024 / 3072
    assert m.by_joint("r_sho_roll").angle_to_ticks(m.by_joint("r_sho_roll").offset) == 1024
    assert m.by_joint("l_sho_roll").angle_to_ticks(m.by_joint("l_sho_roll").offset) == 3072
    assert m.power is not None and (m.power.id, m.power.address, m.power.value) == (200, 24, 1)
    assert m.approach_s == 4.0 and np.all(m.tracking_errors > 0)
    assert all(s.source in CHANNELS and s.feeds and s.velocity_limit > 0 for s in m)
    assert m.model_path.name == "servo_humanoid.xml"


def test_ax12_example_map():
    m = ServoMap.load(data_path("hardware", "ax12_arm_example.toml"))
    assert m.protocol == 1.0 and all(s.model is AX_12A for s in m)


def test_tick_conversion():
    assert XM430_W350.angle_to_ticks(0.0) == 2048
    assert XM430_W350.angle_to_ticks(math.pi / 2) == 3072
    assert XM430_W350.angle_to_ticks(-math.pi) == 0
    assert XM430_W350.angle_to_ticks(10.0) == 4095
    assert AX_12A.angle_to_ticks(0.0) == 512
    assert AX_12A.angle_to_ticks(math.radians(150)) == 1023  # clamped from 1024
    assert AX_12A.angle_to_ticks(math.radians(-150)) == 0
    assert AX_12A.angle_to_ticks(math.radians(300 / 1024)) == 513
    m = ServoMap.load()
    s = m.by_id(1)
    assert s.min_tick == 1024 and s.max_tick == 3072  # +-0.5 pi
    assert s.angle_to_ticks(100.0) == 3072 and s.angle_to_ticks(-100.0) == 1024
    assert abs(s.ticks_to_angle(s.angle_to_ticks(0.3)) - 0.3) < 1 / 651


def test_channels_to_angles_sign_offset_clamp():
    data = op3_map_data()
    data["servo"][0]["offset"] = 0.1
    m = op3_map_from(data)
    ch = np.zeros(len(CHANNELS))
    ch[CHANNELS.index("rshoulder.pitch")] = 0.5
    ch[CHANNELS.index("lshoulder.pitch")] = 0.5
    ch[CHANNELS.index("rknee.flex")] = 5.0
    a = m.angles_from_channels(ch)
    assert a[m.index_of(1)] == pytest.approx(0.6)
    assert a[m.index_of(2)] == pytest.approx(-0.5)
    assert a[m.index_of(13)] == pytest.approx(-5.0)
    assert m.clamp(a)[m.index_of(13)] == pytest.approx(-0.7 * math.pi, rel=1e-6)


def test_map_roundtrip_copy_is_independent():
    data = op3_map_data()
    a = op3_map_from(copy.deepcopy(data))
    data["servo"][0]["sign"] = -1
    assert op3_map_from(data).by_id(1).sign == -1 and a.by_id(1).sign == 1


def test_labels_and_required_roles():
    m = ServoMap.load()
    assert m.label_of(13) == "servo 13 (r_knee)" and m.label_of(99) == "servo 99"
    assert AX_12A.role("operating_mode") is None  # an optional role: absent
    with pytest.raises(ServoError, match="AX-12A has no control-table item for 'operating_mode'"):
        AX_12A.role_item("operating_mode")
    assert XM430_W350.role_item("goal").address == 116
