"""Servo maps: the packaged OP3 and AX-12A maps, tick conversion, and clear errors."""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from topoik_robot._resources import data_path
from topoik_robot.errors import ServoError
from topoik_robot.servo import AX_12A, XM430_W350, ServoMap, ServoMapError
from topoik_robot.servo.pose_map import CHANNELS

OP3_IDS = {1: "r_sho_pitch", 2: "l_sho_pitch", 3: "r_sho_roll", 4: "l_sho_roll", 5: "r_el",
           6: "l_el", 7: "r_hip_yaw", 8: "l_hip_yaw", 9: "r_hip_roll", 10: "l_hip_roll",
           11: "r_hip_pitch", 12: "l_hip_pitch", 13: "r_knee", 14: "l_knee",
           15: "r_ank_pitch", 16: "l_ank_pitch", 17: "r_ank_roll", 18: "l_ank_roll",
           19: "head_pan", 20: "head_tilt"}


def op3_dict() -> dict:
    return tomllib.loads(data_path("hardware", "op3.toml").read_text())


def load(data: dict) -> ServoMap:
    return ServoMap.from_dict(data, where="test.toml", base_dir=data_path("hardware"))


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
    data = op3_dict()
    data["servo"][0]["offset"] = 0.1
    m = load(data)
    ch = np.zeros(len(CHANNELS))
    ch[CHANNELS.index("rshoulder.pitch")] = 0.5
    ch[CHANNELS.index("lshoulder.pitch")] = 0.5
    ch[CHANNELS.index("rknee.flex")] = 5.0
    a = m.angles_from_channels(ch)
    assert a[m.index_of(1)] == pytest.approx(0.6)
    assert a[m.index_of(2)] == pytest.approx(-0.5)
    assert a[m.index_of(13)] == pytest.approx(-5.0)
    assert m.clamp(a)[m.index_of(13)] == pytest.approx(-0.7 * math.pi, rel=1e-6)


def bad(mutate, *needles):
    data = op3_dict()
    mutate(data)
    with pytest.raises(ServoMapError) as info:
        load(data)
    msg = str(info.value)
    for n in needles:
        assert n in msg, msg
    assert isinstance(info.value, ServoError)
    return msg


def test_duplicate_id_names_both_servos():
    def m(d):
        d["servo"][4]["id"] = 3
    bad(m, "servo #5", "r_el", "duplicate id 3", "servo #3")


def test_unknown_joint():
    def m(d):
        d["servo"][0]["joint"] = "r_shoulder_twist"
    bad(m, "servo #1", "id 1", "unknown joint 'r_shoulder_twist'")


def test_unknown_humanoid_joint_in_feeds():
    def m(d):
        d["servo"][6]["feeds"] = ["rfemur_rx", "rthigh_rq"]
    bad(m, "servo #7", "r_hip_yaw", "unknown humanoid joint", "rthigh_rq")


def test_inverted_limits():
    def m(d):
        d["servo"][12]["min"], d["servo"][12]["max"] = 1.0, -1.0
    bad(m, "id 13", "r_knee", "min (1.0) must be less than max (-1.0)")


def test_limits_beyond_the_servo_range():
    def m(d):
        d["servo"][2]["max"] = 4.0
    bad(m, "id 3", "exceed the XM430-W350 position range")


def test_unknown_keys():
    def m(d):
        d["servo"][1]["velocty_limit"] = 3.0
    bad(m, "id 2", "l_sho_pitch", "unknown key(s) 'velocty_limit'")

    def r(d):
        d["robot"]["baud"] = 57600
    bad(r, "[robot]", "unknown key(s) 'baud'")

    def t(d):
        d["servos"] = []
    bad(t, "unknown top-level key(s) 'servos'")


@pytest.mark.parametrize("key,value,needle", [
    ("velocity_limit", -1.0, "velocity_limit must be in"),
    ("velocity_limit", 1000.0, "velocity_limit must be in"),
    ("velocity_limit", "fast", "velocity_limit must be a number"),
    ("min", float("nan"), "min must be finite"),
    ("max", float("inf"), "max must be finite"),
    ("sign", 2, "sign must be 1 or -1"),
    ("sign", True, "sign must be a number"),
    ("offset", 10.0, "more than a turn"),
    ("id", 1.5, "id must be an integer"),
    ("id", 300, "id must be in 0..252"),
    ("model", "XL-320", "unknown servo model"),
    ("source", "rshoulder.twist", "unknown source"),
    ("feeds", "rhumerus_rx", "feeds must be a list"),
    ("feeds", [], "feeds must name"),
])
def test_bad_numbers_and_values_name_the_servo(key, value, needle):
    def m(d):
        d["servo"][9][key] = value
    msg = bad(m, needle)
    assert "servo #10" in msg


def test_missing_keys_and_robot_errors():
    def m(d):
        del d["servo"][0]["max"]
    bad(m, "servo #1", "missing key(s) max")

    def p(d):
        d["robot"]["protocol"] = 1.0
    bad(p, "XM430-W350 speaks protocol 2.0")

    def b(d):
        d["robot"]["baudrate"] = 12345
    bad(b, "baudrate 12345")

    def r(d):
        d["robot"]["rate_hz"] = 0
    bad(r, "rate_hz")

    def n(d):
        d["servo"] = []
    bad(n, "no servos")


def test_toml_syntax_error_names_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[robot\nname = 1\n")
    with pytest.raises(ServoMapError, match="broken.toml: invalid TOML"):
        ServoMap.load(p)
    with pytest.raises(ServoMapError, match="cannot read servo map"):
        ServoMap.load(tmp_path / "missing.toml")


def test_duplicate_joint():
    def m(d):
        d["servo"][1]["joint"] = "r_sho_pitch"
    bad(m, "servo #2", "'r_sho_pitch' is already driven by servo #1")


def test_map_roundtrip_copy_is_independent():
    data = op3_dict()
    a = load(copy.deepcopy(data))
    data["servo"][0]["sign"] = -1
    assert load(data).by_id(1).sign == -1 and a.by_id(1).sign == 1
