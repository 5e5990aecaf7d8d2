import os
import stat

import numpy as np
import pytest

from topoik_robot._atomic import atomic_write_text, save_npz


def test_failed_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "motion.npz"
    save_npz(path, qpos=np.zeros((2, 3)))
    before = path.read_bytes()

    class Boom:
        def __array__(self, *a, **k):
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        save_npz(path, qpos=Boom())
    assert path.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))


def test_written_files_get_normal_permissions(tmp_path):
    path = atomic_write_text(tmp_path / "report.json", "{}")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert path.read_text() == "{}"


def test_npz_suffix_is_added_and_loads_without_pickle(tmp_path):
    out = save_npz(tmp_path / "pose", qpos=np.ones((1, 57)))
    assert out.suffix == ".npz"
    with np.load(out, allow_pickle=False) as z:
        assert z["qpos"].shape == (1, 57)
