"""Packaged data files and the CMU mocap folder are found from one place each."""

from pathlib import Path

import pytest

from topoik_robot._resources import cmu_dir, data_path
from topoik_robot.errors import ModelError, TopoIKError, error_line


def test_data_path_finds_every_packaged_folder():
    for parts in (("models", "humanoid.xml"), ("hardware", "op3.toml"),
                  ("sim", "scenarios", "basic.toml"), ("databases", "default_basic.npz")):
        assert data_path(*parts).is_file(), parts
    with pytest.raises(ModelError, match="packaged data file not found: models/none.xml"):
        data_path("models", "none.xml")


def test_cmu_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("TOPOIK_CMU_DIR", str(tmp_path))
    assert cmu_dir() == tmp_path
    monkeypatch.delenv("TOPOIK_CMU_DIR")
    assert cmu_dir().parts[-3:] == ("shared", "data", "cmu")
    assert isinstance(cmu_dir(), Path)


def test_error_line_is_one_prefixed_line():
    assert error_line(TopoIKError("a\n  b\tc")) == "topoik: error: a b c"
    assert error_line(TopoIKError()) == "topoik: error: TopoIKError"
