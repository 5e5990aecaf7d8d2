"""Output folders: checked before the work, filled all at once after it."""

import pytest

from topoik_robot._output import check_output_dir, check_output_file, staged_dir
from topoik_robot.errors import OutputError


def test_check_output_dir_accepts_new_and_refuses_files(tmp_path):
    new = tmp_path / "a" / "b"
    assert check_output_dir(new) == new and not new.exists()  # nothing made, no probe left
    assert list(tmp_path.iterdir()) == []
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="is an existing file, not a folder"):
        check_output_dir(f)
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_output_dir(f / "below")
    with pytest.raises(OutputError, match="is a folder, not a file"):
        check_output_file(tmp_path)


def test_staged_dir_moves_everything_in_on_success(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    (out / "report.json").write_text("old")
    with staged_dir(out) as tmp:
        (tmp / "report.json").write_text("new")
        (tmp / "frames").mkdir()
        (tmp / "frames" / "f0.png").write_text("png")
        assert not (out / "frames").exists()  # nothing shows before the end
    assert (out / "report.json").read_text() == "new"
    assert (out / "keep.txt").read_text() == "old"
    assert (out / "frames" / "f0.png").read_text() == "png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the stage is gone


def test_staged_dir_leaves_the_target_alone_on_error(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="half-way"):
        with staged_dir(out) as tmp:
            (tmp / "report.json").write_text("partial")
            raise RuntimeError("half-way")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
