"""TOML input files: the line finder and the one error style (file:line: key 'k': problem)."""

import pytest

from topoik_robot._toml import TomlChecker, line_of, parse_toml, read_toml
from topoik_robot.errors import EditorError, ScenarioError

TEXT = 'a = 1\n[solver]\nk = 2\n[[drag]]\njoint = "x"\n[[drag]]\njoint = "y"\n'


def test_line_of_respects_sections():
    assert line_of(TEXT, "k", "solver") == 3
    assert line_of(TEXT, "joint", "drag", 1) == 7
    assert line_of(TEXT, "a") == 1
    assert line_of(TEXT, "zzz") is None
    assert line_of(TEXT, "", "drag", 1) == 6  # the block itself


def test_fail_names_file_line_and_dotted_key():
    chk = TomlChecker(TEXT, "s.toml", ScenarioError)
    err = chk.fail("drag[1].joint", "unknown joint 'y'", "drag", 1)
    assert isinstance(err, ScenarioError)
    assert str(err) == "s.toml:7: key 'drag[1].joint': unknown joint 'y'"
    # a key the text does not set: the line of its table, else no line at all
    assert str(chk.fail("solver.w_t", "x", "solver")).startswith("s.toml:2: ")
    assert str(TomlChecker("", "<data>", EditorError).fail("k", "x")) == "<data>: key 'k': x"


@pytest.mark.parametrize("value, kw, problem", [
    (True, {}, "must be a number"),
    ("3", {}, "must be a number"),
    (2.5, {"integer": True}, "must be an integer"),
    (float("inf"), {}, "must be finite"),
    (0.0, {"lo": 0, "strict_lo": True}, "must be > 0"),
    (-1, {"lo": 0}, "must be >= 0"),
    (11, {"hi": 10}, "must be <= 10"),
])
def test_number_rejects(value, kw, problem):
    chk = TomlChecker(TEXT, "s.toml", ScenarioError)
    with pytest.raises(ScenarioError, match=problem):
        chk.number(value, "solver.k", section="solver", **kw)
    assert chk.number(3, "solver.k", lo=0, hi=10, integer=True) == 3


def test_known_keys_and_table():
    chk = TomlChecker(TEXT, "s.toml", ScenarioError)
    with pytest.raises(ScenarioError, match=r"s.toml:3: key 'solver.k': unknown key; known keys: a, b"):
        chk.known_keys({"k": 2}, ("a", "b"), "solver.", "solver")
    with pytest.raises(ScenarioError, match="must be a table"):
        chk.table([1], "solver")
    chk.known_keys({"a": 1}, ("a",))


def test_read_and_parse_errors(tmp_path):
    with pytest.raises(EditorError, match="bad.toml: invalid TOML"):
        parse_toml("x = [1,\n", "bad.toml", EditorError)
    f = tmp_path / "ok.toml"
    f.write_text("x = 1\n")
    assert read_toml(f, EditorError, "script") == ({"x": 1}, "x = 1\n")
    with pytest.raises(EditorError, match="not found"):
        read_toml(tmp_path / "missing.toml", EditorError, "script")
