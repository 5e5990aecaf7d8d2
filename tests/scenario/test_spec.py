"""scenario/spec.py: the shipped scenarios parse; every defect names its key and line."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.errors import ScenarioError
from topoik_robot.scenario import list_scenarios, load_scenario, parse_scenario

SHIPPED = {"basic", "ladder", "chair_setup1", "chair_setup2"}


def test_shipped_scenarios_parse_and_are_long_enough():
    paths = list_scenarios()
    assert {p.stem for p in paths} == SHIPPED
    for p in paths:
        sc = load_scenario(p)
        assert sc.frames >= 200, p
        assert sc.drags, p
        for d in sc.drags:
            assert d.keys.shape[1] == 4 and d.keys[0, 0] == 0.0 and d.keys[-1, 0] == 1.0
    ladder = load_scenario([p for p in paths if p.stem == "ladder"][0])
    assert len(ladder.hold) == 4 and len(ladder.drags) == 1  # one of five end effectors dragged


def test_good_scenario_and_paths(good_toml):
    sc = parse_scenario(good_toml, "good.toml")
    assert sc.solver == {"k": 40}
    assert sc.joints == ["lfoot", "rfoot", "rhand"]
    path = sc.drags[0].path(np.array([0.0, 0.5, 1.0]), np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(path[0], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(path[-1], [1.1, 1.2, 1.3])
    np.testing.assert_allclose(path[1], [1.05, 1.1, 1.15])  # clamped spline, symmetric


def _error(text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.toml")
    return str(info.value)


@pytest.mark.parametrize("old,new,key,line", [
    ('frames = 200', 'frames = 200\nspeed = 3', "speed", 5),            # unknown key
    ('scene = "basic"', 'scene = "kitchen"', "scene", 2),               # unknown scene
    ('database = "basic"', 'database = "nope"', "database", 3),         # unknown database
    ('joint = "rhand"', 'joint = "rpaw"', "drag.joint", 12),            # unknown joint
    ('"lfoot", "rfoot"', '"lfoot", "tail"', "hold", 5),                 # unknown held joint
    ('frames = 200', 'frames = -5', "frames", 4),                       # bad number
    ('frames = 200', 'frames = 2.5', "frames", 4),                      # not an integer
    ('k = 40', 'k = nan', "solver.k", 9),                               # not finite
    ('k = 40', 'kk = 40', "solver.kk", 9),                              # unknown solver key
    ('[1.0, 0.1, 0.2, 0.3]', '[0.0, 0.1, 0.2, 0.3]', "drag.keys", 13),  # times not increasing
    ('[1.0, 0.1, 0.2, 0.3]', '[1.0, 0.1, 0.2]', "drag.keys", 13),       # short key
    ('pose = "standing"', 'record = -1', "start.record", 6),            # bad record
])
def test_malformed_scenarios_name_key_and_line(old, new, key, line, good_toml):
    assert old in good_toml
    msg = _error(good_toml.replace(old, new, 1))
    assert f"bad.toml:{line}:" in msg, msg
    assert repr(key) in msg, msg


def test_invalid_toml_and_missing_key(good_toml):
    assert "invalid TOML" in _error(good_toml + "\nfoo = [1,\n")
    assert "'scene'" in _error(good_toml.replace('scene = "basic"\n', ""))
