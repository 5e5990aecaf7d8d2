"""MotionDatabase: build, filter, object GLI, save/load (atomic, versioned), CLI."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from topoik_robot._resources import cmu_dir
from topoik_robot.cli import db as db_cli
from topoik_robot.database import (
    DEFAULT_THRESHOLD,
    MotionDatabase,
    default_database_path,
    filter_indices,
)
from topoik_robot.database_file import FORMAT_VERSION
from topoik_robot.errors import DatabaseError, MotionFileError
from topoik_robot.scenes import LIBRARY_THRESHOLD, SCENES

CMU = cmu_dir()


def _poses(character, n: int = 40, seed: int = 0) -> np.ndarray:
    """Distinct random in-range poses (standing root)."""
    rng = np.random.default_rng(seed)
    q = np.tile(character.standing_pose(), (n, 1))
    lo, hi = character.ranges[:, 0], character.ranges[:, 1]
    q[:, character.hinge_qpos] = rng.uniform(0.6 * lo, 0.6 * hi, size=(n, lo.size))
    q[:, 0:2] = rng.uniform(-2, 2, size=(n, 2))
    yaw = rng.uniform(-np.pi, np.pi, n)
    q[:, 3:7] = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    return q


@pytest.fixture(scope="module")
def small_db(character) -> MotionDatabase:
    return MotionDatabase.from_poses(_poses(character), character, sources=["a", "b"],
                                     record_source=[0] * 20 + [1] * 20, filter_threshold=None)


def test_records_and_normalization(small_db: MotionDatabase, character) -> None:
    db = small_db
    assert len(db) == 40
    assert db.poses.shape == (40, character.nq)
    assert db.gli.shape == (40, 10)
    assert db.points.shape == (40, character.n_points, 3)
    assert db.object_gli is None and db.interaction is None
    assert db.scene == "basic"
    np.testing.assert_allclose(db.poses[:, 0:2], 0.0)  # horizontal translation removed
    assert np.allclose([character.heading(p) for p in db.poses], 0.0, atol=1e-9)
    np.testing.assert_allclose(db.points, character.points_batch(db.poses))
    np.testing.assert_allclose(db.gli, db.curves.gli_vector(db.points))
    assert db.source_of(25) == ("b", 25)


def test_filter_removes_near_duplicates_keeps_distinct(character) -> None:
    base = _poses(character, 30, seed=3)
    rng = np.random.default_rng(4)
    jitter = base + np.concatenate([np.zeros((30, 7)),
                                    rng.normal(0, 1e-3, (30, character.nq - 7))], axis=1)
    q = np.concatenate([base, jitter])  # every pose twice, 1 mrad apart
    db = MotionDatabase.from_poses(q, character, filter_threshold=DEFAULT_THRESHOLD)
    assert len(db) == 30
    np.testing.assert_array_equal(db.record_frame, np.arange(30))  # keep-first
    full = MotionDatabase.from_poses(q, character, filter_threshold=None)
    assert len(full) == 60
    assert len(full.filtered(DEFAULT_THRESHOLD)) == 30


def test_filter_indices_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(0, 0.1, size=(300, 4, 3))
    thr = 0.05
    keep = filter_indices(pts, thr)
    flat = pts.reshape(300, -1)
    kept: list[int] = []
    for i in range(300):
        if all(np.sum((flat[i] - flat[j]) ** 2) > thr for j in kept):
            kept.append(i)
    np.testing.assert_array_equal(keep, kept)


def test_empty_and_bad_poses(character) -> None:
    with pytest.raises(DatabaseError, match="empty"):
        MotionDatabase.from_poses(np.zeros((0, character.nq)), character)
    bad = _poses(character, 2)
    bad[1, 9] = np.nan
    with pytest.raises(DatabaseError, match="non-finite"):
        MotionDatabase.from_poses(bad, character)
    with pytest.raises(DatabaseError, match="shape"):
        MotionDatabase.from_poses(np.zeros((3, 5)), character)


def test_subset(small_db: MotionDatabase) -> None:
    sub = small_db.subset([3, 30])
    assert len(sub) == 2
    np.testing.assert_allclose(sub.gli, small_db.gli[[3, 30]])
    assert [sub.source_of(i) for i in range(2)] == [("a", 3), ("b", 30)]
    with pytest.raises(DatabaseError):
        small_db.subset([])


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


OBJECT_XML = """<mujoco model="bar">
  <worldbody>
    <body name="bar" pos="0.3 0 0">
      <geom type="box" size="0.02 0.5 0.02"/>
      <site name="bar_curve0_0" pos="0 -0.5 1.0"/>
      <site name="bar_curve0_1" pos="0 0.5 1.0"/>
      <site name="bar_curve1_0" pos="0 -0.5 0.5"/>
      <site name="bar_curve1_1" pos="0 0 0.5"/>
      <site name="bar_curve1_2" pos="0 0.5 0.5"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_object_gli_from_mjcf(character, tmp_path: Path) -> None:
    scene = tmp_path / "bar.xml"
    scene.write_text(OBJECT_XML)
    q = _poses(character, 6)
    db = MotionDatabase.from_poses(q, character, scene=scene, filter_threshold=None)
    assert db.object_gli is not None and db.object_gli.shape == (6, 5 * 2)
    np.testing.assert_allclose(db.poses, q)  # object scenes are stored as given
    np.testing.assert_allclose(db.object_gli, db.interaction.gli_vector(db.points))
    assert np.any(np.abs(db.object_gli) > 1e-6)
    back = MotionDatabase.load(db.save(tmp_path / "obj.npz"), character)
    np.testing.assert_allclose(back.object_gli, db.object_gli)
    np.testing.assert_allclose(back.interaction.gli_vector(back.points), db.object_gli)


