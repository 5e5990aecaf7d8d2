"""Real CMU clips retargeted onto the humanoid: raw, and through the contact-resolving import.

Every 4th frame of every clip in ``asfamc/`` (about 8300 frames) is audited in scene
"basic"; a frame fails when two character parts overlap deeper than 1 cm (floor contacts
do not count). The measured rates and the worst pairs are printed (run with ``-s``).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import CMU

from topoik_robot.audit import ContactAudit
from topoik_robot.motions import retarget_file
from topoik_robot.motions.resolve import MAX_DISPLACEMENT, ImportResolver


@pytest.fixture(scope="module")
def clips(character) -> list[np.ndarray]:
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    return [retarget_file(p, character, subsample=4).poses
            for p in sorted((CMU / "asfamc").glob("*/*.amc"))]


def _free_rates(poses: np.ndarray, label: str) -> tuple[float, float]:
    """Fractions of frames free of self-penetration, and of any penetration (floor
    included), deeper than 1 cm."""
    ma = ContactAudit("basic").check_many(poses, tolerance=0.01)
    any_free = 1.0 - ma.penetration_rate
    for f in ma.frames:  # self contacts only
        f.penetrations = f.of_kind("self")
    free = 1.0 - ma.penetration_rate
    print(f"\nCMU asfamc {label} ({len(ma.frames)} frames, every 4th): {free:.2%} free of "
          f"self-penetration deeper than 1 cm, {any_free:.2%} of any (floor included)")
    for pair, count, depth, _ in ma.worst_pairs(8):
        print(f"  {pair:26s} {count:5d} frames  max {depth * 100:.1f} cm")
    return free, any_free


def test_raw_cmu_self_penetration_stays_in_its_band(clips) -> None:
    """Regression band of the raw retargeted geometry: measured 93.7 % (Dec 2026); the
    rest (feet crossing, hands on hips and thighs, claps) is in the source data at these
    body proportions, and the contact-resolving import below removes it."""
    q = np.concatenate(clips)
    assert len(q) > 5000
    assert _free_rates(q, "raw")[0] >= 0.935


@pytest.fixture(scope="module")
def resolved(character, clips):
    resolver = ImportResolver(character)
    out = [resolver(q) for q in clips]
    return resolver, out


def test_resolved_import_is_penetration_free(resolved) -> None:
    resolver, out = resolved
    q = np.concatenate([p[k] for k, p in out])
    st = resolver.stats.as_dict(resolver.max_displacement)
    print(f"\nresolved import: {int(st['moved'])} of {int(st['frames'])} frames moved, "
          f"{int(st['dropped'])} dropped; displacement median "
          f"{st['median_displacement_m'] * 100:.2f} cm, max {st['max_displacement_m'] * 100:.2f} cm")
    self_free, any_free = _free_rates(q, "resolved")
    assert self_free >= 0.995 and any_free >= 0.995
    assert st["moved"] > 0.01 * st["frames"]          # the raw data did need it
    assert st["dropped"] <= 0.03 * st["frames"]       # and most of it could be resolved
    assert st["median_displacement_m"] <= 0.015
    assert st["max_displacement_m"] <= MAX_DISPLACEMENT + 1e-9


def test_touching_stays_touching(character, clips, resolved) -> None:
    """Claps: palms that went through each other end at about distance 0, not apart."""
    _, out = resolved
    model = mujoco.MjModel.from_xml_path(str(character.path))
    data = mujoco.MjData(model)
    a, b = model.geom("lhand_palm").id, model.geom("rhand_palm").id

    def palms(q: np.ndarray) -> float:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        return mujoco.mj_geomDistance(model, data, a, b, 1.0, np.zeros(6))

    before, after = [], []
    for raw, (keep, res) in zip(clips, out, strict=True):
        for i in np.flatnonzero(keep):
            d0 = palms(raw[i])
            if d0 < -0.01:
                before.append(d0)
                after.append(palms(res[i]))
    print(f"\n{len(before)} clapping frames: palms {np.median(before) * 100:.1f} cm -> "
          f"{np.median(after) * 100:.2f} cm (median)")
    assert len(before) >= 5
    after = np.asarray(after)
    assert np.all(after >= -0.01) and np.median(np.abs(after)) <= 0.005


def test_rest_and_standing_pose_clean(character) -> None:
    audit = ContactAudit("basic")
    for pose in (character.default_pose(), character.standing_pose()):
        report = audit.check(pose, tolerance=0.001)
        assert report.ok, report.to_dict()
