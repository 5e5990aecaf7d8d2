"""The embedded motion library: counts, audit, ranges, support, placement, topology,
determinism, and the shipped default databases generated from it."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.audit import ContactAudit
from topoik_robot.curves import BodyCurves, object_curves
from topoik_robot.database import MotionDatabase
from topoik_robot.errors import UnknownNameError
from topoik_robot.motions import library
from topoik_robot.motions.support import RULES, Support, supported
from topoik_robot.scenes import LIBRARY_THRESHOLD, SCENES


@pytest.fixture(scope="module")
def char(character):
    return character


@pytest.fixture(scope="module")
def libs(char):
    out = {}
    for kind in SCENES:
        stats: dict = {}
        out[kind] = library.generate(kind, char, stats=stats) + (stats,)
    return out


@pytest.mark.parametrize("kind", SCENES)
def test_counts_shapes_and_records(libs, char, kind):
    q, sources, rec_src, rec_frm, stats = libs[kind]
    assert q.dtype == np.float64 and q.ndim == 2 and q.shape[1] == char.nq
    assert stats["generated"] >= library.MIN_COUNTS[kind]
    assert len(q) == stats["generated"] - stats["dropped"] >= library.MIN_COUNTS[kind]
    assert stats["dropped"] <= 0.2 * stats["generated"]  # primitives are designed to pass
    assert rec_src.shape == rec_frm.shape == (len(q),)
    assert rec_src.min() >= 0 and rec_src.max() < len(sources)
    assert len(set(sources)) == len(sources) and set(rec_src) == set(range(len(sources)))
    assert np.all(rec_frm >= 0)
    assert np.all(np.isfinite(q))
    assert np.allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0)


@pytest.mark.parametrize("kind", SCENES)
def test_every_posture_passes_the_audit_and_ranges(libs, char, kind):
    q = libs[kind][0]
    audit = ContactAudit(kind)
    bad = [i for i, x in enumerate(q) if not audit.check(x, tolerance=0.01).ok]
    assert not bad, f"{len(bad)} penetrating postures, first {bad[:5]}"
    assert all(char.within_ranges(x) for x in q)


def test_basic_is_normalized_and_on_the_floor(libs, char):
    q = libs["basic"][0]
    assert np.allclose(q[:, :2], 0.0)
    assert np.allclose([char.heading(x) for x in q[::25]], 0.0, atol=1e-9)
    low = np.array([char.lowest_point(x) for x in q[::25]])
    assert np.allclose(low, 0.0, atol=1e-6)


def test_basic_has_both_arm_crossing_topologies(libs, char):
    q = libs["basic"][0]
    body = BodyCurves(char)
    assert body.pair_names[4] == "rarm-larm"
    g = body.gli_vector(char.points_batch(q))[:, 4]
    assert g.max() > 0.2 and g.min() < -0.2
    assert (g > 0.15).sum() > 50 and (g < -0.15).sum() > 50  # both crossings, many each


def test_basic_covers_the_primitives(libs):
    sources = libs["basic"][1]
    for name in ("stand_sway", "arms_cross_r_over_l", "hands_on_hips", "hands_on_head",
                 "hands_behind_back", "reach_up", "reach_back", "bend_forward", "twist",
                 "squat", "legs_cross_front", "legs_cross_behind"):
        assert name in sources and name + "~mirror" in sources


def test_chair_poses_sit_on_the_seat(libs, char):
    q = libs["chair"][0]
    root = q[:, :3]
    seated = (np.abs(root[:, 0]) < 0.15) & (np.abs(root[:, 1]) < 0.1) & (root[:, 2] < 0.7)
    assert seated.mean() > 0.5
    assert np.all(root[seated, 2] > 0.55)  # pelvis above the seat, not through it
    standing = root[:, 2] > 0.9             # sit-down/stand-up starts in front of the seat
    assert standing.any() and np.all(root[standing, 0] > 0.15)


def _support_failures(kind: str, q, sources, rec_src) -> list[str]:
    support = Support(kind)
    bad = []
    for i, x in enumerate(q):
        name = sources[rec_src[i]]
        rule = library.support_rule(kind, name)
        if not supported(rule, support.gaps(x)):
            bad.append(f"{name}[{i}] ({rule})")
    return bad


@pytest.mark.parametrize("kind", SCENES)
def test_every_posture_is_physically_supported(libs, kind):
    """Seated primitives: pelvis on the seat (<= 2 cm) and over it; standing: feet on the
    floor; climbing: hands and feet on rungs (three of four limbs at any time)."""
    q, sources, rec_src, _, stats = libs[kind]
    bad = _support_failures(kind, q, sources, rec_src)
    assert not bad, f"{len(bad)} unsupported postures: {bad[:5]}"
    assert stats["dropped_support"] <= 0.1 * stats["generated"]
    rules = {library.support_rule(kind, s) for s in sources}
    assert rules <= set(RULES)


@pytest.mark.parametrize("kind", SCENES)
def test_shipped_defaults_are_supported_and_clean(kind):
    db = MotionDatabase.default(kind)
    assert not _support_failures(kind, db.poses, db.sources, db.record_source)
    audit = ContactAudit(kind)
    assert all(audit.check(x, tolerance=0.01).ok for x in db.poses)


@pytest.mark.parametrize("kind", SCENES)
def test_regenerated_default_is_equivalent_to_the_shipped_one(libs, char, kind):
    """What `topoik db build --source default:KIND` gives on this machine: about the shipped
    database's records (MuJoCo/numpy rounding may keep or drop borderline frames)."""
    q, sources, rec_src, rec_frm, _ = libs[kind]
    regen = MotionDatabase.from_poses(q, char, scene=kind, sources=sources,
                                      record_source=rec_src, record_frame=rec_frm,
                                      filter_threshold=LIBRARY_THRESHOLD[kind])
    shipped = MotionDatabase.default(kind)
    assert abs(len(regen) - len(shipped)) <= 0.03 * len(shipped)
    assert regen.sources == shipped.sources and regen.normalized == shipped.normalized
    audit = ContactAudit(kind)
    assert all(audit.check(x, tolerance=0.01).ok for x in regen.poses)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def test_ladder_hands_and_feet_on_rungs(libs, char):
    q = libs["ladder"][0]
    audit = ContactAudit("ladder")
    rungs = object_curves(audit.model)["ladder"][2:6]  # rungs 1-4 (feet)
    pts = char.points_batch(q)
    hands = pts[:, [char.point_index("rhand"), char.point_index("lhand")]]
    rung_z = 0.3 * np.arange(1, 9)
    # hand sites close to a rung axis (x = 0.40, y within the rails) most of the time
    d_hand = np.min(np.abs(hands[..., 2:3] - rung_z), axis=-1)
    near = (d_hand < 0.06) & (np.abs(hands[..., 0] - 0.40) < 0.1)
    assert near.mean(axis=0).min() > 0.6 and near.any(axis=1).mean() > 0.9
    # the feet climb: the pelvis rises by at least 3 rungs over the library
    assert q[:, 2].max() - q[:, 2].min() > 0.9
    feet = pts[:, [char.point_index("rfoot"), char.point_index("lfoot")]]
    d_foot = np.min([_segment_distance(feet, r[0], r[1]) for r in rungs], axis=0)
    on_rung = d_foot < 0.12
    assert on_rung.any(axis=1).mean() > 0.5


def test_generation_is_deterministic_and_digest_stable(libs):
    q, s, r, f = library._cached("ladder")  # a generation of its own, which the digest reuses
    q0, s0, r0, f0, _ = libs["ladder"]
    assert np.array_equal(q, q0) and s == tuple(s0) and np.array_equal(r, r0)
    assert np.array_equal(f, f0)
    d1 = library.library_digest("ladder")
    assert len(d1) == 64 and int(d1, 16) >= 0
    assert library.library_digest("ladder") == d1
    assert isinstance(library.LIBRARY_VERSION, str) and library.LIBRARY_VERSION


def test_unknown_kind():
    with pytest.raises(UnknownNameError):
        library.generate("trampoline")
