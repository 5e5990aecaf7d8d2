"""The servo map's TOML schema: every problem is a ServoMapError naming the file, the
servo (by position, id and joint) and the key."""

from __future__ import annotations

import tomllib

import pytest

from topoik_robot._resources import data_path
from topoik_robot.errors import ServoError
from topoik_robot.servo import ServoMap, ServoMapError


def op3_dict() -> dict:
    return tomllib.loads(data_path("hardware", "op3.toml").read_text())


def load(data: dict) -> ServoMap:
    return ServoMap.from_dict(data, where="test.toml", base_dir=data_path("hardware"))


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
