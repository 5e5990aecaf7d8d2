"""database_file.py through MotionDatabase.save/load: round trip, atomic save, versions,
the stored ``normalized`` flag, and refused (other model, damaged, missing) files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_poses

from topoik_robot.cli import build_parser
from topoik_robot.database import MotionDatabase
from topoik_robot.database_file import FORMAT_VERSION
from topoik_robot.errors import DatabaseError


def test_save_load_roundtrip(small_db: MotionDatabase, character, tmp_path: Path) -> None:
    path = small_db.save(tmp_path / "db.npz")
    db = MotionDatabase.load(path, character)
    np.testing.assert_array_equal(db.poses, small_db.poses)
    np.testing.assert_array_equal(db.gli, small_db.gli)
    np.testing.assert_allclose(db.points, small_db.points)
    assert db.sources == ["a", "b"]
    np.testing.assert_array_equal(db.record_source, small_db.record_source)
    np.testing.assert_array_equal(db.record_frame, small_db.record_frame)
    assert db.scene == "basic"
    with np.load(path, allow_pickle=False) as z:  # no object arrays anywhere
        assert int(z["format_version"]) == FORMAT_VERSION
        assert all(z[k].dtype != object for k in z.files)
    assert not list(tmp_path.glob(".*tmp"))


def _rewrite(src: Path, dst: Path, **changes) -> Path:
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    np.savez(dst, **data)
    return dst


def test_load_refuses_other_version_model_and_garbage(small_db, character, tmp_path) -> None:
    good = small_db.save(tmp_path / "db.npz")
    with pytest.raises(DatabaseError, match="version 99"):
        MotionDatabase.load(_rewrite(good, tmp_path / "v.npz",
                                     format_version=np.array(99)), character)
    names = np.array(list(character.joint_names[:-1]) + ["tail_rx"])
    with pytest.raises(DatabaseError, match="another model"):
        MotionDatabase.load(_rewrite(good, tmp_path / "m.npz", joint_names=names), character)
    gli = small_db.gli + 0.5  # same joints, other geometry
    with pytest.raises(DatabaseError, match="another model geometry"):
        MotionDatabase.load(_rewrite(good, tmp_path / "g.npz", gli=gli), character)
    with pytest.raises(DatabaseError, match="missing 'poses'"):
        MotionDatabase.load(_rewrite(good, tmp_path / "p.npz", poses=None), character)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    with pytest.raises(DatabaseError, match="junk.npz"):
        MotionDatabase.load(junk, character)
    with pytest.raises(DatabaseError, match="no such"):
        MotionDatabase.load(tmp_path / "absent.npz", character)


def test_failed_save_does_not_clobber(small_db, character, tmp_path, monkeypatch) -> None:
    path = small_db.save(tmp_path / "db.npz")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(DatabaseError, match="disk full"):
        small_db.subset([0]).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["db.npz"]  # no temp left


def test_normalized_is_stored_not_inferred_from_the_scene(character, tmp_path) -> None:
    q = random_poses(character, 8)
    placed = MotionDatabase.from_poses(q, character, scene="basic", normalize=False,
                                       filter_threshold=None)
    assert not placed.normalized
    np.testing.assert_allclose(placed.poses, q)
    norm = MotionDatabase.from_poses(q, character, filter_threshold=None)
    assert norm.normalized and norm.subset([0, 1]).normalized
    for db in (placed, norm):
        back = MotionDatabase.load(db.save(tmp_path / "n.npz"), character)
        assert back.normalized == db.normalized
    # a file claiming normalized records that are not is refused
    bad = _rewrite(placed.save(tmp_path / "p.npz"), tmp_path / "bad.npz",
                   normalized=np.array(True))
    with pytest.raises(DatabaseError, match="bad.npz.*normalized"):
        MotionDatabase.load(bad, character)


@pytest.mark.parametrize("normalize", [True, False])
def test_version_1_files_infer_normalized_from_the_data(character, tmp_path, normalize) -> None:
    db = MotionDatabase.from_poses(random_poses(character, 8), character, normalize=normalize,
                                   filter_threshold=None)
    old = _rewrite(db.save(tmp_path / "db.npz"), tmp_path / "v1.npz",
                   format_version=np.array(1), normalized=None, provenance_keys=None,
                   provenance_values=None, import_stat_keys=None, import_stat_values=None)
    assert MotionDatabase.load(old, character).normalized is normalize


def _damaged(good: Path, dst: Path, how: str) -> Path:
    data = bytearray(good.read_bytes())
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "bit-flipped":
        for i in range(200, len(data) - 200, 997):
            data[i] ^= 0x10
    else:
        data = bytearray()
    dst.write_bytes(bytes(data))
    return dst


@pytest.mark.parametrize("how", ["truncated", "bit-flipped", "empty"])
def test_damaged_file_is_one_typed_line_naming_it(small_db, character, tmp_path, how,
                                                  capsys) -> None:
    bad = _damaged(small_db.save(tmp_path / "db.npz"), tmp_path / f"{how}.npz", how)
    with pytest.raises(DatabaseError) as err:
        MotionDatabase.load(bad, character)
    assert str(bad) in str(err.value) and "\n" not in str(err.value)
    args = build_parser().parse_args(["db", "info", str(bad)])
    with pytest.raises(DatabaseError, match=f"{how}.npz"):
        args.func(args)