@pytest.mark.parametrize("kind", SCENES)
def test_default_is_the_shipped_file_never_regenerated(character, kind, monkeypatch) -> None:
    from topoik_robot.motions import library

    def no_generation(*args, **kwargs):
        raise AssertionError("MotionDatabase.default must not regenerate")

    monkeypatch.setattr(library, "generate", no_generation)
    db = MotionDatabase.default(kind, character)
    assert MotionDatabase.default(kind, character) is db  # read once per process
    shipped = MotionDatabase.load(default_database_path(kind), character)
    np.testing.assert_array_equal(db.poses, shipped.poses)
    assert db.scene == kind and db.normalized == (kind == "basic")
    assert db.filter_threshold == LIBRARY_THRESHOLD[kind]
    assert db.gli.shape == (len(db), 10)
    assert (db.object_gli is None) == (kind == "basic")


@pytest.mark.parametrize("kind", SCENES)
def test_shipped_default_is_not_stale(kind) -> None:
    """The shipped file was generated from today's library, keyframes, humanoid and scene
    models; regenerate with `topoik db build --source default:KIND -o
    databases/default_KIND.npz` when this fails."""
    from topoik_robot.motions import library

    db = MotionDatabase.load(default_database_path(kind))
    now = library.input_digests(kind)
    assert {"sha256:motions/library.py", "sha256:motions/keyframes.py",
            "sha256:models/humanoid.xml", f"sha256:models/scene_{kind}.xml"} <= set(now)
    stored = {k: v for k, v in db.provenance.items() if k.startswith("sha256:")}
    stale = sorted(k.removeprefix("sha256:") for k in set(now) | set(stored)
                   if now.get(k) != stored.get(k))
    assert not stale, f"default_{kind}.npz is stale: {', '.join(stale)} changed; regenerate it"
    assert db.provenance["library_version"] == library.LIBRARY_VERSION


def test_normalized_is_stored_not_inferred_from_the_scene(character, tmp_path) -> None:
    q = _poses(character, 8)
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
    db = MotionDatabase.from_poses(_poses(character, 8), character, normalize=normalize,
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
    with pytest.raises(DatabaseError, match=f"{how}.npz"):
        _cli(["db", "info", str(bad)])


def test_build_checks_the_output_path_before_the_work(tmp_path, monkeypatch) -> None:
    def no_work(*args, **kwargs):
        raise AssertionError("the work started before the output path was checked")

    monkeypatch.setattr(MotionDatabase, "generate_default", no_work)
    cases = [(tmp_path / "absent" / "x.npz", "no such folder"), (tmp_path, "is a folder")]
    if Path("/proc").is_dir():
        cases.append((Path("/proc/x.npz"), "cannot write"))  # unwritable even for root
    for out, problem in cases:
        with pytest.raises(DatabaseError, match=problem) as err:
            _cli(["db", "build", "--source", "default:ladder", "-o", str(out), "-q"])
        assert str(out) in str(err.value)
    assert sorted(tmp_path.iterdir()) == []


def test_from_mocap_errors(tmp_path: Path, character) -> None:
    with pytest.raises(MotionFileError, match="no such file"):
        MotionDatabase.from_mocap([tmp_path / "none.bvh"], character)
    (tmp_path / "x.txt").write_text("")
    with pytest.raises(MotionFileError):
        MotionDatabase.from_mocap([tmp_path / "x.txt"], character)
    with pytest.raises(DatabaseError, match="no .amc/.bvh files"):
        MotionDatabase.from_mocap(tmp_path, character)


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="topoik")
    db_cli.add_subcommands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_build_and_info(tmp_path: Path, capsys) -> None:
    if not (CMU / "bvh" / "01_01.bvh").is_file():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    out = tmp_path / "db.npz"
    assert _cli(["db", "build", "--source", f"bvh:{CMU / 'bvh' / '01_01.bvh'}", "-o", str(out),
                 "--subsample", "8", "-q"]) == 0
    assert out.is_file()
    assert _cli(["db", "info", str(out), "--audit-max", "200"]) == 0
    text = capsys.readouterr().out
    assert "01_01" in text and "GLI ranges" in text and "penetration" in text


