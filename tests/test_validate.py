"""Input checks shared by the readers: poses, text files, .npz archives."""

from pathlib import Path

import numpy as np
import pytest

from topoik_robot._validate import as_poses, read_npz, read_text
from topoik_robot.errors import DatabaseError, PoseError, ScenarioError


def test_as_poses_shapes_and_values(character):
    q = character.standing_pose()
    np.testing.assert_array_equal(as_poses(q.tolist(), character.nq), q)
    with pytest.raises(PoseError, match=r"must have shape \(57,\), got \(3,\)"):
        as_poses([1, 2, 3], character.nq)
    with pytest.raises(PoseError, match=r"must have shape \(B, 57\)"):
        as_poses(q, character.nq, batch=True)
    with pytest.raises(PoseError, match="not numeric"):
        as_poses(["a"] * 57, character.nq)
    bad = np.tile(q, (3, 1))
    bad[2, 9] = np.inf
    with pytest.raises(PoseError, match=r"non-finite value at qpos\[9\] of pose 2"):
        as_poses(bad, character.nq, batch=True)
    bad = q.copy()
    bad[3:7] = 0.0
    with pytest.raises(PoseError, match="zero root quaternion"):
        as_poses(bad, character.nq)


def test_read_text_names_the_file_and_what_it_should_be(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario .*: file not found"):
        read_text(tmp_path / "none.toml", ScenarioError, "scenario")
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ScenarioError, match=r"not a scenario \(TOML text\).*; see here"):
        read_text(binary, ScenarioError, "scenario", "; see here")


def test_read_npz_refuses_bare_arrays_damage_and_pickles(tmp_path: Path):
    bare = tmp_path / "bare.npz"
    with open(bare, "wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(DatabaseError, match="a bare array"):
        read_npz(bare, DatabaseError, "motion database")
    pickled = tmp_path / "p.npz"
    np.savez(pickled, obj=np.array([{"a": 1}], dtype=object))
    with pytest.raises(DatabaseError, match="damaged: ValueError"):
        read_npz(pickled, DatabaseError, "motion database")  # no code runs on load
    good = tmp_path / "g.npz"
    np.savez(good, a=np.arange(3))
    np.testing.assert_array_equal(read_npz(good, DatabaseError, "db")["a"], np.arange(3))
