"""ROBOTIS offset.yaml: read as joint -> radians, applied as the map's calibration."""

from __future__ import annotations

import pytest

from topoik_robot.servo import ServoMap
from topoik_robot.servo.errors import ServoError
from topoik_robot.servo.robotis_offsets import load_robotis_offsets

SMAP = ServoMap.load()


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