def test_cmu_filter_reduction(character) -> None:
    """Real mocap at 30 fps: the default threshold reduces it roughly 3x (paper Table 1)."""
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    files = sorted((CMU / "asfamc" / "13").glob("*.amc"))
    full = MotionDatabase.from_asf_amc(None, files, character, filter_threshold=None,
                                       progress=False)
    db = full.filtered()
    ratio = len(full) / len(db)
    print(f"\nsubject 13 at 30 fps: {len(full)} -> {len(db)} records ({ratio:.2f}x)")
    assert 2.0 < ratio < 5.0
    assert set(db.sources) == {f.stem for f in files}


def test_records_between_follow_the_clip_either_way(character) -> None:
    poses = np.repeat(character.standing_pose()[None], 6, axis=0)
    db = MotionDatabase.from_poses(poses, character, sources=["a", "b"],
                                   record_source=[0, 1, 0, 0, 1, 0],
                                   record_frame=[4, 0, 0, 9, 3, 6], filter_threshold=None)
    np.testing.assert_array_equal(db.records_between(0, 9), [0, 5, 3])  # frames 4, 6, 9
    np.testing.assert_array_equal(db.records_between(0, 0), [0, 2])  # back to frame 0
    np.testing.assert_array_equal(db.records_between(1, 3), [1, 4])  # only clip "b"
    np.testing.assert_array_equal(db.records_between(3, 9), [3])


def test_resolving_import_reports_and_raw_keeps_frames(tmp_path: Path, capsys) -> None:
    """`db build` resolves contacts by default and says so (build summary, db info);
    `--raw` keeps every retargeted frame."""
    clips = sorted((CMU / "asfamc").glob("*/*.amc"))
    if not clips:
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    src = f"asfamc:{clips[0].parent}"
    out, raw = tmp_path / "db.npz", tmp_path / "raw.npz"
    assert _cli(["db", "build", "--source", src, "-o", str(out), "--subsample", "8",
                 "--threshold", "0"]) == 0
    printed = capsys.readouterr()
    assert "moved out of penetration" in printed.out
    assert "importing: " in printed.err and " files in " in printed.err  # progress
    assert _cli(["db", "build", "--source", src, "-o", str(raw), "--subsample", "8",
                 "--threshold", "0", "--raw", "-q"]) == 0
    db, rdb = MotionDatabase.load(out), MotionDatabase.load(raw)
    st = db.import_stats
    assert rdb.import_stats == {} and st["frames"] == len(rdb)
    assert len(db) == st["frames"] - st["dropped"]
    assert 0 <= st["median_displacement_m"] <= st["max_displacement_m"] <= 0.05 + 1e-9
    assert _cli(["db", "info", str(out), "--no-audit"]) == 0
    assert f"{int(st['frames'])} frames imported" in capsys.readouterr().out


def test_progress_lines_in_a_log(capsys, monkeypatch) -> None:
    """Long work is never silent: in a log (stderr not a terminal) a line per interval and
    one at the end; nothing when disabled."""
    from topoik_robot import _progress

    monkeypatch.setattr(_progress, "_LOG_EVERY", 0.0)
    assert list(_progress.progress(range(5), "stage", unit="clip")) == list(range(5))
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "stage: 1/5 clips" and lines[-1].startswith("stage: 5/5 clips in ")
    assert "\r" not in "".join(lines)
    assert list(_progress.progress(range(5), "quiet", enabled=False)) == list(range(5))
    assert capsys.readouterr().err == ""
